"""QGIS plugin entry point: ``classFactory`` (QGIS calls it with the interface)."""


def classFactory(iface):  # noqa: N802 - the name QGIS looks for
    from .plugin import UnsgranPlugin

    return UnsgranPlugin(iface)
