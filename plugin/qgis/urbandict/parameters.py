"""QGIS parameter definitions generated from the engine's algorithm descriptions.

Every parameter comes from ud_algorithms_json() (schemas/v1/algorithms.json): its title (the
label), type, default, range, choices, role and description. Nothing here names a particular
parameter; a parameter added to the schema appears in the QGIS forms without a change here.
"""

import os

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

# Integer parameters beyond this magnitude (FIDs span int64) lose nothing by having no bound
# in the form: QGIS holds numbers as doubles, and the engine checks the real range.
_EXACT_DOUBLE = 2 ** 53


def qgis_name(parameter_id):
    """The QGIS parameter name of an engine parameter (QGIS's convention: upper case)."""
    return parameter_id.upper()


def label(parameter):
    """The label of the form: the parameter's title in the schema (the id in words if none)."""
    if parameter.get("title"):
        return parameter["title"]
    text = parameter["id"].replace("_", " ")
    return text[0].upper() + text[1:]


def _number(value):
    return "%g" % value if isinstance(value, float) else str(value)


def constraints(parameter):
    """The default and the range of a parameter in words ('' when it has neither)."""
    parts = []
    default = parameter.get("default")
    if default is not None and parameter.get("type") != "boolean":
        parts.append("default %s" % _number(default))
    low, high = parameter.get("minimum"), parameter.get("maximum")
    if "exclusiveMinimum" in parameter:
        parts.append("greater than %s" % _number(parameter["exclusiveMinimum"]))
    elif low is not None and abs(low) < _EXACT_DOUBLE:
        parts.append("at least %s" % _number(low))
    if high is not None and abs(high) < _EXACT_DOUBLE:
        parts.append("at most %s" % _number(high))
    if "multipleOf" in parameter:
        parts.append("a multiple of %s" % _number(parameter["multipleOf"]))
    if "enum" in parameter:
        parts.append("one of %s" % ", ".join("%d: %s" % (i, v) for i, v in enumerate(parameter["enum"])))
    return "; ".join(parts)


def help_text(parameter):
    """The parameter's description, then its default and range."""
    text = parameter.get("description", "")
    limits = constraints(parameter)
    return "%s (%s.)" % (text, limits[0].upper() + limits[1:]) if limits else text


def is_overwrite(parameter):
    """The permission to replace an existing output: not asked for in QGIS, whose save dialog
    has confirmed the file already; the provider passes it as true."""
    return parameter.get("role") == "overwrite"


def is_hidden(parameter):
    """Not in the form: layer names come from the chosen layer's source (its URI), the
    permission to overwrite from QGIS's save dialog, and a distributed build's steps are its
    workers' (python3 -m urbandict.distributed), not a form's."""
    return parameter.get("role") in ("layer_name", "distributed_task") or is_overwrite(parameter)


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
        # An exclusive minimum is the form's minimum too, and the value equal to it is refused
        # by EngineAlgorithm.checkParameterValues: the form says why, before the engine runs.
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


def enum_index(value, options):
    """The index of an option given by its index (1, '1') or None: QGIS's form gives the
    option's string, qgis_process and scripts may give either."""
    if isinstance(value, bool):
        return None
    if isinstance(value, int) or (isinstance(value, str) and value.strip().isdigit()):
        index = int(value)
        if 0 <= index < len(options):
            return index
    return None


def with_extension(path, extensions, chosen):
    """path with the extension of the chosen value (extension_by_format) in place of its own."""
    extension = extensions.get(chosen)
    if not extension:
        return path
    folder, name = os.path.split(path)
    return os.path.join(folder, name.split(".", 1)[0] + extension)


def source_problem(value, role):
    """Why a vector or raster input given as a path is not a layer QGIS can load, naming the
    file and the layer ('path|layername=name' as QGIS writes sources)."""
    from osgeo import gdal
    path, _, options = value.partition("|")
    layer_name = None
    for option in options.split("|"):
        key, _, v = option.partition("=")
        if key == "layername":
            layer_name = v
    if not path.startswith("/vsi") and not os.path.exists(path):
        return "the file '%s' does not exist" % path
    vector = role == "vector_input"
    flags = gdal.OF_VECTOR if vector else gdal.OF_RASTER
    with_exceptions = gdal.GetUseExceptions()
    gdal.UseExceptions()
    try:
        ds = gdal.OpenEx(path, flags | gdal.OF_READONLY)
    except RuntimeError as e:
        return "'%s' cannot be opened as a %s: %s" % (path, "vector source" if vector else "raster", e)
    finally:
        if not with_exceptions:
            gdal.DontUseExceptions()
    if vector and layer_name is not None:
        names = [ds.GetLayer(i).GetName() for i in range(ds.GetLayerCount())]
        if layer_name not in names:
            return "'%s' has no layer '%s' (its layers: %s)" % (path, layer_name, ", ".join(names))
    ds = None
    return "'%s' cannot be loaded as a %s layer" % (value, "vector" if vector else "raster")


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
