"""The urbandict plugin in a standalone PyQGIS application: loaded as QGIS loads it
(classFactory, initProcessing, unload), run through processing.run with QGIS layers as inputs,
cancelled from its feedback at 30 % (no output and no temporary file remain), its outputs
queued for loading with their default styles (stored by the engine in the output's layer_styles
table, and applied by QGIS to a layer opened by hand), and its errors raised as
QgsProcessingException.

Run by CTest with Debian's /usr/bin/python3 (the environment of qgis_support.qgis_environment).
"""

import gc
import hashlib
import json
import os
import shutil
import sys
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import qgis_support as qs  # noqa: E402

_home = qs.scratch_dir("pyqgis-home")
os.environ.update(qs.qgis_environment(_home))

from qgis.core import (  # noqa: E402
    QgsApplication,
    QgsCategorizedSymbolRenderer,
    QgsDefaultVectorLayerLegend,
    QgsExpression,
    QgsGraduatedSymbolRenderer,
    QgsLayerTreeLayer,
    QgsMapRendererParallelJob,
    QgsMapSettings,
    QgsProcessingContext,
    QgsProcessingException,
    QgsProcessingFeedback,
    QgsProject,
    QgsRasterLayer,
    QgsRenderContext,
    QgsSingleSymbolRenderer,
    QgsSymbolLayer,
    QgsSymbolLayerUtils,
    QgsVectorLayer,
)

from qgis.PyQt.QtCore import QSize  # noqa: E402
from qgis.PyQt.QtGui import QColor  # noqa: E402

QGS = QgsApplication([], False)
QGS.initQgis()
sys.path.append("/usr/share/qgis/python/plugins")  # for `processing`
sys.path.insert(0, qs.PLUGIN_DIR)  # the staged plugin, as the zip unpacks it
import processing  # noqa: E402
from processing.core.Processing import Processing  # noqa: E402
import qgis.utils  # noqa: E402

Processing.initialize()

BUBENEC = os.path.join(qs.SAMPLE, "bubenec.gpkg")
ATLANTA = os.path.join(qs.SAMPLE, "atlanta.gpkg")
ATLANTA_TIF = os.path.join(qs.SAMPLE, "atlanta.tif")
SHAPEFILE = os.path.join(qs.TESTDATA, "alexandria_buildings_ftus.shp")


def forget_layers(parameters):
    """Empties a parameter dict given to a processing.run that raised.

    The traceback of an exception raised by an algorithm is kept by the Python-C++ layer, and
    with it the frames of processing.run, which hold this dict. A layer still referenced from
    there is destroyed after exitQgis(), which crashes the interpreter on exit.
    """
    parameters.clear()


def registry():
    return QgsApplication.processingRegistry()


class PluginTest(unittest.TestCase):
    """Runs first (unittest sorts by name: PluginTest < ProviderTest): load and unload."""

    def test_load_start_and_unload(self):
        self.assertTrue(qgis.utils.loadPlugin("urbandict"))
        self.assertTrue(qgis.utils.startProcessingPlugin("urbandict"))
        self.assertIsNotNone(registry().providerById("urbandict"))
        self.assertIsNotNone(registry().algorithmById("urbandict:build"))
        plugin = qgis.utils.plugins["urbandict"]
        plugin.unload()
        self.assertIsNone(registry().providerById("urbandict"))
        # The desktop's entry point registers the same provider again.
        plugin.initGui()
        self.assertEqual(sorted(a.name() for a in registry().providerById("urbandict").algorithms()),
                         ["build", "compare", "cut", "export", "inspect", "neighbours", "report", "synthesize"])


def colour_expression(layer):
    """The expression of the first symbol layer's data-defined fill colour ('' when none)."""
    prop = layer.renderer().symbol().symbolLayer(0).dataDefinedProperties().property(
        QgsSymbolLayer.PropertyFillColor)
    return prop.expressionString() if prop.isActive() else ""


def digest(path):
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


class ProviderTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.inputs = {p: digest(p) for p in (BUBENEC, SHAPEFILE)}

    def setUp(self):
        if registry().providerById("urbandict") is None:
            qgis.utils.loadPlugin("urbandict")
            qgis.utils.startProcessingPlugin("urbandict")
        self.dir = qs.scratch_dir("pyqgis-out")
        self.layers = []

    def tearDown(self):
        QgsProject.instance().removeAllMapLayers()
        # QGIS crashes on exit while a layer is referenced: drop ours now, and collect the
        # cycles through caught exceptions' tracebacks, whose frames hold layers too.
        self.layers.clear()
        gc.collect()
        shutil.rmtree(self.dir, ignore_errors=True)
        # Neither the engine nor QGIS may have written to the sample inputs.
        self.assertEqual({p: digest(p) for p in self.inputs}, self.inputs)

    def layer(self, uri, name):
        layer = QgsVectorLayer(uri, name, "ogr")
        self.assertTrue(layer.isValid(), uri)
        self.layers.append(layer)
        return layer

    def context(self, feedback):
        context = QgsProcessingContext()
        context.setProject(QgsProject.instance())
        context.setFeedback(feedback)
        return context

    def test_build_from_layers_loads_styled_outputs(self):
        plots = self.layer(BUBENEC + "|layername=plots", "plots")
        buildings = self.layer(BUBENEC + "|layername=buildings", "buildings")
        out = os.path.join(self.dir, "bubenec.gpkg")
        feedback = QgsProcessingFeedback()
        context = self.context(feedback)
        results = processing.run("urbandict:build", {"PARCELS": plots, "BUILDINGS": buildings,
                                                     "EPS": 1.0, "OUTPUT": out},
                                 feedback=feedback, context=context)
        self.assertEqual(results["OUTPUT"], out)
        self.assertTrue(os.path.exists(out))
        # The layer names came from the layers' URIs.
        self.assertIn("Parcels: %s (layer plots)" % BUBENEC, feedback.textLog())
        self.assertIn("Buildings: %s (layer buildings)" % BUBENEC, feedback.textLog())
        queued = context.layersToLoadOnCompletion()
        loaded = {}
        for layer_id, details in queued.items():
            layer = context.getMapLayer(layer_id)
            self.assertIsNotNone(layer, details.name)
            loaded[details.name] = layer
        # Every layer with geometry is queued; the attribute tables are in LAYERS, not the map.
        tables = {"class_tree", "steps", "run"}
        written = [u.split("layername=")[1] for u in results["LAYERS"]]
        self.assertTrue(tables <= set(written), written)
        self.assertEqual(sorted(loaded), sorted(set(written) - tables))
        self.assertEqual(loaded["structures"].featureCount(), 406)
        structures = loaded["structures"].renderer()
        self.assertIsInstance(structures, QgsSingleSymbolRenderer)
        self.assertEqual(structures.symbol().color().name(), "#f1e6d2")
        self.assertEqual(loaded["rejected"].renderer().symbol().color().name(), "#d7301f")
        for name in ("instance_buildings", "clusters"):
            self.assertEqual(colour_expression(loaded[name]).split("(")[0], "color_hsva", name)
        for name in ("dictionary", "instances"):
            self.assertIsInstance(loaded[name].renderer(), QgsCategorizedSymbolRenderer, name)
        del loaded, queued, structures
        context = None

    def test_the_rebuilt_orthophoto_loads_over_the_original(self):
        # Export ortho from the toolbox: the rebuilt image is loaded into the project, on the
        # original's grid (the same extent, size and CRS), above it.
        project = QgsProject.instance()
        original = QgsRasterLayer(ATLANTA_TIF, "atlanta", "gdal")
        project.addMapLayer(original)
        result = os.path.join(self.dir, "atlanta-ortho.gpkg")
        processing.run("urbandict:build", {"BUILDINGS": ATLANTA, "EPS": 2.0, "OUTPUT": result})
        rebuilt = os.path.join(self.dir, "atlanta-rebuilt.tif")
        out = processing.runAndLoadResults("urbandict:export", {"RESULT": result, "FORMAT": "ortho", "RASTER": ATLANTA_TIF,
                                                                "EXPORT_OUTPUT": rebuilt})
        self.assertEqual(out["EXPORT_OUTPUT"], rebuilt)
        image = json.loads(out["REPORT"])["export"]["image"]
        self.assertEqual(image["rebuilt"]["instances"], 43)
        loaded = project.mapLayersByName("atlanta-rebuilt")
        self.assertEqual(len(loaded), 1)
        layer = loaded[0]
        self.assertIsInstance(layer, QgsRasterLayer)
        self.assertEqual(layer.extent(), original.extent())
        self.assertEqual((layer.width(), layer.height()), (original.width(), original.height()))
        self.assertEqual(layer.crs().authid(), "EPSG:32616")
        order = [l.name() for l in project.layerTreeRoot().layerOrder()]
        self.assertLess(order.index("atlanta-rebuilt"), order.index("atlanta"))
        project.removeMapLayers([layer.id(), original.id()])

    def test_run_and_load_results_stacks_the_map(self):
        # What the toolbox does after Build: processing.runAndLoadResults runs the algorithm,
        # then QGIS's own handleAlgorithmResults adds the queued layers to the project.
        project = QgsProject.instance()
        root = project.layerTreeRoot()
        map_order = ["instance_buildings", "dictionary", "instances", "clusters",
                     "acquisition_sites", "rejected", "structures"]
        for run, name in enumerate(("bubenec-map", "bubenec-again")):
            out = os.path.join(self.dir, name + ".gpkg")
            results = processing.runAndLoadResults(
                "urbandict:build", {"PARCELS": BUBENEC + "|layername=plots",
                                    "BUILDINGS": BUBENEC + "|layername=buildings",
                                    "EPS": 1.0, "OUTPUT": out})
            self.assertEqual(results["OUTPUT"], out)
            # One group per run, named after the output, the newest run on top.
            self.assertEqual([c.name() for c in root.children()],
                             ["bubenec-again", "bubenec-map"][1 - run:])
            group = root.findGroup(name)
            self.assertEqual([c.name() for c in group.children()], map_order)
            self.assertTrue(all(isinstance(c, QgsLayerTreeLayer) for c in group.children()))
            # The drawing order is the tree's: buildings over parcels, the structures at the
            # bottom; the acquisition sites (the clusters' geometry, opaque) are off.
            self.assertEqual([l.name() for l in root.layerOrder()][:len(map_order)], map_order)
            checked = {c.name(): c.itemVisibilityChecked() for c in group.children()}
            self.assertEqual([n for n, on in checked.items() if not on], ["acquisition_sites"])
            # The relations of the run's own layers, as in the project stored in the file: a
            # word's form lists its instances, a cluster's its words.
            ids = {c.layerId(): c.name() for c in group.children()}
            relations = {(ids[r.referencingLayerId()], ids[r.referencedLayerId()], list(r.fieldPairs().items())[0])
                         for r in project.relationManager().relations().values()
                         if r.isValid() and r.referencingLayerId() in ids and r.referencedLayerId() in ids}
            self.assertEqual(relations, {("instances", "dictionary", ("word_id", "word_id")),
                                         ("dictionary", "clusters", ("cluster_id", "cluster_id"))})
            word = next(group.findLayer(i).layer() for i, n in ids.items() if n == "dictionary").getFeature(1)
            rel = next(r for r in project.relationManager().relations().values()
                       if r.referencedLayerId() in ids and ids[r.referencedLayerId()] == "dictionary")
            self.assertEqual(len(list(rel.getRelatedFeatures(word))), word["member_count"])
            # Only layers with geometry are in the project: no class_tree, steps or run table.
            in_project = [l for l in project.mapLayers().values()]
            self.assertEqual(len(in_project), len(map_order) * (run + 1))
            self.assertTrue(all(l.isSpatial() for l in in_project))
            self.assertFalse({"class_tree", "steps", "run"} & {l.name() for l in in_project})
            del in_project, group
        root.removeAllChildren()

    def test_layers_opened_by_hand_get_the_stored_default_style(self):
        # The build goes through the plugin; each layer is then opened as a user would, with a
        # plain QgsVectorLayer: QGIS finds the style in the file's layer_styles table.
        copy = os.path.join(self.dir, "bubenec-copy.gpkg")
        shutil.copy(BUBENEC, copy)
        for extension in ("gpkg", "sqlite"):
            out = os.path.join(self.dir, "styled." + extension)
            processing.run("urbandict:build", {"PARCELS": copy + "|layername=plots",
                                               "BUILDINGS": copy + "|layername=buildings",
                                               "EPS": 1.0, "OUTPUT": out})
            expected = {
                "structures": ("#f1e6d2", "#8c7b63", ""),
                "rejected": ("#d7301f", "#d7301f", ""),
                "instance_buildings": ("#636363", "#252525",
                                       'color_hsva(floor("word_id" * 137.508) % 360, 59, 82, 255)'),
                "clusters": ("#bcbddc", "#3f007d",
                             'color_hsva(floor("cluster_id" * 137.508) % 360, 59, 82, 90)'),
            }
            for name, (fill, outline, expression) in expected.items():
                layer = self.layer("%s|layername=%s" % (out, name), name)
                renderer = layer.renderer()
                self.assertIsInstance(renderer, QgsSingleSymbolRenderer, (extension, name))
                fill_layer = renderer.symbol().symbolLayer(0)
                self.assertEqual(fill_layer.color().name(), fill, (extension, name))
                self.assertEqual(fill_layer.strokeColor().name(), outline, (extension, name))
                self.assertEqual(colour_expression(layer), expression, (extension, name))
                if expression:
                    # The colour QGIS computes for the first feature is the id's golden-angle hue.
                    feature = next(layer.getFeatures())
                    key = feature["cluster_id" if name == "clusters" else "word_id"]
                    colour = QgsSymbolLayerUtils.decodeColor(
                        QgsExpression(expression.replace(
                            '"%s"' % ("cluster_id" if name == "clusters" else "word_id"),
                            str(key))).evaluate())
                    self.assertEqual(colour.hue(), int(key * 137.508) % 360, (extension, name))
                del renderer, fill_layer
            self.check_legends(out, extension)

    def check_legends(self, out, extension):
        """The words most used in this result have a class and a legend entry each, "other
        words" last; the dictionary is labelled by word_id; the sites are graduated by rank."""
        instances = self.layer("%s|layername=instances" % out, "instances")
        uses = {}
        for feature in instances.getFeatures():
            uses[feature["word_id"]] = uses.get(feature["word_id"], 0) + 1
        top = sorted(uses, key=lambda w: (-uses[w], w))[:12]
        self.assertGreater(len(uses), 12, "bubenec has more words than classes: 'other words' is used")
        for name in ("dictionary", "instances"):
            layer = self.layer("%s|layername=%s" % (out, name), name)
            renderer = layer.renderer()
            self.assertIsInstance(renderer, QgsCategorizedSymbolRenderer, (extension, name))
            self.assertEqual(renderer.classAttribute(), "word_id")
            self.assertEqual([c.value() for c in renderer.categories()], [str(w) for w in top] + [""])
            legend = QgsDefaultVectorLayerLegend(layer).createLayerTreeModelLegendNodes(QgsLayerTreeLayer(layer))
            labels = [n.data(0) for n in legend]
            self.assertEqual(labels, ["word %d" % w for w in top] + ["other words"], (extension, name))
            # A word outside the top 12 is drawn with the "other words" symbol, not left out.
            context = QgsRenderContext()
            renderer.startRender(context, layer.fields())
            rare = next(f for f in layer.getFeatures() if f["word_id"] not in top)
            common = next(f for f in layer.getFeatures() if f["word_id"] == top[0])
            self.assertEqual(renderer.symbolForFeature(rare, context).color().name(), "#bdbdbd")
            # The golden-angle colour of the word, as in every layer and in the HTML report.
            word_colour = QgsSymbolLayerUtils.decodeColor(QgsExpression(
                "color_hsva(%d, 59, 82, 255)" % (int(top[0] * 137.508) % 360)).evaluate())
            self.assertEqual(renderer.symbolForFeature(common, context).color().name(), word_colour.name())
            renderer.stopRender(context)
            self.assertEqual(layer.labelsEnabled(), name == "dictionary", (extension, name))
            if name == "dictionary":
                self.assertEqual(layer.labeling().settings().fieldName, "word_id")
            del renderer, legend, layer
        # The acquisition sites: reds by rank, the darkest (rank 1) to survey first.
        sites = self.layer("%s|layername=acquisition_sites" % out, "acquisition_sites")
        renderer = sites.renderer()
        self.assertIsInstance(renderer, QgsGraduatedSymbolRenderer, extension)
        self.assertEqual(renderer.classAttribute(), "rank")
        ranks = [f["rank"] for f in sites.getFeatures()]
        ranges = renderer.ranges()
        self.assertEqual(len(ranges), min(5, max(ranks) - min(ranks) + 1))
        self.assertTrue(ranges[0].label().startswith("rank 1"), ranges[0].label())
        # Every site falls in exactly one class.
        for rank in ranks:
            self.assertEqual(sum(1 for r in ranges if r.lowerValue() < rank < r.upperValue()), 1, rank)
        self.assertEqual(ranges[0].symbol().color().name(), "#bd0026")
        self.assertLess(ranges[0].lowerValue(), min(ranks))
        self.assertGreater(ranges[-1].upperValue(), max(ranks))
        legend = QgsDefaultVectorLayerLegend(sites).createLayerTreeModelLegendNodes(QgsLayerTreeLayer(sites))
        self.assertEqual(len(legend), len(ranges))
        del renderer, ranges, legend, sites, instances

    def test_the_geopackage_alone_opens_as_a_map(self):
        # A planner who receives only the .gpkg (copied elsewhere, without the inputs) opens the
        # project stored in it and sees the map: the layers valid, in the map's order, styled,
        # related; and QGIS renders it to something that is not blank.
        built = os.path.join(self.dir, "bubenec.gpkg")
        processing.run("urbandict:build", {"PARCELS": BUBENEC + "|layername=plots",
                                           "BUILDINGS": BUBENEC + "|layername=buildings",
                                           "EPS": 1.0, "OUTPUT": built})
        received = os.path.join(self.dir, "received")
        os.makedirs(received)
        gpkg = os.path.join(received, "bubenec.gpkg")
        shutil.move(built, gpkg)
        project = QgsProject.instance()
        project.clear()
        self.assertTrue(project.read("geopackage:%s?projectName=bubenec" % gpkg), project.error())
        map_order = ["instance_buildings", "dictionary", "instances", "clusters",
                     "acquisition_sites", "rejected", "structures"]
        group = project.layerTreeRoot().findGroup("bubenec")
        self.assertIsNotNone(group)
        self.assertEqual([c.name() for c in group.children()], map_order)
        layers = [c.layer() for c in group.children()]
        self.assertTrue(all(l is not None and l.isValid() for l in layers))
        # The sources are the received file: its paths were relative to it.
        self.assertTrue(all(os.path.samefile(l.source().split("|")[0], gpkg) for l in layers))
        self.assertEqual([c.name() for c in group.children() if not c.itemVisibilityChecked()],
                         ["acquisition_sites"])
        by_name = {l.name(): l for l in layers}
        self.assertIsInstance(by_name["dictionary"].renderer(), QgsCategorizedSymbolRenderer)
        self.assertEqual(len(by_name["dictionary"].renderer().categories()), 13)
        self.assertTrue(by_name["dictionary"].labelsEnabled())
        self.assertIsInstance(by_name["acquisition_sites"].renderer(), QgsGraduatedSymbolRenderer)
        relations = {(r.referencingLayer().name(), r.referencedLayer().name(), list(r.fieldPairs())[0])
                     for r in project.relationManager().relations().values() if r.isValid()}
        self.assertEqual(relations, {("instances", "dictionary", "word_id"), ("dictionary", "clusters", "cluster_id")})
        # Render the visible layers, in the tree's order, as the map canvas would.
        settings = QgsMapSettings()
        settings.setLayers([l for l in project.layerTreeRoot().layerOrder()
                            if project.layerTreeRoot().findLayer(l.id()).isVisible()])
        settings.setDestinationCrs(project.crs())
        settings.setExtent(by_name["structures"].extent())
        settings.setOutputSize(QSize(800, 800))
        settings.setBackgroundColor(QColor(255, 255, 255))
        settings.setFlag(QgsMapSettings.DrawLabeling, True)
        job = QgsMapRendererParallelJob(settings)
        job.start()
        job.waitForFinished()
        image = job.renderedImage()
        png = os.path.join(qs.scratch_dir("pyqgis-render"), "stored_project.png")
        self.assertTrue(image.save(png, "PNG"))
        print("rendered the stored project to", png)
        drawn = sum(1 for y in range(0, image.height(), 4) for x in range(0, image.width(), 4)
                    if image.pixel(x, y) & 0xFFFFFF != 0xFFFFFF)
        self.assertGreater(drawn, (image.width() // 4) * (image.height() // 4) // 4, "the render is mostly blank")
        del layers, by_name, group, job
        project.clear()

    def test_exported_layers_keep_the_default_style(self):
        # A GeoPackage export carries the layer_styles rows; a Shapefile or GeoJSON the .qml
        # beside it, which QGIS loads as the default style of a file layer.
        copy = os.path.join(self.dir, "bubenec-export.gpkg")
        shutil.copy(BUBENEC, copy)
        result = os.path.join(self.dir, "export-result.gpkg")
        processing.run("urbandict:build", {"PARCELS": copy + "|layername=plots",
                                           "BUILDINGS": copy + "|layername=buildings",
                                           "EPS": 1.0, "OUTPUT": result})
        words = self.layer(result + "|layername=dictionary", "words")
        classes = [c.value() for c in words.renderer().categories()]
        for format_, target, uri in (("gpkg", "words.gpkg", "words.gpkg|layername=dictionary"),
                                     ("shapefile", "words_shp.shp", "words_shp.shp"),
                                     # a stem of its own: the Shapefile's words_shp.qml is not
                                     # replaced without overwrite
                                     ("geojson", "words_geojson.geojson", "words_geojson.geojson")):
            out = processing.run("urbandict:export", {"RESULT": result, "FORMAT": format_,
                                                      "EXPORT_OUTPUT": os.path.join(self.dir, target)})
            self.assertEqual(out["EXPORT_OUTPUT"], os.path.join(self.dir, target))
            layer = self.layer(os.path.join(self.dir, uri), "dictionary")
            self.assertIsInstance(layer.renderer(), QgsCategorizedSymbolRenderer, format_)
            self.assertEqual([c.value() for c in layer.renderer().categories()], classes, format_)
            self.assertEqual(layer.featureCount(), self.layer(result + "|layername=dictionary", "words").featureCount())
        # The GeoPackage export also carries the map, as the result does: a project named after
        # the file, of the exported layers, styled.
        project = QgsProject()
        self.assertTrue(project.read("geopackage:%s?projectName=words" % os.path.join(self.dir, "words.gpkg")), project.error())
        group = project.layerTreeRoot().findGroup("words")
        self.assertIsNotNone(group)
        self.assertEqual([c.name() for c in group.children()], ["dictionary"])
        stored = group.children()[0].layer()
        self.assertTrue(stored.isValid())
        self.assertTrue(os.path.samefile(stored.source().split("|")[0], os.path.join(self.dir, "words.gpkg")))
        self.assertEqual([c.value() for c in stored.renderer().categories()], classes)
        del stored, group, project

    def test_temporary_exports_in_every_format(self):
        # [Save to temporary file], the form's default for EXPORT_OUTPUT: QGIS names the file
        # with the first filter's extension (.gpkg), and the file takes FORMAT's instead.
        result = os.path.join(self.dir, "temporary-result.gpkg")
        processing.run("urbandict:build", {"PARCELS": BUBENEC + "|layername=plots",
                                           "BUILDINGS": BUBENEC + "|layername=buildings",
                                           "EPS": 1.0, "OUTPUT": result})
        # The image formats cut the words from an orthophoto of the same place.
        imaged = os.path.join(self.dir, "temporary-atlanta.gpkg")
        processing.run("urbandict:build", {"BUILDINGS": ATLANTA, "EPS": 2.0, "OUTPUT": imaged})
        algorithm = registry().algorithmById("urbandict:export")
        formats = algorithm.parameterDefinition("FORMAT").options()
        for index, format_ in enumerate(formats):
            image = format_ in ("atlas", "ortho")
            for value in (format_, index):  # by name and by index
                out = processing.run("urbandict:export", {
                    "RESULT": imaged if image else result, "FORMAT": value, "DEFAULT_HEIGHT_M": 9,
                    "RASTER": ATLANTA_TIF if image else None,
                    "EXPORT_OUTPUT": "TEMPORARY_OUTPUT"})["EXPORT_OUTPUT"]
                extension = {"shapefile": ".shp", "cityjson": ".city.json", "atlas": ".tif", "ortho": ".tif"}.get(format_, "." + format_)
                self.assertTrue(out.endswith(os.sep + "EXPORT_OUTPUT" + extension), (format_, out))
                self.assertGreater(os.path.getsize(out), 0, (format_, out))

    def test_shapefile_layer_input(self):
        shapefile = self.layer(SHAPEFILE, "alexandria")
        out = os.path.join(self.dir, "alexandria.gpkg")
        results = processing.run("urbandict:build", {"BUILDINGS": shapefile, "HEIGHT_FIELD": "HEIGHT",
                                                     "EPS": 1.0, "OUTPUT": out})
        self.assertEqual(results["OUTPUT"], out)
        check = self.layer(out + "|layername=structures", "check")
        self.assertEqual(check.featureCount(), 84)

    def test_cancel_at_30_percent_leaves_nothing(self):
        out = os.path.join(self.dir, "cancelled.gpkg")
        feedback = QgsProcessingFeedback()
        seen = []

        def on_progress(percent):
            seen.append(percent)
            if percent >= 30:
                feedback.cancel()

        feedback.progressChanged.connect(on_progress)
        results = processing.run("urbandict:build", {"PARCELS": BUBENEC + "|layername=plots",
                                                     "BUILDINGS": BUBENEC + "|layername=buildings",
                                                     "EPS": 1.0, "OUTPUT": out},
                                 feedback=feedback, context=self.context(feedback))
        self.assertTrue(feedback.isCanceled())
        self.assertNotIn("OUTPUT", results)
        self.assertIn("Cancelled: urbandict wrote no output.", feedback.textLog())
        # Promptly: the run stopped at the step it was in, not at the end.
        self.assertGreaterEqual(max(seen), 30)
        self.assertLess(max(seen), 60, seen)
        # Neither the output nor its temporary file is left.
        self.assertEqual(os.listdir(self.dir), [])

    def test_engine_error_is_a_processing_exception(self):
        # EPS=0 is at the schema's exclusive minimum: refused by the form's check, before the
        # engine runs, naming the parameter as the form does.
        out = os.path.join(self.dir, "zero.gpkg")
        feedback = QgsProcessingFeedback()
        with self.assertRaises(QgsProcessingException) as caught:
            processing.run("urbandict:build", {"PARCELS": BUBENEC + "|layername=plots", "EPS": 0,
                                               "OUTPUT": out}, feedback=feedback)
        self.assertEqual(str(caught.exception), "Unable to execute algorithm\nError bound ε (m) (EPS) "
                                                "must be greater than 0, not 0")
        self.assertEqual(os.listdir(self.dir), [])
        # The engine's own refusal, with its parameter named as QGIS names it: from the form's
        # check (ud_check_request), before the run.
        with self.assertRaises(QgsProcessingException) as caught:
            processing.run("urbandict:cut", {"RESULT": BUBENEC, "EPS": 1, "OUTPUT": out},
                           feedback=feedback)
        self.assertTrue(str(caught.exception).startswith("Unable to execute algorithm\nurbandict cut: "),
                        str(caught.exception))
        self.assertNotIn("--", str(caught.exception))
        self.assertEqual(os.listdir(self.dir), [])

    def test_check_parameter_values_says_what_the_engine_would(self):
        alg = registry().algorithmById("urbandict:build")
        context = QgsProcessingContext()
        ok, message = alg.checkParameterValues({"PARCELS": BUBENEC + "|layername=plots", "EPS": 1,
                                                "OUTPUT": os.path.join(self.dir, "fine.gpkg")}, context)
        self.assertTrue(ok, message)
        # Only the engine knows these: an output that is an input, a directory not there.
        ok, message = alg.checkParameterValues({"PARCELS": BUBENEC + "|layername=plots", "EPS": 1,
                                                "OUTPUT": BUBENEC}, context)
        self.assertFalse(ok)
        self.assertIn("urbandict build: output '%s' is one of the inputs" % BUBENEC, message)
        ok, message = alg.checkParameterValues({"PARCELS": BUBENEC + "|layername=plots", "EPS": 1,
                                                "OUTPUT": os.path.join(self.dir, "no", "x.gpkg")}, context)
        self.assertFalse(ok)
        self.assertIn("does not exist", message)
        ok, message = alg.checkParameterValues({"PARCELS": os.path.join(self.dir, "missing.gpkg"), "EPS": 1,
                                                "OUTPUT": os.path.join(self.dir, "x.gpkg")}, context)
        self.assertFalse(ok)
        self.assertIn("missing.gpkg", message)
        ok, message = alg.checkParameterValues({"PARCELS": BUBENEC + "|layername=plots", "EPS": 0,
                                                "OUTPUT": os.path.join(self.dir, "x.gpkg")}, context)
        self.assertFalse(ok)
        self.assertIn("must be greater than 0, not 0", message)
        self.assertEqual(os.listdir(self.dir), [])

    def test_engine_warnings_reach_the_log_once(self):
        feedback = QgsProcessingFeedback()
        shapefile = os.path.join(qs.TESTDATA, "bad", "plots_nodbf.shp")
        processing.run("urbandict:inspect", {"PARCELS": shapefile}, feedback=feedback)
        log = feedback.textLog().split("\nResults: ")[0]  # then QGIS prints the outputs' values
        self.assertEqual(log.count("has no .dbf beside it"), 1, log)
        self.assertIn("parcels: read ", log)  # a notice, as pushInfo

    def test_missing_required_parameter(self):
        feedback = QgsProcessingFeedback()
        with self.assertRaises(QgsProcessingException):
            processing.run("urbandict:build", {"PARCELS": BUBENEC + "|layername=plots",
                                               "OUTPUT": os.path.join(self.dir, "x.gpkg")},
                           feedback=feedback)
        self.assertIn("EPS", feedback.textLog())

    def test_layers_without_a_file_are_refused_clearly(self):
        memory = QgsVectorLayer("Polygon?crs=EPSG:3857", "scratch", "memory")
        self.layers.append(memory)
        feedback = QgsProcessingFeedback()
        parameters = {"PARCELS": memory}
        with self.assertRaises(QgsProcessingException) as caught:
            processing.run("urbandict:inspect", parameters, feedback=feedback)
        self.assertIn("Layer 'scratch' is a 'memory' layer", str(caught.exception))
        forget_layers(parameters)
        del memory

    def test_a_filtered_layer_is_refused(self):
        # On a copy: QGIS opens a GeoPackage for update to filter it, and SQLite then bumps
        # the file's change counter, which would alter the repository's sample.
        copy = os.path.join(self.dir, "bubenec-copy.gpkg")
        shutil.copy(BUBENEC, copy)
        plots = self.layer(copy + "|layername=plots", "plots")
        plots.setSubsetString("fid < 10")
        self.assertEqual(plots.featureCount(), 9)
        feedback = QgsProcessingFeedback()
        parameters = {"PARCELS": plots}
        with self.assertRaises(QgsProcessingException) as caught:
            processing.run("urbandict:inspect", parameters, feedback=feedback)
        self.assertIn("Layer 'plots' has a filter (fid < 10)", str(caught.exception))
        forget_layers(parameters)
        del plots

    def test_inspect_returns_the_report(self):
        import json
        feedback = QgsProcessingFeedback()
        results = processing.run("urbandict:inspect", {"PARCELS": BUBENEC}, feedback=feedback)
        # A GeoPackage given without a layer name is read as QGIS shows it: its first layer.
        report = json.loads(results["REPORT"])
        self.assertEqual(report["inputs"]["parcels"]["layer"], "plots")
        self.assertEqual(report["structures"]["count"], 406)
        # The log has the key figures, as the CLI prints them, not the JSON (REPORT has that).
        # processing.run itself then logs "Results: {...}", the outputs' values: QGIS's line.
        log = feedback.textLog().split("\nResults: ")[0]
        self.assertIn("parcels: %s, layer 'plots': %d features" % (BUBENEC, report["inputs"]["parcels"]["features"]), log)
        self.assertIn("structures: 406", log)
        self.assertNotIn('"algorithm"', log)

    def test_neighbours_log_lists_the_nearest(self):
        feedback = QgsProcessingFeedback()
        results = processing.run("urbandict:neighbours", {"PARCELS": BUBENEC + "|layername=plots", "FID": 1, "K": 3},
                                 feedback=feedback)
        import json
        nearest = json.loads(results["REPORT"])["neighbours"]["neighbours"]
        log = feedback.textLog().split("\nResults: ")[0]
        self.assertIn("neighbours: %d nearest of structure" % len(nearest), log)
        self.assertIn("  structure %d (fid %d): " % (nearest[0]["structure_id"], nearest[0]["source_fid"]), log)
        self.assertNotIn('"neighbours"', log)


if __name__ == "__main__":
    program = unittest.main(verbosity=2, exit=False)
    QgsProject.instance().removeAllMapLayers()
    ok = program.result.wasSuccessful()
    del program
    gc.collect()
    QGS.exitQgis()
    sys.exit(0 if ok else 1)
