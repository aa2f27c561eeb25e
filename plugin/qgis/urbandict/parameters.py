"""QGIS parameter definitions generated from the engine's algorithm descriptions.

Every parameter comes from ud_algorithms_json() (schemas/v1/algorithms.json): its type, default,
range, choices, role and description. Nothing here names a particular parameter except for a
few labels, which the JSON does not carry; a parameter added to the schema appears in the
QGIS forms without a change here.
"""

from qgis.core import (
    QgsProcessing,
    QgsProcessingException,
    QgsProcessingParameterBoolean,
    QgsProcessingParameterCrs,
    QgsProcessingParameterDefinition,
    QgsProcessingParameterEnum,
    QgsProcessingParameterField,
    QgsProcessingParameterFile,
    QgsProcessingParameterFileDestination,
    QgsProcessingParameterNumber,
    QgsProcessingParameterRasterLayer,
    QgsProcessingParameterString,
    QgsProcessingParameterVectorLayer,
    QgsProviderRegistry,
)

# Labels for ids that do not read well spelled out; every other label is the id in words.
_LABELS = {
    "eps": "Error bound ε (m)",
    "fid": "Structure FID",
    "fid_a": "First structure FID",
    "fid_b": "Second structure FID",
    "k": "Number of neighbours k",
    "angles": "Search angles K",
    "rings": "Image signature rings R",
    "assume_crs": "CRS to assume for inputs without one",
}

# Integer parameters beyond this magnitude (FIDs span int64) lose nothing by having no bound
# in the form: QGIS holds numbers as doubles, and the engine checks the real range.
_EXACT_DOUBLE = 2 ** 53


def qgis_name(parameter_id):
    """The QGIS parameter name of an engine parameter (QGIS's convention: upper case)."""
    return parameter_id.upper()


def label(parameter):
    pid = parameter["id"]
    if pid in _LABELS:
        return _LABELS[pid]
    words = pid.split("_")
    unit = {"m": "(m)", "m2": "(m²)"}.get(words[-1])
    if unit:
        words = words[:-1] + [unit]
    text = " ".join(words)
    return text[0].upper() + text[1:]


def help_text(parameter):
    """The parameter's description with the constraints a form cannot show."""
    text = parameter.get("description", "")
    notes = []
    if "exclusiveMinimum" in parameter:
        notes.append("greater than %g" % parameter["exclusiveMinimum"])
    if "multipleOf" in parameter:
        notes.append("a multiple of %g" % parameter["multipleOf"])
    if notes:
        text += " Must be " + " and ".join(notes) + "."
    return text


def is_hidden(parameter):
    """Layer names are not asked for: they come from the chosen layer's source (its URI)."""
    return parameter.get("role") == "layer_name"


def definition(parameter, algorithm):
    """The QgsProcessingParameterDefinition of one engine parameter, or None if it is hidden."""
    if is_hidden(parameter):
        return None
    pid = parameter["id"]
    name = qgis_name(pid)
    text = label(parameter)
    optional = not parameter.get("required", False)
    default = parameter.get("default")
    role = parameter.get("role")
    kind = parameter.get("type")

    if role == "vector_input":
        d = QgsProcessingParameterVectorLayer(name, text, [QgsProcessing.TypeVectorPolygon],
                                              None, optional)
    elif role == "raster_input":
        d = QgsProcessingParameterRasterLayer(name, text, None, optional)
    elif role == "field_name":
        parent = algorithm.get("requires", {}).get(pid)
        d = QgsProcessingParameterField(name, text, None, qgis_name(parent) if parent else "",
                                        QgsProcessingParameterField.Numeric, False, optional)
    elif role == "crs":
        d = QgsProcessingParameterCrs(name, text, None, optional)
    elif role == "vector_output":
        d = QgsProcessingParameterFileDestination(
            name, text, "GeoPackage (*.gpkg *.GPKG);;SpatiaLite (*.sqlite *.SQLITE)", None, optional)
    elif role == "file_input":
        # A file the engine reads as a whole (a build's output GeoPackage), not one layer of it.
        d = QgsProcessingParameterFile(name, text, QgsProcessingParameterFile.File, "", None, optional,
                                       parameter.get("file_filter", ""))
    elif role == "file_output":
        # A file that is not a vector layer (a report, a 3D model): returned as a path, not loaded.
        d = QgsProcessingParameterFileDestination(name, text, parameter.get("file_filter", ""), None, optional)
    elif kind == "boolean":
        d = QgsProcessingParameterBoolean(name, text, bool(default), optional)
    elif "enum" in parameter:
        d = QgsProcessingParameterEnum(name, text, parameter["enum"], False, default, optional)
        # Values are the engine's own strings ("rms"), in qgis_process and in scripts alike.
        d.setUsesStaticStrings(True)
    elif kind in ("number", "integer"):
        number_type = (QgsProcessingParameterNumber.Integer if kind == "integer"
                       else QgsProcessingParameterNumber.Double)
        d = QgsProcessingParameterNumber(name, text, number_type, default, optional)
        low = parameter.get("minimum", parameter.get("exclusiveMinimum"))
        high = parameter.get("maximum")
        if low is not None and abs(low) < _EXACT_DOUBLE:
            d.setMinimum(low)
        if high is not None and abs(high) < _EXACT_DOUBLE:
            d.setMaximum(high)
    elif kind == "string":
        d = QgsProcessingParameterString(name, text, default, False, optional)
    else:
        raise ValueError("parameter %s has type %r and role %r, which the QGIS provider does "
                         "not know" % (pid, kind, role))

    d.setHelp(help_text(parameter))
    # Tuning knobs with a sound default go under "Advanced parameters" in the form.
    if default is not None and role in ("number", "integer", "choice"):
        d.setFlags(d.flags() | QgsProcessingParameterDefinition.FlagAdvanced)
    return d


def _provider_path(layer, provider_key, what):
    if layer.providerType() != provider_key:
        raise QgsProcessingException(
            "Layer '%s' is a '%s' layer, but urbandict reads %s from files: save it to a file "
            "(for example a GeoPackage) and choose that." % (layer.name(), layer.providerType(), what))
    parts = QgsProviderRegistry.instance().decodeUri(provider_key, layer.source())
    path = parts.get("path") or ""
    if not path:
        raise QgsProcessingException("Layer '%s' has no file source (%s)" % (layer.name(), layer.source()))
    return path, parts


def vector_source(layer):
    """The file and the OGR layer name of a QGIS vector layer."""
    path, parts = _provider_path(layer, "ogr", "vector layers")
    if parts.get("subset"):
        # The engine reads the whole layer: a filter silently dropped would give wrong results.
        raise QgsProcessingException(
            "Layer '%s' has a filter (%s), which urbandict cannot apply: save the filtered "
            "features to a file and choose that." % (layer.name(), parts["subset"]))
    name = parts.get("layerName") or None
    if not name:
        # QGIS shows a source without a layer name as its layer `layerId`, or its first layer;
        # name that same layer, because the engine refuses to guess among several.
        from osgeo import ogr
        ds = ogr.Open(path, 0)
        if ds is not None and ds.GetLayerCount() > 1:
            index = parts.get("layerId")
            index = int(index) if index not in (None, "") else 0
            name = ds.GetLayer(index).GetName()
        ds = None
    return path, name


def raster_source(layer):
    """The file of a QGIS raster layer."""
    path, _ = _provider_path(layer, "gdal", "rasters")
    return path
