"""The plugin object QGIS loads: it registers the Processing provider and removes it on unload."""

from qgis.core import QgsApplication


class UrbandictPlugin:
    def __init__(self, iface):
        self.iface = iface
        self.provider = None

    def initProcessing(self):  # noqa: N802
        # qgis_process calls only this; the desktop calls only initGui(), which comes here.
        if self.provider is not None:
            return
        from .provider import UrbandictProvider
        self.provider = UrbandictProvider()
        QgsApplication.processingRegistry().addProvider(self.provider)

    def initGui(self):  # noqa: N802
        self.initProcessing()
        if self.provider.error() and self.iface is not None:
            # The desktop user sees why the toolbox has no urbandict algorithms at once, not
            # only in the log panel.
            self.iface.messageBar().pushCritical("urbandict", self.provider.error())

    def unload(self):
        if self.provider is not None:
            QgsApplication.processingRegistry().removeProvider(self.provider)
            self.provider = None
