"""The urbandict Processing provider: its algorithms are the engine's, as the library lists them."""

import os

from qgis.core import Qgis, QgsMessageLog, QgsProcessingProvider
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

    def error(self):
        """Why the provider has no algorithms ('' when it has them): shown by the plugin."""
        return self._error

    def loadAlgorithms(self):  # noqa: N802
        self._error = ""
        try:
            with ud.Context() as ctx:
                descriptions = ctx.algorithms()
        except ud.Error as e:
            # The provider stays registered, with no algorithms, and says why: in the log
            # panel (which qgis_process prints on its standard error), and in the desktop's
            # message bar (plugin.py). str(e) never calls into the library that failed.
            self._error = "the urbandict algorithms are not available: %s" % e
            QgsMessageLog.logMessage("urbandict: %s" % self._error, "Processing", Qgis.Critical)
            return
        for description in descriptions:
            self.addAlgorithm(EngineAlgorithm(description))
