"""One Processing algorithm per engine algorithm, described by ud_algorithms_json()."""

import json
import os
import re
import threading

from qgis.core import (
    QgsApplication,
    QgsProcessingAlgorithm,
    QgsProcessingContext,
    QgsLayerTreeLayer,
    QgsProcessingException,
    QgsProcessingFeedback,
    QgsProcessingLayerPostProcessorInterface,
    QgsProcessingOutputMultipleLayers,
    QgsProcessingOutputString,
    QgsProcessingUtils,
    QgsProject,
    QgsRasterLayer,
    QgsRelation,
    QgsVectorLayer,
)

from . import parameters as params
from .binding import ud
from .summary import summary_lines

# Display names for the toolbox; an algorithm not listed shows its id.
_DISPLAY_NAMES = {
    "inspect": "Inspect inputs",
    "build": "Build dictionary",
    "cut": "Cut dictionary",
    "export": "Export result",
    "compare": "Compare two structures",
    "neighbours": "Nearest structures",
    "report": "Report for planners (HTML)",
    "synthesize": "Synthesize in the style of a dictionary",
}

# How often the cancel watcher looks at the feedback, in seconds: the bound on how long a
# cancel waits when the engine is between two progress calls.
_CANCEL_POLL_S = 0.05

def _max_threads(context):
    """The threads QGIS lets an algorithm use, for ud_set_threads (0: all): the processing
    context's own where QGIS has it (QgsProcessingContext.maximumThreads, newer than 3.22),
    else the application's (QgsApplication.maxThreads(), -1 when unset)."""
    get = getattr(context, "maximumThreads", None)
    n = get() if get is not None else QgsApplication.maxThreads()
    return n if n and n > 0 else 0


REPORT = "REPORT"
LAYERS = "LAYERS"


class EngineAlgorithm(QgsProcessingAlgorithm):
    """A Processing algorithm whose id, parameters and help come from the engine's JSON."""

    def __init__(self, description):
        super().__init__()
        self._description = description
        self._written = None  # (output path, [layer names]) of the last run, for postProcess
        self._image = None  # the rebuilt orthophoto of the last run (export ortho), for postProcess

    # -- identity and help ------------------------------------------------------------------
    def createInstance(self):  # noqa: N802
        return EngineAlgorithm(self._description)

    def name(self):
        return self._description["id"]

    def displayName(self):  # noqa: N802
        return _DISPLAY_NAMES.get(self.name(), self.name())

    def shortDescription(self):  # noqa: N802
        return self._description.get("description", "")

    def shortHelpString(self):  # noqa: N802
        # Each parameter's description is its own help (qgis_process prints it under the
        # parameter, the form shows it as the tooltip): here only the title, name and limits,
        # so that no description is printed twice.
        lines = [self._description.get("description", "")]
        for p in self._description["parameters"]:
            if params.is_hidden(p):
                continue
            limits = params.constraints(p)
            lines.append("<b>%s</b> (%s)%s" % (params.label(p), params.qgis_name(p["id"]),
                                               ": " + limits if limits else ""))
        hidden = [p["id"] for p in self._description["parameters"] if p.get("role") == "layer_name"]
        if hidden:
            lines.append("The layer of each vector input (%s) is the one chosen in QGIS, taken "
                         "from the layer's source." % ", ".join(hidden))
        steps = [p["id"] for p in self._description["parameters"] if p.get("role") == "distributed_task"]
        if steps:
            lines.append("The steps of a build shared by several machines (%s) are run by its "
                         "workers, not from this form: python3 -m urbandict.distributed." % ", ".join(steps))
        if any(params.is_overwrite(p) for p in self._description["parameters"]):
            lines.append("An output file that exists is replaced, as the save dialog confirmed "
                         "(never an input).")
        outputs = self._description.get("outputs") or []
        if outputs:
            lines.append("Writes the layers %s to the output file, each with its default style "
                         "stored in the file; the layers with geometry are loaded into one group "
                         "named after the file, in that order from the top." % ", ".join(outputs))
        lines.append("The JSON report is returned as %s." % REPORT)
        return "<br><br>".join(lines)

    def flags(self):
        # The engine runs in the algorithm's thread and cancels cleanly.
        return super().flags() | QgsProcessingAlgorithm.FlagCanCancel

    # -- parameters ---------------------------------------------------------------------------
    def initAlgorithm(self, config=None):  # noqa: N802
        for p in self._description["parameters"]:
            d = params.definition(p, self._description)
            if d is not None:
                self.addParameter(d)
        if self._output_parameter() is not None:
            self.addOutput(QgsProcessingOutputMultipleLayers(LAYERS, "Output layers"))
        self.addOutput(QgsProcessingOutputString(REPORT, "JSON report"))

    def _output_parameter(self):
        for p in self._description["parameters"]:
            if p.get("role") == "vector_output":
                return p
        return None

    def _request(self, parameters, context, feedback):
        """The engine's parameters from the QGIS values."""
        out = {}
        by_id = {p["id"]: p for p in self._description["parameters"]}
        requires = self._description.get("requires", {})
        for p in self._description["parameters"]:
            pid, name, role, kind = p["id"], params.qgis_name(p["id"]), p.get("role"), p.get("type")
            if params.is_overwrite(p):
                # QGIS's save dialog has asked before replacing a file; a typed path or a
                # script means it too, as with QGIS's own algorithms. Inputs stay protected.
                out[pid] = True
                continue
            if params.is_hidden(p):
                continue
            if role == "vector_input":
                layer = self.parameterAsVectorLayer(parameters, name, context)
                if layer is None:
                    if parameters.get(name) not in (None, ""):
                        raise QgsProcessingException("%s: cannot open '%s' as a vector layer"
                                                     % (params.label(p), parameters[name]))
                    continue
                path, layer_name = params.vector_source(layer)
                out[pid] = path
                for hidden_id, parent in requires.items():
                    if parent == pid and hidden_id in by_id and params.is_hidden(by_id[hidden_id]) and layer_name:
                        out[hidden_id] = layer_name
                feedback.pushInfo("%s: %s%s" % (params.label(p), path,
                                                " (layer %s)" % layer_name if layer_name else ""))
            elif role == "raster_input":
                layer = self.parameterAsRasterLayer(parameters, name, context)
                if layer is None:
                    if parameters.get(name) not in (None, ""):
                        raise QgsProcessingException("%s: cannot open '%s' as a raster layer"
                                                     % (params.label(p), parameters[name]))
                    continue
                out[pid] = params.raster_source(layer)
            elif role == "crs":
                crs = self.parameterAsCrs(parameters, name, context)
                if crs.isValid():
                    out[pid] = crs.authid() or crs.toWkt()
            elif role == "vector_output" or role == "file_output":
                value = self.parameterAsFileOutput(parameters, name, context)
                if value and p.get("extension_by_format") and _is_temporary(value):
                    # QGIS named it with the default extension; the engine wants FORMAT's.
                    value = params.with_extension(value, p["extension_by_format"], out.get("format"))
                if value:
                    out[pid] = value
            elif role == "file_input":
                value = self.parameterAsFile(parameters, name, context)
                if value:
                    out[pid] = value
            elif parameters.get(name) is None and self.parameterDefinition(name).defaultValue() is None:
                continue  # an optional parameter left empty: the engine's default applies
            elif kind == "boolean":
                out[pid] = self.parameterAsBool(parameters, name, context)
            elif "enum" in p:
                index = params.enum_index(parameters.get(name), p["enum"])
                out[pid] = (p["enum"][index] if index is not None
                            else self.parameterAsEnumString(parameters, name, context))
            elif kind == "integer":
                # parameterAsInt is a C int; FIDs are 64-bit.
                out[pid] = int(round(self.parameterAsDouble(parameters, name, context)))
            elif kind == "number":
                out[pid] = self.parameterAsDouble(parameters, name, context)
            else:
                value = self.parameterAsString(parameters, name, context)
                if value:
                    out[pid] = value
        return out

    def checkParameterValues(self, parameters, context):  # noqa: N802
        """QGIS's checks, with what the schema says that a QgsProcessingParameter cannot: an
        option given by its index (ERROR_NORM=1) is the option, a value at an exclusive minimum
        is refused, and an input that cannot be opened says which file and why."""
        checked = dict(parameters)
        for p in self._description["parameters"]:
            if params.is_hidden(p):
                continue
            name = params.qgis_name(p["id"])
            value = parameters.get(name)
            if value is None or isinstance(value, bool):
                continue
            what = "%s (%s)" % (params.label(p), name)
            if "enum" in p:
                index = params.enum_index(value, p["enum"])
                if index is not None:
                    checked[name] = p["enum"][index]
            elif "exclusiveMinimum" in p and isinstance(value, (int, float, str)):
                try:
                    number = float(value)
                except ValueError:
                    continue  # QGIS says it is not a number
                if number <= p["exclusiveMinimum"]:
                    return False, "%s must be greater than %g, not %g" % (what, p["exclusiveMinimum"], number)
            elif p.get("role") in ("vector_input", "raster_input") and isinstance(value, str) and value:
                if QgsProcessingUtils.mapLayerFromString(value, context) is None:
                    return False, "%s: %s" % (what, params.source_problem(value, p["role"]))
        ok, message = super().checkParameterValues(checked, context)
        if not ok:
            return ok, message
        return self._engine_check(checked, context)

    def _engine_check(self, parameters, context):
        """What the engine can check without running (ud_check_request): an output that is an
        input, a directory that does not exist, a result that is no build's...; in its words,
        with the parameters named as the form names them."""
        try:
            request = self._request(parameters, context, QgsProcessingFeedback())
        except QgsProcessingException as e:
            return False, str(e)
        try:
            with ud.Context() as ctx:
                ctx.check(self.name(), request)
        except ud.Error as e:
            return False, "urbandict %s: %s (%s)" % (self.name(), self._host_words(e.message), e.status)
        return True, ""

    def _host_words(self, message):
        """An engine message as QGIS names things: its parameter ids (parameters.eps) and CLI
        options (assume_crs (--assume-crs ...)) become the form's title and name."""
        for p in self._description["parameters"]:
            pid = p["id"]
            words = "%s (%s)" % (params.label(p), params.qgis_name(pid))
            if p.get("cli"):
                message = re.sub(r"\b%s \(%s\b[^)]*\)" % (re.escape(pid), re.escape(p["cli"])), words, message)
            message = re.sub(r"\bparameters\.%s\b" % re.escape(pid), words, message)
        return message

    # -- running ------------------------------------------------------------------------------
    def processAlgorithm(self, parameters, context, feedback):  # noqa: N802
        try:
            return self._process(parameters, context, feedback)
        except QgsProcessingException as e:
            message = str(e)
        # Raised again here, with the inputs dropped: the host keeps the traceback of an
        # algorithm's exception, and a layer held by its frames outlives QGIS and crashes a
        # standalone PyQGIS script when it exits.
        del parameters, context, feedback
        raise QgsProcessingException(message)

    def _process(self, parameters, context, feedback):
        self._written = None
        self._image = None
        request = self._request(parameters, context, feedback)
        if feedback.isCanceled():
            return {}
        try:
            ctx = ud.Context()
        except ud.Error as e:
            raise QgsProcessingException("urbandict cannot start: %s" % e.message)
        finished = threading.Event()

        def watch():
            # The engine checks its cancel flag in its inner loops, not only when it reports
            # progress, so a cancel from the dialog is seen within one poll interval.
            while not finished.wait(_CANCEL_POLL_S):
                if feedback.isCanceled():
                    ctx.cancel()

        last_message = [None]

        def log(level, message):
            # As the engine says them, during the run, failed runs included; the report's
            # warnings are these, so they are not pushed again after the run.
            if level == ud.LOG_WARNING:
                feedback.pushWarning(message)
            else:
                feedback.pushInfo(message)

        def progress(fraction, message):
            feedback.setProgress(100.0 * fraction)
            # A step reports its name with each of its progress calls: show it once.
            if message and message != last_message[0]:
                feedback.setProgressText(message)
                last_message[0] = message
            return not feedback.isCanceled()

        watcher = threading.Thread(target=watch, name="urbandict-cancel-watcher", daemon=True)
        watcher.start()
        try:
            ctx.set_log(log)
            ctx.set_threads(_max_threads(context))
            report = ctx.run(self.name(), request, progress)
        except ud.Interrupted as e:
            if e.__cause__ is not None:
                raise QgsProcessingException("urbandict %s: %s" % (self.name(), e.__cause__))
            feedback.pushInfo("Cancelled: urbandict wrote no output.")
            return {}
        except ud.Error as e:
            raise QgsProcessingException("urbandict %s: %s (%s)" % (self.name(), self._host_words(e.message), e.status))
        finally:
            finished.set()
            watcher.join()
            ctx.close()

        results = {REPORT: json.dumps(report, indent=2, sort_keys=True)}
        # Files that are not layers (reports, 3D models) are returned by their paths.
        for p in self._description["parameters"]:
            if p.get("role") == "file_output" and p["id"] in request:
                results[params.qgis_name(p["id"])] = request[p["id"]]
        output = self._output_parameter()
        if output is None:
            # Nothing written: the report is the result (REPORT, the whole JSON); the log shows
            # its key figures, as the CLI's summary does.
            for line in summary_lines(report):
                feedback.pushInfo(line)
            # The rebuilt orthophoto is on the original's grid and CRS: loaded, it lies on it.
            if report.get("export", {}).get("format") == "ortho":
                self._image = report["output"]["path"]
            return results
        written = report.get("output", {})
        path = written.get("path", request[output["id"]])
        declared = self._description.get("outputs") or []
        names = [layer["name"] for layer in written.get("layers", [])]
        # The algorithm's declared order (the order of the map, top first), then any other.
        names = [n for n in declared if n in names] + [n for n in names if n not in declared]
        for layer in written.get("layers", []):
            feedback.pushInfo("wrote %s: %d features" % (layer["name"], layer.get("features", 0)))
        results[params.qgis_name(output["id"])] = path
        results[LAYERS] = ["%s|layername=%s" % (path, n) for n in names]
        self._written = (path, names, written.get("relations", []))
        return results

    def postProcessAlgorithm(self, context, feedback):  # noqa: N802
        # Runs on the main thread, where layers may be made for the project.
        if self._image is not None and context.project() is not None:
            name = os.path.splitext(os.path.basename(self._image))[0]
            layer = QgsRasterLayer(self._image, name, "gdal")
            if not layer.isValid():
                feedback.reportError("cannot load the rebuilt orthophoto %s" % self._image)
                return {}
            context.temporaryLayerStore().addMapLayer(layer)
            context.addLayerToLoadOnCompletion(layer.id(), QgsProcessingContext.LayerDetails(name, context.project(), name))
            return {}
        if self._written is None or context.project() is None:
            return {}
        path, names, relations = self._written
        placement = _MapPlacement(os.path.splitext(os.path.basename(path))[0], names, relations)
        for name in names:
            layer = QgsVectorLayer("%s|layername=%s" % (path, name), name, "ogr")
            if not layer.isValid():
                feedback.reportError("cannot load layer %s of %s" % (name, path))
                continue
            if not layer.isSpatial():
                # An attribute table (class_tree, steps, run): it is in the file and in LAYERS,
                # but a map has nothing to draw of it.
                continue
            # No styling here: the engine stored each layer's default style in the file
            # (layer_styles), and QGIS applied it when it opened the layer.
            context.temporaryLayerStore().addMapLayer(layer)
            details = QgsProcessingContext.LayerDetails(name, context.project(), name)
            details.setPostProcessor(placement.post_processor(name))
            context.addLayerToLoadOnCompletion(layer.id(), details)
        return {}


def _is_temporary(path):
    """Whether QGIS chose this output path ([Save to temporary file]): it is in its temp folder."""
    folder = os.path.realpath(QgsProcessingUtils.tempFolder())
    return os.path.realpath(path).startswith(folder + os.sep)


# Layers hidden when loaded: acquisition_sites has the geometry of clusters (the same word
# sites, ranked), drawn opaque; shown at once it would cover the clusters' own colours.
_HIDDEN_ON_LOAD = {"acquisition_sites"}

# The post-processors of every run, kept alive here: QGIS holds them by a bare C++ pointer
# until it has loaded the layers (after this algorithm returned), and a Python object that
# nothing references would be collected before that. A few small objects per run.
_KEEP_ALIVE = []


class _MapPlacement:
    """Puts the layers of one run into one layer-tree group named after the output, stacked in
    the algorithm's declared order (top first).

    QGIS 3.22 loads the layers of a run in the order of their layer ids (alphabetical, as its
    layersToLoadOnCompletion is a map) and puts each new one on top, and it has no
    LayerDetails.layerSortKey. So each layer, as it is loaded, is moved into the group at the
    place its rank gives among those of the run already there, whatever order they come in.
    """

    def __init__(self, group_name, order, relations):
        self.group_name = group_name
        self.order = list(order)
        self.relations = list(relations)  # the report's output.relations
        self.group = None
        self.rank_of_layer = {}  # layer id -> rank in order, for the layers placed so far
        self.layer_of_name = {}  # name -> layer, for the layers placed so far

    def post_processor(self, name):
        processor = _PlaceLayer(self, name)
        _KEEP_ALIVE.append(processor)
        return processor

    def place(self, layer, name, project):
        root = project.layerTreeRoot()
        node = root.findLayer(layer.id())
        if node is None:
            return
        parent = node.parent()
        if self.group is None or root.findGroup(self.group_name) is None:
            # Where QGIS put the layer: the root, or the results group of the Processing options.
            self.group = parent.insertGroup(0, self.group_name)
        rank = self.order.index(name) if name in self.order else len(self.order)
        index = sum(1 for child in self.group.children()
                    if isinstance(child, QgsLayerTreeLayer)
                    and self.rank_of_layer.get(child.layerId(), len(self.order) + 1) <= rank)
        moved = node.clone()
        moved.setItemVisibilityChecked(name not in _HIDDEN_ON_LOAD)
        self.group.insertChildNode(index, moved)
        parent.removeChildNode(node)
        self.rank_of_layer[layer.id()] = rank
        self.layer_of_name[name] = layer
        self.relate(name, project)

    def relate(self, name, project):
        """Adds each relation of the run whose two layers are now both loaded, the last being
        `name`, as a project relation: a word's form lists its instances, a cluster's its words,
        as in the project the engine stores in the GeoPackage."""
        for r in self.relations:
            if name not in (r["referencing"], r["referenced"]):
                continue
            referencing = self.layer_of_name.get(r["referencing"])
            referenced = self.layer_of_name.get(r["referenced"])
            if referencing is None or referenced is None:
                continue
            relation = QgsRelation()
            relation.setId("%s_%s_%s" % (r["referencing"], r["referenced"], referencing.id()))
            relation.setName("%s of %s (%s)" % (r["referencing"], r["referenced"], self.group_name))
            relation.setReferencingLayer(referencing.id())
            relation.setReferencedLayer(referenced.id())
            relation.addFieldPair(r["field"], r["field"])
            relation.setStrength(QgsRelation.Association)
            if relation.isValid():
                project.relationManager().addRelation(relation)


class _PlaceLayer(QgsProcessingLayerPostProcessorInterface):
    def __init__(self, placement, name):
        super().__init__()
        self.placement = placement
        self.name = name

    def postProcessLayer(self, layer, context, feedback):  # noqa: N802
        project = context.project() or QgsProject.instance()
        self.placement.place(layer, self.name, project)
