"""Default styles of the output layers, chosen by layer name and applied only to layers present.

A layer keyed by word or cluster is coloured per value, with a colour computed from the value
itself, so a word has the same colour in `dictionary`, `instances` and `instance_buildings` and
in every run. A layer with no entry here keeps QGIS's default style.
"""

from qgis.core import (
    QgsCategorizedSymbolRenderer,
    QgsFillSymbol,
    QgsRendererCategory,
    QgsSingleSymbolRenderer,
    QgsWkbTypes,
)
from qgis.PyQt.QtGui import QColor


def _value_colour(value, saturation=150, lightness=210):
    # Golden-angle hues: neighbouring ids get far-apart colours, the same id the same colour.
    try:
        key = int(value)
    except (TypeError, ValueError):
        key = sum(ord(c) * 31 ** i for i, c in enumerate(str(value))) % 100003
    return QColor.fromHsv(int(key * 137.508) % 360, saturation, lightness)


def _fill(colour, outline="#4d4d4d", width="0.26", style="solid"):
    return QgsFillSymbol.createSimple({"color": colour, "outline_color": outline,
                                       "outline_width": width, "style": style})


def _categorised(layer, field, alpha=255, outline="#4d4d4d", width="0.26"):
    idx = layer.fields().indexOf(field)
    if idx < 0:
        return False
    categories = []
    for value in sorted(v for v in layer.uniqueValues(idx) if v is not None):
        colour = _value_colour(value)
        colour.setAlpha(alpha)
        symbol = _fill(colour.name(QColor.HexArgb), outline, width)
        categories.append(QgsRendererCategory(value, symbol, str(value)))
    layer.setRenderer(QgsCategorizedSymbolRenderer(field, categories))
    return True


def _single(layer, symbol):
    layer.setRenderer(QgsSingleSymbolRenderer(symbol))


def _structures(layer):
    _single(layer, _fill("#f1e6d2", "#8c7b63", "0.3"))


def _rejected(layer):
    # Hatched red: what was left out must stand out over the structures.
    _single(layer, _fill("#d7301f", "#d7301f", "0.5", style="b_diagonal"))


def _dictionary(layer):
    # The words: strong outlines, so they read as the chosen ones among the instances.
    if not _categorised(layer, "word_id", outline="#000000", width="0.8"):
        _single(layer, _fill("#fdae61", "#000000", "0.8"))


def _instances(layer):
    if not _categorised(layer, "word_id", alpha=170):
        _single(layer, _fill("#abd9e9aa", "#2c7bb6", "0.3"))


def _instance_buildings(layer):
    if not _categorised(layer, "word_id", outline="#252525", width="0.3"):
        _single(layer, _fill("#636363", "#252525", "0.3"))


def _clusters(layer):
    if not _categorised(layer, "cluster_id", alpha=90, outline="#3f007d", width="0.6"):
        _single(layer, _fill("#bcbddc5a", "#3f007d", "0.6"))


_BY_NAME = {
    "structures": _structures,
    "rejected": _rejected,
    "dictionary": _dictionary,
    "instances": _instances,
    "instance_buildings": _instance_buildings,
    "clusters": _clusters,
}


def apply(layer):
    """Styles `layer` by its name if it is a polygon layer named here; returns whether it did."""
    style = _BY_NAME.get(layer.name())
    if style is None or not layer.isSpatial():
        return False
    if QgsWkbTypes.geometryType(layer.wkbType()) not in (QgsWkbTypes.PolygonGeometry,
                                                         QgsWkbTypes.UnknownGeometry):
        return False
    style(layer)
    layer.triggerRepaint()
    return True
