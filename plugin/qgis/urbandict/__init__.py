"""The urbandict QGIS plugin: a Processing provider over the urbandict engine."""


def classFactory(iface):  # noqa: N802 (the name QGIS looks for)
    from .plugin import UrbandictPlugin
    return UrbandictPlugin(iface)
