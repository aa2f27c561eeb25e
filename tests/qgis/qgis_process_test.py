"""The urbandict provider in the real QGIS, through qgis_process.bin headless: it lists the
algorithms the library describes, builds from a GeoPackage and from a Shapefile (outputs
checked with GDAL), cuts a build at a smaller eps and at a words target, synthesizes another city in the style of a
build, inspects with a raster, and turns bad parameters into clear errors."""

import json
import os
import shutil
import subprocess
import sys
import unittest

from osgeo import ogr

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import qgis_support as qs  # noqa: E402

sys.path.insert(0, os.path.join(qs.PLUGIN_DIR, "urbandict", "libs"))
import urbandict as ud  # noqa: E402  (the binding as the zip ships it)

BUBENEC = os.path.join(qs.SAMPLE, "bubenec.gpkg")
SHAPEFILE = os.path.join(qs.TESTDATA, "alexandria_buildings_ftus.shp")


def layers_of(path):
    ds = ogr.Open(path)
    try:
        return {ds.GetLayer(i).GetName(): ds.GetLayer(i).GetFeatureCount()
                for i in range(ds.GetLayerCount())}
    finally:
        ds = None


class QgisProcessTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.qgis = qs.QgisProcess("qgis-process")
        cls.descriptions = {a["id"]: a for a in ud.algorithms()}

    @classmethod
    def tearDownClass(cls):
        cls.qgis.close()

    def setUp(self):
        self.dir = qs.scratch_dir("out")

    def tearDown(self):
        shutil.rmtree(self.dir, ignore_errors=True)

    def build_bubenec(self, eps, output, **extra):
        """urbandict:build on a copy of the Bubeneč sample (QGIS rewrites the header bytes of a
        GeoPackage it opens), plots with their buildings; returns the run's JSON result."""
        copy = os.path.join(self.dir, "bubenec-input.gpkg")
        if not os.path.exists(copy):
            shutil.copyfile(BUBENEC, copy)
        code, result, log = self.qgis.run_json(
            "urbandict:build", PARCELS=copy + "|layername=plots",
            BUILDINGS=copy + "|layername=buildings", EPS=eps, OUTPUT=output, **extra)
        self.assertEqual(code, 0, log)
        return result

    def test_lists_every_algorithm_of_the_library(self):
        r = self.qgis("list")
        # qgis_process exits 0 even when a plugin fails to load: the listing is the proof.
        self.assertEqual(r.returncode, 0, r.stderr)
        listed = sorted(line.split("\t")[1].split(":")[1] for line in r.stdout.splitlines()
                        if line.startswith("\turbandict:"))
        self.assertEqual(listed, sorted(self.descriptions))
        self.assertIn("urbandict:build\tBuild dictionary", r.stdout)
        self.assertIn("urbandict:inspect\tInspect inputs", r.stdout)

    def test_the_zip_installs_and_lists_the_algorithms(self):
        # What "Install from ZIP" does: unpack into a plugin folder. Nothing from the build
        # tree is needed then: the library and the binding are inside.
        import zipfile
        plugins = os.path.join(self.dir, "plugins")
        with zipfile.ZipFile(os.environ["URBANDICT_QGIS_ZIP"]) as z:
            names = z.namelist()
            z.extractall(plugins)
        for required in ("urbandict/metadata.txt", "urbandict/__init__.py",
                         "urbandict/libs/urbandict.py", "urbandict/libs/liburbandict.so.1"):
            self.assertIn(required, names)
        # zipfile drops the modes, as QGIS's installer (also zipfile) does: dlopen needs none.
        self.assertFalse(os.stat(os.path.join(plugins, "urbandict", "libs", "liburbandict.so.1")).st_mode & 0o111)
        qgis = qs.QgisProcess("zip")
        try:
            qgis.env["QGIS_PLUGINPATH"] = plugins
            r = qgis("list")
            self.assertIn("urbandict:build\tBuild dictionary", r.stdout, r.stderr)
            out = os.path.join(self.dir, "from-zip.gpkg")
            code, result, log = qgis.run_json("urbandict:build", PARCELS=BUBENEC + "|layername=plots",
                                              EPS=1.0, OUTPUT=out)
            self.assertEqual(code, 0, log)
            self.assertEqual(layers_of(out)["structures"], 406)
        finally:
            qgis.close()

    def test_help_shows_every_parameter_of_the_json(self):
        for algorithm, description in self.descriptions.items():
            r = self.qgis("help", "urbandict:" + algorithm)
            self.assertEqual(r.returncode, 0, r.stderr)
            for p in description["parameters"]:
                if p["role"] in ("layer_name", "overwrite", "distributed_task"):
                    continue  # taken from the layer's URI / the save dialog / run by workers, not asked for
                # Labelled with the schema's title, the description printed once, then the
                # default and range.
                self.assertIn("\n%s: %s\n" % (p["id"].upper(), p["title"]), r.stdout, (algorithm, p["id"]))
                self.assertEqual(r.stdout.count(p["description"][:60]), 1, (algorithm, p["id"]))
            self.assertNotIn("\nOVERWRITE: ", r.stdout)
        r = self.qgis("help", "urbandict:build")
        self.assertIn("MIN_IOU: Minimum IoU\n", r.stdout)
        self.assertIn("(Default 0; at least 0; at most 1.)", r.stdout)
        self.assertIn("<b>Error bound ε (m)</b> (EPS): greater than 0; at most 10000", r.stdout)
        self.assertIn("(Default rms; one of 0: rms, 1: max.)", r.stdout)

    def test_build_on_the_sample_geopackage(self):
        out = os.path.join(self.dir, "bubenec.gpkg")
        code, result, log = self.qgis.run_json(
            "urbandict:build", PARCELS=BUBENEC + "|layername=plots",
            BUILDINGS=BUBENEC + "|layername=buildings", EPS=1.0, OUTPUT=out)
        self.assertEqual(code, 0, log)
        results = result["results"]
        self.assertEqual(results["OUTPUT"], out)
        in_file = layers_of(out)
        report = json.loads(results["REPORT"])
        declared = self.descriptions["build"]["outputs"]
        written = {layer["name"]: layer["features"] for layer in report["output"]["layers"]}
        # Every declared layer is written, with the count GDAL reads back (the file may hold
        # more tables, such as the mapping tables of related-tables relations).
        self.assertEqual(sorted(written), sorted(declared))
        for name, count in written.items():
            self.assertEqual(in_file[name], count, name)
        self.assertEqual(written["structures"], 406)
        self.assertEqual(written["rejected"], 1)
        # LAYERS lists every written layer as a QGIS URI, in the declared order.
        self.assertEqual(results["LAYERS"], ["%s|layername=%s" % (out, n) for n in declared])
        self.assertEqual(report["structures"]["count"], 406)
        self.assertEqual(report["inputs"]["buildings"]["layer"], "buildings")
        ds = ogr.Open(out)
        structures = ds.GetLayerByName("structures")
        self.assertEqual(structures.GetSpatialRef().GetAuthorityCode(None), "3857")
        with_buildings = sum(1 for f in structures if f.GetField("building_count") > 0)
        self.assertEqual(with_buildings, report["structures"]["with_buildings"])
        ds = None

    def test_report_of_a_build_and_build_with_its_report(self):
        out = os.path.join(self.dir, "bubenec.gpkg")
        built_page = os.path.join(self.dir, "from-build.html")
        result = self.build_bubenec(1.0, out, REPORT_HTML=built_page)
        self.assertEqual(result["results"]["REPORT_HTML"], built_page)
        page = os.path.join(self.dir, "bubenec.html")
        code, result, log = self.qgis.run_json("urbandict:report", RESULT=out, REPORT_HTML=page)
        self.assertEqual(code, 0, log)
        # The page is returned by its path, and it is the page build wrote for the same file.
        self.assertEqual(result["results"]["REPORT_HTML"], page)
        report = json.loads(result["results"]["REPORT"])
        self.assertEqual(report["algorithm"], "report")
        self.assertEqual(report["report"]["words"], layers_of(out)["dictionary"])
        self.assertEqual(report["report"]["bytes"], os.path.getsize(page))
        with open(page, "rb") as a, open(built_page, "rb") as b:
            text = a.read()
            self.assertEqual(text, b.read())
        self.assertIn(b"<svg", text)
        self.assertNotIn(b"<script", text)
        # A file that is not a result (the build's input): a clear QGIS error, no page.
        other = os.path.join(self.dir, "other.html")
        not_a_result = os.path.join(self.dir, "bubenec-input.gpkg")
        code, _, log = self.qgis.run_json("urbandict:report", RESULT=not_a_result, REPORT_HTML=other)
        self.assertNotEqual(code, 0)
        self.assertIn("is not a urbandict result", log)
        self.assertFalse(os.path.exists(other))

    def test_build_on_a_shapefile_with_heights(self):
        # Buildings alone (each its own structure), in US survey feet, heights from HEIGHT.
        out = os.path.join(self.dir, "alexandria.gpkg")
        code, result, log = self.qgis.run_json("urbandict:build", BUILDINGS=SHAPEFILE,
                                               HEIGHT_FIELD="HEIGHT", EPS=0.5, OUTPUT=out)
        self.assertEqual(code, 0, log)
        self.assertEqual(result["results"]["OUTPUT"], out)
        ds = ogr.Open(out)
        structures = ds.GetLayerByName("structures")
        self.assertEqual(structures.GetFeatureCount(), 84)
        self.assertEqual(structures.GetSpatialRef().GetAuthorityCode(None), "2283")
        src = ogr.Open(SHAPEFILE)  # held: its layer dies with it
        heights = {f.GetFID(): f.GetField("HEIGHT") for f in src.GetLayer(0)}
        src = None
        for f in structures:
            self.assertEqual(f.GetField("source"), "buildings")
            self.assertAlmostEqual(f.GetField("height_m"), heights[f.GetField("source_fid")], places=6)
            # Areas in square metres although the layer is in feet (1 ftUS = 0.3048006 m): in
            # ft2 the ratio would be 10.76; the 1 % allows the projection's scale near Alexandria.
            square_feet_in_m2 = 0.304800609601219 ** 2
            ratio = f.GetField("area_m2") / (f.GetGeometryRef().GetArea() * square_feet_in_m2)
            self.assertAlmostEqual(ratio, 1.0, delta=0.01)
        ds = None

    def test_cut_a_build_at_a_smaller_eps_and_at_a_words_target(self):
        built = os.path.join(self.dir, "eps2.gpkg")
        self.build_bubenec(2.0, built)
        cut = os.path.join(self.dir, "cut1.gpkg")
        code, result, log = self.qgis.run_json("urbandict:cut", RESULT=built, EPS=1.0, OUTPUT=cut)
        self.assertEqual(code, 0, log)
        report = json.loads(result["results"]["REPORT"])
        self.assertEqual(report["algorithm"], "cut")
        self.assertEqual(report["cut"]["from_eps"], 2.0)
        written = {layer["name"]: layer["features"] for layer in report["output"]["layers"]}
        self.assertEqual(sorted(written), sorted(self.descriptions["cut"]["outputs"]))
        in_file = layers_of(cut)
        for name, count in written.items():
            self.assertEqual(in_file[name], count, name)
        self.assertEqual(written["instances"], 406)
        self.assertGreater(written["dictionary"], layers_of(built)["dictionary"])
        ds = ogr.Open(cut)
        self.assertLessEqual(max(f.GetField("error_m") for f in ds.GetLayerByName("instances")), 1.0)
        ds = None
        # A words target instead of eps.
        target = os.path.join(self.dir, "w250.gpkg")
        code, result, log = self.qgis.run_json("urbandict:cut", RESULT=built, WORDS=250, OUTPUT=target)
        self.assertEqual(code, 0, log)
        self.assertLessEqual(layers_of(target)["dictionary"], 250)
        # Both, or neither: a clear error, nothing written.
        refused = os.path.join(self.dir, "refused.gpkg")
        code, _, log = self.qgis.run_json("urbandict:cut", RESULT=built, EPS=1.0, WORDS=250, OUTPUT=refused)
        self.assertNotEqual(code, 0)
        self.assertIn("give only one of eps, words", log)
        self.assertFalse(os.path.exists(refused))

    def test_synthesize_another_city_in_the_style_of_a_build(self):
        # On a copy of the sample (QGIS rewrites the header bytes of what it opens).
        tenerife = os.path.join(self.dir, "tenerife-input.gpkg")
        shutil.copyfile(os.path.join(qs.SAMPLE, "tenerife.gpkg"), tenerife)
        built = os.path.join(self.dir, "style.gpkg")
        self.build_bubenec(1.0, built)
        out = os.path.join(self.dir, "synthetic.gpkg")
        code, result, log = self.qgis.run_json(
            "urbandict:synthesize", RESULT=built, PARCELS=tenerife + "|layername=parcels",
            EPS=2.0, SETBACK_M=0.5, OUTPUT=out)
        self.assertEqual(code, 0, log)
        report = json.loads(result["results"]["REPORT"])
        self.assertEqual(report["algorithm"], "synthesize")
        synthesis = report["synthesis"]
        self.assertEqual(synthesis["eps"], 2.0)
        self.assertEqual(synthesis["setback_m"], 0.5)
        self.assertEqual(synthesis["parcels"], 186)
        self.assertGreater(synthesis["fitted"], 0)
        self.assertGreater(synthesis["unfitted"], 0)
        written = {layer["name"]: layer["features"] for layer in report["output"]["layers"]}
        self.assertEqual(sorted(written), sorted(self.descriptions["synthesize"]["outputs"]))
        in_file = layers_of(out)
        for name, count in written.items():
            self.assertEqual(in_file[name], count, name)
        self.assertEqual(written["synthetic_parcels"] + written["unfitted"], 186)
        ds = ogr.Open(out)
        self.assertLessEqual(max(f.GetField("error_m") for f in ds.GetLayerByName("synthetic_parcels")), 2.0)
        reasons = {f.GetField("reason") for f in ds.GetLayerByName("unfitted")}
        self.assertLessEqual(reasons, {"no_word_within_eps", "no_room"})
        ds = None
        # The eps left out: the dictionary's own (1 m), so no more parcels fit than at 2 m.
        again = os.path.join(self.dir, "synthetic-1m.gpkg")
        code, result, log = self.qgis.run_json(
            "urbandict:synthesize", RESULT=built, PARCELS=tenerife + "|layername=parcels", OUTPUT=again)
        self.assertEqual(code, 0, log)
        self.assertEqual(json.loads(result["results"]["REPORT"])["synthesis"]["eps"], 1.0)
        self.assertLessEqual(layers_of(again)["synthetic_parcels"], written["synthetic_parcels"])
        # A plain GeoPackage is not a result: a clear error, nothing written.
        refused = os.path.join(self.dir, "refused.gpkg")
        code, _, log = self.qgis.run_json(
            "urbandict:synthesize", RESULT=tenerife, PARCELS=tenerife + "|layername=parcels", OUTPUT=refused)
        self.assertNotEqual(code, 0)
        self.assertIn("is not a urbandict result", log)
        self.assertFalse(os.path.exists(refused))

    def test_inspect_with_a_raster(self):
        atlanta = os.path.join(qs.SAMPLE, "atlanta.gpkg")
        code, result, log = self.qgis.run_json("urbandict:inspect", BUILDINGS=atlanta,
                                               RASTER=os.path.join(qs.SAMPLE, "atlanta.tif"))
        self.assertEqual(code, 0, log)
        report = json.loads(result["results"]["REPORT"])
        self.assertEqual(report["inputs"]["buildings"]["features"], 43)
        self.assertTrue(report["inputs"]["raster"]["path"].endswith("atlanta.tif"))

    def test_neighbours(self):
        code, result, log = self.qgis.run_json("urbandict:neighbours", PARCELS=BUBENEC + "|layername=plots",
                                               FID=10, K=5)
        self.assertEqual(code, 0, log)
        report = json.loads(result["results"]["REPORT"])
        found = report["neighbours"]["neighbours"]
        self.assertEqual(len(found), 5)
        self.assertEqual(report["neighbours"]["query"]["source_fid"], 10)
        distances = [n["distance"] for n in found]
        self.assertEqual(distances, sorted(distances))

    def test_export_a_result_to_cityjson_and_a_shapefile(self):
        # On a copy of the sample (QGIS rewrites a GeoPackage's header when it opens one).
        tenerife = os.path.join(self.dir, "tenerife.gpkg")
        shutil.copyfile(os.path.join(qs.SAMPLE, "tenerife.gpkg"), tenerife)
        result = os.path.join(self.dir, "result.gpkg")
        code, _, log = self.qgis.run_json("urbandict:build", PARCELS=tenerife + "|layername=parcels",
                                          BUILDINGS=tenerife + "|layername=buildings", FLOORS_FIELD="floors",
                                          EPS=2.0, MIRROR=True, OUTPUT=result)
        self.assertEqual(code, 0, log)
        city = os.path.join(self.dir, "tenerife.city.json")
        code, out, log = self.qgis.run_json("urbandict:export", RESULT=result, FORMAT="cityjson", EXPORT_OUTPUT=city)
        self.assertEqual(code, 0, log)
        # A file, not a layer: returned by its path.
        self.assertEqual(out["results"]["EXPORT_OUTPUT"], city)
        report = json.loads(out["results"]["REPORT"])
        self.assertEqual(report["export"]["crs"]["authority"], "EPSG:32628")
        check = subprocess.run([sys.executable, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "export", "check_export.py"), result,
                                "--cityjson", city, "--min-mirrored", "1"], capture_output=True, text=True)
        self.assertEqual(check.returncode, 0, check.stderr)
        self.assertEqual(json.loads(check.stdout)["cityjson"]["instances"], report["export"]["structures"]["exported"])
        shapefile = os.path.join(self.dir, "words.shp")
        code, out, log = self.qgis.run_json("urbandict:export", RESULT=result, FORMAT="shapefile", EXPORT_OUTPUT=shapefile)
        self.assertEqual(code, 0, log)
        words = layers_of(result)["dictionary"]
        ds = ogr.Open(shapefile)
        layer = ds.GetLayer(0)
        self.assertEqual(layer.GetFeatureCount(), words)
        self.assertEqual(layer.GetSpatialRef().GetAuthorityCode(None), "32628")
        self.assertIn("members", [layer.GetLayerDefn().GetFieldDefn(i).GetName() for i in range(layer.GetLayerDefn().GetFieldCount())])
        ds = None
        # The result is read, never written.
        code, _, log = self.qgis.run_json("urbandict:export", RESULT=result, FORMAT="gpkg", EXPORT_OUTPUT=result, OVERWRITE=True)
        self.assertNotEqual(code, 0)
        self.assertIn("is one of the inputs", log)

    def test_an_engine_error_is_a_clear_qgis_error(self):
        out = os.path.join(self.dir, "zero.gpkg")
        code, _, log = self.qgis.run_json("urbandict:build", PARCELS=BUBENEC + "|layername=plots",
                                          EPS=0, OUTPUT=out)
        self.assertNotEqual(code, 0)
        self.assertIn("Error bound ε (m) (EPS) must be greater than 0, not 0", log)
        self.assertFalse(os.path.exists(out))
        code, _, log = self.qgis.run_json("urbandict:build", PARCELS=BUBENEC + "|layername=plots",
                                          EPS=1, OUTPUT=BUBENEC)
        self.assertNotEqual(code, 0)
        self.assertIn("is one of the inputs", log)

    def test_a_value_outside_the_json_range_is_refused_by_qgis(self):
        # The minimum comes from algorithms.json: QGIS itself refuses before the engine runs.
        out = os.path.join(self.dir, "negative.gpkg")
        code, _, log = self.qgis.run_json("urbandict:build", PARCELS=BUBENEC + "|layername=plots",
                                          EPS=-1, OUTPUT=out)
        self.assertNotEqual(code, 0)
        self.assertIn("EPS", log)
        self.assertFalse(os.path.exists(out))
        code, _, log = self.qgis.run_json("urbandict:build", PARCELS="/nowhere/plots.gpkg",
                                          EPS=1, OUTPUT=out)
        self.assertNotEqual(code, 0)
        self.assertIn("Parcels (PARCELS): the file '/nowhere/plots.gpkg' does not exist", log)
        code, _, log = self.qgis.run_json("urbandict:build", PARCELS=BUBENEC + "|layername=nope",
                                          EPS=1, OUTPUT=out)
        self.assertNotEqual(code, 0)
        self.assertIn("Parcels (PARCELS): '%s' has no layer 'nope' (its layers: " % BUBENEC, log)
        self.assertEqual(os.listdir(self.dir), [])

    def test_qgis_conventions(self):
        # A destination QGIS has confirmed is replaced: a second build to the same file works.
        out = os.path.join(self.dir, "again.gpkg")
        for _ in range(2):
            result = self.build_bubenec(1.0, out, ERROR_NORM=1)
        # An option by its index is that option.
        self.assertEqual(json.loads(result["results"]["REPORT"])["parameters"]["error_norm"], "max")
        # [Save to temporary file] for every export format: the file takes FORMAT's extension.
        extensions = next(p for p in self.descriptions["export"]["parameters"]
                          if p["id"] == "export_output")["extension_by_format"]
        # The image formats cut the words from an orthophoto of the same place.
        imaged = os.path.join(self.dir, "atlanta.gpkg")
        code, _, log = self.qgis.run_json("urbandict:build", BUILDINGS=os.path.join(qs.SAMPLE, "atlanta.gpkg"), EPS=2, OUTPUT=imaged)
        self.assertEqual(code, 0, log)
        for format_, extension in extensions.items():
            image = format_ in ("atlas", "ortho")
            more = {"RASTER": os.path.join(qs.SAMPLE, "atlanta.tif")} if image else {}
            code, exported, log = self.qgis.run_json(
                "urbandict:export", RESULT=imaged if image else out, FORMAT=format_, DEFAULT_HEIGHT_M=9,
                EXPORT_OUTPUT="TEMPORARY_OUTPUT", **more)
            self.assertEqual(code, 0, (format_, log))
            # (qgis_process deletes its temporary folder as it exits: qgis.pyqgis reads the files.)
            path = exported["results"]["EXPORT_OUTPUT"]
            self.assertTrue(path.endswith(extension), (format_, path))


if __name__ == "__main__":
    unittest.main(verbosity=2)
