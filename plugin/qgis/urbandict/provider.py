"""The urbandict Processing provider: its algorithms are the engine's, as the library lists them."""

import os

from qgis.core import QgsProcessingProvider
from qgis.PyQt.QtGui import QIcon

from .algorithm import EngineAlgorithm
from .binding import ud


class UrbandictProvider(QgsProcessingProvider):
    def __init__(self):
        super().__init__()
        self._error = ""

    def id(self):
        return "urbandict"

    def name(self):
        return "urbandict"

    def longName(self):  # noqa: N802
        try:
            return "urbandict %s" % ud.version()
        except ud.Error:
            return "urbandict"

    def icon(self):
        return QIcon(os.path.join(os.path.dirname(__file__), "icon.svg"))

    def versionInfo(self):  # noqa: N802
        return self.longName()

    def loadAlgorithms(self):  # noqa: N802
        try:
            with ud.Context() as ctx:
                descriptions = ctx.algorithms()
        except ud.Error as e:
            # Logged by QGIS with the provider; the toolbox then shows no urbandict algorithms.
            self._error = str(e)
            from qgis.core import QgsMessageLog, Qgis
            QgsMessageLog.logMessage("urbandict: %s" % e, "Processing", Qgis.Critical)
            return
        for description in descriptions:
            self.addAlgorithm(EngineAlgorithm(description))
