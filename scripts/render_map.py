#!/usr/bin/python3
"""Draws layers of an urbandict output with their stored default styles (QGIS, headless) into a
PNG, for the docs: render_map.py OUTPUT.png RESULT.gpkg LAYER [LAYER...] (first layer on top).
Labels a layer's features with a field when given as LAYER:FIELD."""
import os
import sys

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
from qgis.core import (QgsApplication, QgsMapRendererParallelJob, QgsMapSettings, QgsPalLayerSettings,  # noqa: E402
                       QgsRectangle, QgsTextFormat, QgsVectorLayer, QgsVectorLayerSimpleLabeling)
from qgis.PyQt.QtCore import QSize  # noqa: E402
from qgis.PyQt.QtGui import QColor, QFont  # noqa: E402


def main(argv):
    if len(argv) < 4:
        sys.exit(__doc__)
    out, result, names = argv[1], argv[2], argv[3:]
    app = QgsApplication([], False)
    app.initQgis()
    layers = []
    for spec in names:
        name, _, field = spec.partition(":")
        layer = QgsVectorLayer("%s|layername=%s" % (result, name), name, "ogr")
        if not layer.isValid():
            sys.exit("cannot open layer %s of %s" % (name, result))
        if field:
            label = QgsPalLayerSettings()
            label.fieldName = field
            text = QgsTextFormat()
            text.setFont(QFont("DejaVu Sans", 9, QFont.Bold))
            text.setColor(QColor("#000000"))
            label.setFormat(text)
            layer.setLabeling(QgsVectorLayerSimpleLabeling(label))
            layer.setLabelsEnabled(True)
        layers.append(layer)
    extent = QgsRectangle(layers[-1].extent())
    extent.scale(1.05)
    settings = QgsMapSettings()
    settings.setLayers(layers)
    settings.setDestinationCrs(layers[-1].crs())
    settings.setOutputSize(QSize(1200, 900))
    settings.setExtent(extent)
    settings.setBackgroundColor(QColor("#ffffff"))
    job = QgsMapRendererParallelJob(settings)
    job.start()
    job.waitForFinished()
    job.renderedImage().save(out, "png")
    del layers
    app.exitQgis()


if __name__ == "__main__":
    main(sys.argv)
