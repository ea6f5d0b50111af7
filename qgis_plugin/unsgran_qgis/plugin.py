"""The plugin: registers the unsgran Processing provider with QGIS."""

from qgis.core import QgsApplication


class UnsgranPlugin:
    """Adds the provider on start, removes it on unload (no menus: everything is in Processing)."""

    def __init__(self, iface=None):
        self.iface = iface
        self.provider = None

    def initProcessing(self):  # noqa: N802 - QGIS API name
        from .provider import UnsgranProvider

        self.provider = UnsgranProvider()
        QgsApplication.processingRegistry().addProvider(self.provider)

    def initGui(self):  # noqa: N802 - QGIS API name
        self.initProcessing()

    def unload(self):
        if self.provider is not None:
            QgsApplication.processingRegistry().removeProvider(self.provider)
            self.provider = None
