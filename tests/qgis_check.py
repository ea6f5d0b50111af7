"""Run by tests/test_qgis.py with the system Python that has QGIS (Debian's python3-qgis).

Registers the unsgran Processing provider headless, runs its algorithms on the inputs
named in the JSON argument, opens result.nc as a mesh layer, and prints one JSON object
with what QGIS sees (CRS, dataset groups and times, layers loaded, errors). unsgran itself
runs in a subprocess (the executable in the JSON), as it does inside QGIS.

    /usr/bin/python3 tests/qgis_check.py '{"plugin": ..., "dem": ..., ...}'
"""

from __future__ import annotations

import json
import os
import sys

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")


def main(config: dict) -> dict:
    sys.path.insert(0, config["plugin"])
    from qgis.core import (
        QgsApplication,
        QgsMeshDatasetIndex,
        QgsMeshLayer,
        QgsProcessingContext,
        QgsProcessingException,
        QgsProcessingFeedback,
        QgsRasterLayer,
    )

    app = QgsApplication([], False)
    app.initQgis()
    sys.path.append("/usr/share/qgis/python/plugins")
    import processing
    from processing.core.Processing import Processing

    Processing.initialize()
    from unsgran_qgis import classFactory

    plugin = classFactory(None)
    plugin.initProcessing()
    from qgis.core import Qgis

    report: dict = {"qgis": Qgis.QGIS_VERSION}
    report["algorithms"] = sorted(a.id() for a in plugin.provider.algorithms())

    def run(algorithm: str, params: dict) -> dict:
        context, feedback = QgsProcessingContext(), QgsProcessingFeedback()
        try:
            results = processing.run(algorithm, params, context=context, feedback=feedback)
        except QgsProcessingException as err:
            return {"error": str(err)}
        loaded = {}
        for layer_id, details in context.layersToLoadOnCompletion().items():
            layer = context.temporaryLayerStore().mapLayer(layer_id)
            loaded[details.name] = {"type": type(layer).__name__, "valid": bool(layer and layer.isValid())}
        return {"results": {k: str(v) for k, v in results.items()}, "loaded": loaded}

    exe = config["executable"]
    out = config["out"]
    report["mesh"] = run(
        "unsgran:meshdem",
        {
            "DEM": config["dem"],
            "SIZE": 12.0,
            "OUTPUT": os.path.join(out, "mesh", "site.msh"),
            "UNSGRAN_EXECUTABLE": exe,
        },
    )
    report["run"] = run(
        "unsgran:runcase",
        {
            "DEM": config["dem"],
            "RELEASE": config["release"],
            "THICKNESS": 3.0,
            "MESH_SIZE": 12.0,
            "REFINE_RELEASE": 8.0,
            "PHI_BED": 24.0,
            "END": config["end"],
            "OUTPUT_INTERVAL": config["interval"],
            "STOP_AT_REST": False,
            "REFERENCE": config["reference"],
            "OUT_DIR": os.path.join(out, "run"),
            "UNSGRAN_EXECUTABLE": exe,
        },
    )
    result = os.path.join(out, "run", "result.nc")
    report["export"] = run(
        "unsgran:exporthazardmaps",
        {
            "RESULT": result,
            "CELL_SIZE": 5.0,
            "OUT_DIR": os.path.join(out, "export"),
            "UNSGRAN_EXECUTABLE": exe,
        },
    )
    report["analyse"] = run(
        "unsgran:analysepath",
        {
            "RESULT": result,
            "PATH": config["path"],
            "OUT_DIR": os.path.join(out, "analysis"),
            "UNSGRAN_EXECUTABLE": exe,
        },
    )
    from processing.core.ProcessingConfig import ProcessingConfig

    ProcessingConfig.setSettingValue("UNSGRAN_EXECUTABLE", exe)  # the provider's setting, no parameter
    report["via_setting"] = run(
        "unsgran:exporthazardmaps", {"RESULT": result, "OUT_DIR": os.path.join(out, "setting")}
    )
    ProcessingConfig.setSettingValue("UNSGRAN_EXECUTABLE", "")
    report["missing_executable"] = run(
        "unsgran:exporthazardmaps",
        {"RESULT": result, "OUT_DIR": os.path.join(out, "x"), "UNSGRAN_EXECUTABLE": "/nonexistent/unsgran"},
    )

    dem = QgsRasterLayer(config["dem"], "dem", "gdal")
    mesh = QgsMeshLayer(result, "result", "mdal")
    report["dem_crs"] = dem.crs().authid()
    report["mesh_valid"] = mesh.isValid()
    report["mesh_crs"] = mesh.crs().authid()
    report["mesh_crs_valid"] = mesh.crs().isValid()
    report["crs_equal"] = mesh.crs() == dem.crs()
    provider = mesh.dataProvider()
    report["faces"] = provider.faceCount()
    groups = {}
    for g in range(provider.datasetGroupCount()):
        meta = provider.datasetGroupMetadata(QgsMeshDatasetIndex(g))
        hours = [
            provider.datasetMetadata(QgsMeshDatasetIndex(g, i)).time()
            for i in range(provider.datasetCount(g))
        ]
        groups[meta.name()] = {
            "reference": meta.referenceTime().toUTC().toString("yyyy-MM-ddTHH:mm:ssZ"),
            "seconds": [round(3600.0 * h, 6) for h in hours],
        }
    report["groups"] = groups
    extent = mesh.temporalProperties().timeExtent()
    report["time_extent"] = [
        extent.begin().toUTC().toString("yyyy-MM-ddTHH:mm:ssZ"),
        extent.end().toUTC().toString("yyyy-MM-ddTHH:mm:ssZ"),
    ]
    plugin.unload()
    return report


if __name__ == "__main__":
    print("QGIS-REPORT " + json.dumps(main(json.loads(sys.argv[1]))), flush=True)
    # QgsApplication's teardown may crash a headless session after the layers it loaded;
    # the report is out, so leave without it.
    os._exit(0)
