"""The unsgran Processing provider: four algorithms that call the unsgran command line."""

from qgis.core import QgsProcessingProvider

from .algorithms import AnalysePath, ExportHazardMaps, MeshDem, RunCase
from .command import SETTING_KEY


class UnsgranProvider(QgsProcessingProvider):
    """Processing provider ``unsgran`` (Toolbox > unsgran), with the setting of the unsgran
    executable under Settings > Options > Processing > Providers > unsgran."""

    def load(self):
        from processing.core.ProcessingConfig import ProcessingConfig, Setting

        ProcessingConfig.settingIcons[self.name()] = self.icon()
        ProcessingConfig.addSetting(
            Setting(
                self.name(),
                SETTING_KEY,
                "unsgran executable (a command line, e.g. /path/to/venv/bin/unsgran; empty: "
                "$UNSGRAN_EXECUTABLE or unsgran on the PATH)",
                "",
            )
        )
        ProcessingConfig.readSettings()
        self.refreshAlgorithms()
        return True

    def unload(self):
        from processing.core.ProcessingConfig import ProcessingConfig

        ProcessingConfig.removeSetting(SETTING_KEY)

    def loadAlgorithms(self):  # noqa: N802 - QGIS API name
        for algorithm in (MeshDem(), RunCase(), ExportHazardMaps(), AnalysePath()):
            self.addAlgorithm(algorithm)

    def id(self):
        return "unsgran"

    def name(self):
        return "unsgran"

    def longName(self):  # noqa: N802 - QGIS API name
        return "unsgran shallow granular flows"
