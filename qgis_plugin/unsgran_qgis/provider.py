"""The unsgran Processing provider: four algorithms that call the unsgran command line."""

from qgis.core import QgsProcessingProvider

from .algorithms import AnalysePath, ExportHazardMaps, MeshDem, RunCase


class UnsgranProvider(QgsProcessingProvider):
    """Processing provider ``unsgran`` (Toolbox > unsgran)."""

    def loadAlgorithms(self):  # noqa: N802 - QGIS API name
        for algorithm in (MeshDem(), RunCase(), ExportHazardMaps(), AnalysePath()):
            self.addAlgorithm(algorithm)

    def id(self):
        return "unsgran"

    def name(self):
        return "unsgran"

    def longName(self):  # noqa: N802 - QGIS API name
        return "unsgran shallow granular flows"
