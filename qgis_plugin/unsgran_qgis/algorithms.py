"""The provider's algorithms: mesh a DEM, run a case, export hazard maps, analyse along a path.

Each one writes its inputs where unsgran can read them (layers as files), calls the
``unsgran`` command line in a subprocess (:mod:`.command`) with its progress lines passed
to the Processing log, and loads what it wrote: result.nc as a mesh layer (MDAL reads its
CRS and time axis), the hazard GeoTIFFs as raster layers, runout.gpkg and the analysis
table as vector layers.
"""

from __future__ import annotations

import os
from pathlib import Path

from qgis.core import (
    QgsMeshLayer,
    QgsProcessing,
    QgsProcessingAlgorithm,
    QgsProcessingContext,
    QgsProcessingException,
    QgsProcessingOutputFile,
    QgsProcessingOutputFolder,
    QgsProcessingParameterBoolean,
    QgsProcessingParameterDefinition,
    QgsProcessingParameterEnum,
    QgsProcessingParameterFeatureSource,
    QgsProcessingParameterField,
    QgsProcessingParameterFile,
    QgsProcessingParameterFileDestination,
    QgsProcessingParameterFolderDestination,
    QgsProcessingParameterNumber,
    QgsProcessingParameterRasterLayer,
    QgsProcessingParameterString,
    QgsRasterLayer,
    QgsVectorLayer,
)

from .command import (
    SETTING_KEY,
    UnsgranNotFound,
    case_toml,
    executable_command,
    failure_message,
    progress_percent,
    run_case_sections,
    run_command,
)

VECTOR_FORMATS = ["shp", "geojson", "gpkg"]
HAZARD_RASTERS = ("peak_thickness", "peak_speed", "peak_pressure", "deposit_thickness", "arrival_time")


class UnsgranAlgorithm(QgsProcessingAlgorithm):
    """Shared parts: the executable parameter, running unsgran, loading its outputs."""

    EXECUTABLE = "UNSGRAN_EXECUTABLE"

    def group(self):
        return "unsgran"

    def groupId(self):  # noqa: N802 - QGIS API name
        return "unsgran"

    def createInstance(self):  # noqa: N802 - QGIS API name
        return type(self)()

    def add_executable_parameter(self):
        p = QgsProcessingParameterString(
            self.EXECUTABLE,
            "unsgran executable (a command line; default: the Processing setting of the unsgran "
            "provider, $UNSGRAN_EXECUTABLE, or unsgran on the PATH)",
            optional=True,
        )
        p.setFlags(p.flags() | QgsProcessingParameterDefinition.FlagAdvanced)
        self.addParameter(p)

    def unsgran(self, parameters, context, *args: str, feedback) -> str:
        """Run ``unsgran ARGS``; return its standard output; raise on failure."""
        given = self.parameterAsString(parameters, self.EXECUTABLE, context)
        try:
            command = executable_command(given, _setting())
        except UnsgranNotFound as err:
            raise QgsProcessingException(str(err)) from None
        command = [*command, *args]
        feedback.pushCommandInfo(" ".join(command))

        def on_line(line: str) -> None:
            percent = progress_percent(line)
            if percent is not None:
                feedback.setProgress(percent)
            feedback.pushConsoleInfo(line)

        try:
            done = run_command(command, on_line, feedback.isCanceled)
        except OSError as err:
            raise QgsProcessingException(f"cannot start {command[0]}: {err}") from None
        if done.stdout.strip():
            feedback.pushInfo(done.stdout.strip())
        if done.canceled:
            raise QgsProcessingException("canceled (unsgran run keeps its outputs so far and a checkpoint)")
        if done.returncode != 0:
            raise QgsProcessingException(failure_message(self.name(), command, done))
        return done.stdout

    def vector_path(self, parameters, name, context, feedback) -> str | None:
        """A file unsgran can read for the vector parameter ``name`` (exported when needed)."""
        if parameters.get(name) in (None, ""):
            return None
        path = self.parameterAsCompatibleSourceLayerPath(
            parameters, name, context, VECTOR_FORMATS, "gpkg", feedback
        )
        return path.split("|")[0] if path else None

    def raster_path(self, parameters, name, context) -> tuple[str, object]:
        layer = self.parameterAsRasterLayer(parameters, name, context)
        if layer is None:
            raise QgsProcessingException(f"{name}: not a raster layer")
        return layer.source().split("|")[0], layer

    def load_mesh(self, path: str, context, name: str) -> None:
        """Load result.nc as a mesh layer when the algorithm finishes."""
        layer = QgsMeshLayer(path, name, "mdal")
        if not layer.isValid():
            raise QgsProcessingException(f"QGIS cannot open {path} as a mesh layer")
        self._add_on_completion(layer, context, name)

    def load_rasters(self, folder: str, context, prefix: str = "") -> list[str]:
        """Load the hazard GeoTIFFs and runout.gpkg of ``folder`` (those present)."""
        loaded = []
        for name in HAZARD_RASTERS:
            path = os.path.join(folder, f"{name}.tif")
            if os.path.exists(path):
                self._add_on_completion(QgsRasterLayer(path, prefix + name, "gdal"), context, prefix + name)
                loaded.append(path)
        runout = os.path.join(folder, "runout.gpkg")
        if os.path.exists(runout):
            layer = QgsVectorLayer(f"{runout}|layername=runout", prefix + "runout", "ogr")
            self._add_on_completion(layer, context, prefix + "runout")
            loaded.append(runout)
        return loaded

    @staticmethod
    def _add_on_completion(layer, context, name: str) -> None:
        context.temporaryLayerStore().addMapLayer(layer)
        context.addLayerToLoadOnCompletion(
            layer.id(), QgsProcessingContext.LayerDetails(name, context.project())
        )


def _setting() -> str:
    """The provider's Processing setting of the unsgran executable ("" when unset)."""
    try:
        from processing.core.ProcessingConfig import ProcessingConfig
    except ImportError:  # QGIS without the Processing plugin
        return ""
    return ProcessingConfig.getSetting(SETTING_KEY) or ""


class MeshDem(UnsgranAlgorithm):
    """``unsgran mesh --dem``: a triangle mesh of a DEM, fine in and around the release."""

    DEM, OUTLINE, MARGIN, RELEASE, OPEN = "DEM", "OUTLINE", "OUTLINE_MARGIN", "RELEASE", "OPEN"
    SIZE, REFINE, OUTPUT = "SIZE", "REFINE_RELEASE", "OUTPUT"

    def name(self):
        return "meshdem"

    def displayName(self):  # noqa: N802 - QGIS API name
        return "Mesh a DEM"

    def shortHelpString(self):  # noqa: N802 - QGIS API name
        return (
            "Triangle mesh of a DEM with gmsh (unsgran mesh --dem): the outline polygon, or the DEM's "
            "data area when none is given; edge length SIZE [m] in plan view, REFINE_RELEASE in and "
            "around the release polygons. Writes MESH.msh and its CRS as MESH.msh.prj."
        )

    def initAlgorithm(self, config=None):  # noqa: N802 - QGIS API name
        self.addParameter(QgsProcessingParameterRasterLayer(self.DEM, "DEM"))
        polygons = [QgsProcessing.TypeVectorPolygon]
        self.addParameter(
            QgsProcessingParameterFeatureSource(
                self.OUTLINE, "Outline (default: the DEM's data area)", polygons, optional=True
            )
        )
        self.addParameter(
            QgsProcessingParameterNumber(
                self.MARGIN,
                "Margin inside the data edge without an outline [m]",
                QgsProcessingParameterNumber.Double,
                0.0,
                minValue=0.0,
            )
        )
        self.addParameter(
            QgsProcessingParameterFeatureSource(self.RELEASE, "Release polygons", polygons, optional=True)
        )
        self.addParameter(
            QgsProcessingParameterFeatureSource(
                self.OPEN,
                "Open stretches of the outline (lines)",
                [QgsProcessing.TypeVectorLine],
                optional=True,
            )
        )
        self.addParameter(
            QgsProcessingParameterNumber(
                self.SIZE, "Edge length [m]", QgsProcessingParameterNumber.Double, 20.0, minValue=0.001
            )
        )
        self.addParameter(
            QgsProcessingParameterNumber(
                self.REFINE,
                "Edge length in the release [m]",
                QgsProcessingParameterNumber.Double,
                optional=True,
                minValue=0.001,
            )
        )
        self.addParameter(QgsProcessingParameterFileDestination(self.OUTPUT, "Mesh", "gmsh mesh (*.msh)"))
        self.add_executable_parameter()
        self.addOutput(QgsProcessingOutputFile("MESH", "Mesh file"))

    def processAlgorithm(self, parameters, context, feedback):  # noqa: N802 - QGIS API name
        dem, layer = self.raster_path(parameters, self.DEM, context)
        output = self.parameterAsFileOutput(parameters, self.OUTPUT, context)
        Path(output).parent.mkdir(parents=True, exist_ok=True)
        args = ["mesh", "--dem", dem, "--size", repr(self.parameterAsDouble(parameters, self.SIZE, context))]
        outline = self.vector_path(parameters, self.OUTLINE, context, feedback)
        args += ["--outline", outline or "valid-data"]
        margin = self.parameterAsDouble(parameters, self.MARGIN, context)
        if outline is None and margin > 0:
            args += ["--outline-margin", repr(margin)]
        release = self.vector_path(parameters, self.RELEASE, context, feedback)
        if release:
            args += ["--release", release]
            if parameters.get(self.REFINE) not in (None, ""):
                args += ["--refine-release", repr(self.parameterAsDouble(parameters, self.REFINE, context))]
        open_lines = self.vector_path(parameters, self.OPEN, context, feedback)
        if open_lines:
            args += ["--open", open_lines]
        if layer.crs().isGeographic():
            args += ["--reproject"]
        self.unsgran(parameters, context, *args, "-o", output, feedback=feedback)
        return {"MESH": output, self.OUTPUT: output}


class RunCase(UnsgranAlgorithm):
    """Write a case from layers and parameters, ``unsgran run`` it, load the results."""

    DEM, RELEASE, FIELD, THICKNESS, OUTLINE = "DEM", "RELEASE", "THICKNESS_FIELD", "THICKNESS", "OUTLINE"
    SIZE, REFINE, PHI_BED, PHI_INT, DENSITY, XI = (
        "MESH_SIZE",
        "REFINE_RELEASE",
        "PHI_BED",
        "PHI_INT",
        "DENSITY",
        "VOELLMY_XI",
    )
    ORDER, CFL, H_DRY, REST_SPEED = "ORDER", "CFL", "H_DRY", "REST_SPEED"
    END, INTERVAL, STOP, REFERENCE, RASTERS, OUT_DIR = (
        "END",
        "OUTPUT_INTERVAL",
        "STOP_AT_REST",
        "REFERENCE",
        "RASTERS",
        "OUT_DIR",
    )

    def name(self):
        return "runcase"

    def displayName(self):  # noqa: N802 - QGIS API name
        return "Run a case"

    def shortHelpString(self):  # noqa: N802 - QGIS API name
        return (
            "Runs unsgran on a DEM with a release polygon layer (thickness [m] measured vertically, a "
            "number or a field), Coulomb friction phi_bed (Voellmy with xi > 0) and the numerics given. "
            "Writes OUT_DIR/case.toml, the mesh (built on the first run: the outline, or the DEM's data "
            "area, open all round), result.nc and the hazard rasters, and loads result.nc as a mesh layer "
            "(with its CRS and time axis) and the rasters."
        )

    def initAlgorithm(self, config=None):  # noqa: N802 - QGIS API name
        double = QgsProcessingParameterNumber.Double
        polygons = [QgsProcessing.TypeVectorPolygon]
        self.addParameter(QgsProcessingParameterRasterLayer(self.DEM, "DEM"))
        self.addParameter(QgsProcessingParameterFeatureSource(self.RELEASE, "Release polygons", polygons))
        self.addParameter(
            QgsProcessingParameterNumber(
                self.THICKNESS, "Release thickness (vertical) [m]", double, 5.0, minValue=0.0
            )
        )
        self.addParameter(
            QgsProcessingParameterField(
                self.FIELD,
                "Release thickness field [m] (instead of the number)",
                parentLayerParameterName=self.RELEASE,
                type=QgsProcessingParameterField.Numeric,
                optional=True,
            )
        )
        self.addParameter(
            QgsProcessingParameterFeatureSource(
                self.OUTLINE, "Outline (default: the DEM's data area)", polygons, optional=True
            )
        )
        self.addParameter(
            QgsProcessingParameterNumber(self.SIZE, "Mesh edge length [m]", double, 20.0, minValue=0.001)
        )
        self.addParameter(
            QgsProcessingParameterNumber(
                self.REFINE, "Edge length in the release [m]", double, optional=True, minValue=0.001
            )
        )
        self.addParameter(
            QgsProcessingParameterNumber(
                self.PHI_BED, "Basal friction angle [deg]", double, 20.0, minValue=0.0, maxValue=89.9
            )
        )
        self.addParameter(
            QgsProcessingParameterNumber(
                self.PHI_INT,
                "Internal friction angle [deg] (default phi_bed)",
                double,
                optional=True,
                minValue=0.0,
                maxValue=89.9,
            )
        )
        self.addParameter(
            QgsProcessingParameterNumber(self.DENSITY, "Bulk density [kg/m3]", double, 2000.0, minValue=1.0)
        )
        self.addParameter(
            QgsProcessingParameterNumber(
                self.XI, "Voellmy xi [m/s2] (empty: Coulomb)", double, optional=True, minValue=0.001
            )
        )
        self.addParameter(
            QgsProcessingParameterEnum(self.ORDER, "Order of accuracy", ["1", "2"], defaultValue=0)
        )
        self.addParameter(
            QgsProcessingParameterNumber(self.CFL, "Courant number", double, 0.9, minValue=0.01, maxValue=1.0)
        )
        self.addParameter(
            QgsProcessingParameterNumber(self.H_DRY, "Dry thickness [m]", double, 0.01, minValue=1e-9)
        )
        self.addParameter(
            QgsProcessingParameterNumber(
                self.REST_SPEED, "Speed counted as at rest [m/s]", double, 0.01, minValue=0.0
            )
        )
        self.addParameter(
            QgsProcessingParameterNumber(self.END, "End time [s]", double, 300.0, minValue=0.001)
        )
        self.addParameter(
            QgsProcessingParameterNumber(self.INTERVAL, "Output interval [s]", double, 2.0, minValue=0.001)
        )
        self.addParameter(QgsProcessingParameterBoolean(self.STOP, "Stop when at rest", True))
        self.addParameter(
            QgsProcessingParameterString(
                self.REFERENCE,
                "Date-time of the release (ISO 8601; default 1970-01-01T00:00:00Z)",
                optional=True,
            )
        )
        self.addParameter(
            QgsProcessingParameterBoolean(self.RASTERS, "Write and load the hazard rasters", True)
        )
        self.addParameter(QgsProcessingParameterFolderDestination(self.OUT_DIR, "Output folder"))
        self.add_executable_parameter()
        self.addOutput(QgsProcessingOutputFile("RESULT", "result.nc"))
        self.addOutput(QgsProcessingOutputFile("CASE", "case.toml"))

    def processAlgorithm(self, parameters, context, feedback):  # noqa: N802 - QGIS API name
        dem, layer = self.raster_path(parameters, self.DEM, context)
        out = self.parameterAsString(parameters, self.OUT_DIR, context)
        os.makedirs(out, exist_ok=True)
        release = self.vector_path(parameters, self.RELEASE, context, feedback)
        field = self.parameterAsString(parameters, self.FIELD, context)
        number = lambda name: (  # noqa: E731 - optional numbers: None when empty
            None if parameters.get(name) in (None, "") else self.parameterAsDouble(parameters, name, context)
        )
        sections = run_case_sections(
            dem=dem,
            release=release,
            release_thickness=field or number(self.THICKNESS),
            mesh_file=os.path.join(out, "mesh.msh"),
            mesh_size=number(self.SIZE),
            refine_release=number(self.REFINE),
            outline=self.vector_path(parameters, self.OUTLINE, context, feedback),
            phi_bed=number(self.PHI_BED),
            phi_int=number(self.PHI_INT),
            density=number(self.DENSITY),
            voellmy_xi=number(self.XI),
            order=1 + self.parameterAsEnum(parameters, self.ORDER, context),
            cfl=number(self.CFL),
            h_dry=number(self.H_DRY),
            rest_speed=number(self.REST_SPEED),
            end=number(self.END),
            output_interval=number(self.INTERVAL),
            stop_at_rest=self.parameterAsBool(parameters, self.STOP, context),
            reference=self.parameterAsString(parameters, self.REFERENCE, context) or None,
            rasters=self.parameterAsBool(parameters, self.RASTERS, context),
            reproject=layer.crs().isGeographic(),
        )
        case = os.path.join(out, "case.toml")
        with open(case, "w", encoding="utf-8") as stream:
            stream.write(case_toml(sections))
        self.unsgran(parameters, context, "run", case, "--out", out, "--progress", feedback=feedback)
        result = os.path.join(out, "result.nc")
        self.load_mesh(result, context, "unsgran result")
        self.load_rasters(os.path.join(out, "rasters"), context)
        return {"RESULT": result, "CASE": case, self.OUT_DIR: out}


class ExportHazardMaps(UnsgranAlgorithm):
    """``unsgran export``: the hazard GeoTIFFs and the runout polygon of a result.nc."""

    RESULT, CELL, GRID, THRESHOLD, OUT_DIR = "RESULT", "CELL_SIZE", "RASTER_GRID", "THRESHOLD", "OUT_DIR"

    def name(self):
        return "exporthazardmaps"

    def displayName(self):  # noqa: N802 - QGIS API name
        return "Export hazard maps"

    def shortHelpString(self):  # noqa: N802 - QGIS API name
        return (
            "Peak thickness, peak speed, peak pressure, deposit thickness and arrival time as GeoTIFFs, and "
            "the runout polygon (unsgran export), on a grid at the mesh's resolution (or the cell size "
            "given, or the DEM's cells), loaded as layers."
        )

    def initAlgorithm(self, config=None):  # noqa: N802 - QGIS API name
        self.addParameter(QgsProcessingParameterFile(self.RESULT, "result.nc", extension="nc"))
        self.addParameter(
            QgsProcessingParameterNumber(
                self.CELL,
                "Raster cell [m] (default: the mesh's resolution)",
                QgsProcessingParameterNumber.Double,
                optional=True,
                minValue=1e-6,
            )
        )
        self.addParameter(
            QgsProcessingParameterEnum(self.GRID, "Grid", ["mesh resolution", "DEM cells"], defaultValue=0)
        )
        self.addParameter(
            QgsProcessingParameterNumber(
                self.THRESHOLD,
                "Thickness counted as reached [m] (default: the run's)",
                QgsProcessingParameterNumber.Double,
                optional=True,
                minValue=1e-9,
            )
        )
        self.addParameter(QgsProcessingParameterFolderDestination(self.OUT_DIR, "Output folder"))
        self.add_executable_parameter()
        self.addOutput(QgsProcessingOutputFolder("RASTERS", "Folder of the rasters"))

    def processAlgorithm(self, parameters, context, feedback):  # noqa: N802 - QGIS API name
        result = self.parameterAsFile(parameters, self.RESULT, context)
        out = self.parameterAsString(parameters, self.OUT_DIR, context)
        args = ["export", result, "--out", out, "--no-vtu"]
        args += ["--raster-grid", ("mesh", "dem")[self.parameterAsEnum(parameters, self.GRID, context)]]
        if parameters.get(self.CELL) not in (None, ""):
            args += ["--cell-size", repr(self.parameterAsDouble(parameters, self.CELL, context))]
        if parameters.get(self.THRESHOLD) not in (None, ""):
            args += ["--threshold", repr(self.parameterAsDouble(parameters, self.THRESHOLD, context))]
        self.unsgran(parameters, context, *args, feedback=feedback)
        rasters = os.path.join(out, "rasters")
        self.load_rasters(rasters, context)
        return {"RASTERS": rasters, self.OUT_DIR: out}


class AnalysePath(UnsgranAlgorithm):
    """``unsgran analyse RESULT --path LINE --out DIR``: runout and travel angles along a path."""

    RESULT, PATH, THRESHOLD, OUT_DIR = "RESULT", "PATH", "THRESHOLD", "OUT_DIR"

    def name(self):
        return "analysepath"

    def displayName(self):  # noqa: N802 - QGIS API name
        return "Analyse along a path"

    def shortHelpString(self):  # noqa: N802 - QGIS API name
        return (
            "Runout along a path line drawn downhill, travel angle, centre-of-mass angle, affected area, "
            "volumes and the peak fields along the path (unsgran analyse): a table (CSV + Markdown) and "
            "figures in the output folder; the table is loaded."
        )

    def initAlgorithm(self, config=None):  # noqa: N802 - QGIS API name
        self.addParameter(QgsProcessingParameterFile(self.RESULT, "result.nc", extension="nc"))
        self.addParameter(
            QgsProcessingParameterFeatureSource(
                self.PATH,
                "Path line (default: the centre-of-mass track)",
                [QgsProcessing.TypeVectorLine],
                optional=True,
            )
        )
        self.addParameter(
            QgsProcessingParameterNumber(
                self.THRESHOLD,
                "Thickness counted as reached [m] (default: the run's)",
                QgsProcessingParameterNumber.Double,
                optional=True,
                minValue=1e-9,
            )
        )
        self.addParameter(QgsProcessingParameterFolderDestination(self.OUT_DIR, "Output folder"))
        self.add_executable_parameter()
        self.addOutput(QgsProcessingOutputFile("TABLE", "analysis.csv"))

    def processAlgorithm(self, parameters, context, feedback):  # noqa: N802 - QGIS API name
        result = self.parameterAsFile(parameters, self.RESULT, context)
        out = self.parameterAsString(parameters, self.OUT_DIR, context)
        args = ["analyse", result, "--out", out]
        path = self.vector_path(parameters, self.PATH, context, feedback)
        if path:
            args += ["--path", path]
        if parameters.get(self.THRESHOLD) not in (None, ""):
            args += ["--threshold", repr(self.parameterAsDouble(parameters, self.THRESHOLD, context))]
        self.unsgran(parameters, context, *args, feedback=feedback)
        table = os.path.join(out, "analysis.csv")
        if os.path.exists(table):
            layer = QgsVectorLayer(table, "unsgran analysis", "ogr")
            self._add_on_completion(layer, context, "unsgran analysis")
        return {"TABLE": table, self.OUT_DIR: out}
