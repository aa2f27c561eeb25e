"""The Python binding (plugin/python/urbandict.py) over the real library and the sample data.

Run by CTest with Debian's /usr/bin/python3:
    python_binding_test.py  (URBANDICT_LIBRARY, URBANDICT_PYTHON, URBANDICT_SAMPLE_DATA,
                             URBANDICT_TEST_DATA and URBANDICT_SCRATCH set by CMake)
"""

import gc
import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import unittest

sys.path.insert(0, os.environ["URBANDICT_PYTHON"])
import urbandict  # noqa: E402
from osgeo import ogr  # noqa: E402

SAMPLE = os.environ["URBANDICT_SAMPLE_DATA"]
TESTDATA = os.environ["URBANDICT_TEST_DATA"]
BUBENEC = os.path.join(SAMPLE, "bubenec.gpkg")
BUBENEC_INPUT = {"parcels": BUBENEC, "parcels_layer": "plots",
                 "buildings": BUBENEC, "buildings_layer": "buildings"}


def without_timings(report):
    """A report without its "timing" members, the only ones that differ between identical runs."""
    if isinstance(report, dict):
        return {k: without_timings(v) for k, v in report.items() if k != "timing"}
    if isinstance(report, list):
        return [without_timings(v) for v in report]
    return report


def build_parameters(output, **more):
    p = dict(BUBENEC_INPUT, eps=1.0, output=output)
    p.update(more)
    return p


class Scratch(unittest.TestCase):
    def setUp(self):
        os.makedirs(os.environ["URBANDICT_SCRATCH"], exist_ok=True)
        self.dir = tempfile.mkdtemp(prefix="binding-", dir=os.environ["URBANDICT_SCRATCH"])

    def tearDown(self):
        shutil.rmtree(self.dir, ignore_errors=True)


class Library(Scratch):
    def test_versions_agree_with_the_header(self):
        header = os.path.join(os.path.dirname(os.environ["URBANDICT_PYTHON"]), "capi", "urbandict.h")
        with open(header) as f:
            text = f.read()
        self.assertIn('#define UD_VERSION        "%s"' % urbandict.version(), text)
        self.assertEqual(urbandict.abi_version(), urbandict.ABI_VERSION)
        major, minor, patch = (int(x) for x in urbandict.version().split("."))
        self.assertEqual(urbandict.version_number(), major * 1000000 + minor * 1000 + patch)
        self.assertEqual(os.path.realpath(urbandict.library_path()),
                         os.path.realpath(os.environ["URBANDICT_LIBRARY"]))

    def test_status_codes_and_version_agree_with_the_header_and_cmake(self):
        # The binding's copies of the header's codes (statuses, log levels, the ABI version),
        # and the version CMake's project() declares: one value each, wherever it is written.
        capi = os.path.join(os.path.dirname(os.environ["URBANDICT_PYTHON"]), "capi")
        with open(os.path.join(capi, "urbandict.h")) as f:
            header = f.read()
        codes = dict(re.findall(r"^#define UD_([A-Z_]+)\s+(-?\d+)\b", header, re.M))
        for name in ("OK", "ERROR", "MISUSE", "NOMEM", "BAD_REQUEST", "INPUT_OPEN", "INPUT_INVALID", "OUTPUT",
                     "INTERRUPTED", "ABI_VERSION", "LOG_WARNING", "LOG_NOTICE"):
            self.assertIn(name, codes, name)
            self.assertEqual(getattr(urbandict, name), int(codes[name]), name)
        statuses = {n for n in codes if n not in ("ABI_VERSION",) and not n.startswith(("VERSION", "LOG_"))}
        self.assertEqual({n for n in statuses if not hasattr(urbandict, n)}, set(), "codes the binding lacks")
        with open(os.path.join(os.path.dirname(os.path.dirname(capi)), "CMakeLists.txt")) as f:
            declared = re.search(r"project\(urbandict VERSION (\d+\.\d+\.\d+)", f.read()).group(1)
        self.assertEqual(declared, urbandict.version())

    def test_errstr(self):
        self.assertEqual(urbandict.errstr(urbandict.INTERRUPTED), "user interrupt")
        self.assertEqual(urbandict.errstr(urbandict.BAD_REQUEST), "bad request")
        self.assertEqual(urbandict.errstr(12345), "unknown status")
        # An Error words its status without the library (which may be what failed to load),
        # in the library's own words.
        for code in list(range(-1, 50)) + [12345]:
            self.assertEqual(urbandict.Error("x", code).status, urbandict.errstr(code), code)

    def test_algorithms_are_described(self):
        algorithms = {a["id"]: a for a in urbandict.algorithms()}
        self.assertTrue({"inspect", "build", "compare", "neighbours"} <= set(algorithms))
        eps = [p for p in algorithms["build"]["parameters"] if p["id"] == "eps"][0]
        self.assertEqual(eps["type"], "number")
        self.assertTrue(eps["required"])
        self.assertIn("structures", algorithms["build"]["outputs"])

    def _python(self, code, env):
        return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)

    def test_finds_the_library_next_to_the_module(self):
        # As the QGIS plugin zip ships them: module and library side by side, no variable.
        with tempfile.TemporaryDirectory(dir=self.dir) as d:
            shutil.copy(os.path.join(os.environ["URBANDICT_PYTHON"], "urbandict.py"), d)
            shutil.copy(os.environ["URBANDICT_LIBRARY"], os.path.join(d, "liburbandict.so.1"))
            env = {k: v for k, v in os.environ.items() if k != "URBANDICT_LIBRARY"}
            r = self._python("import sys; sys.path.insert(0, %r); import urbandict; "
                             "print(urbandict.library_path()); print(urbandict.version())" % d, env)
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertEqual(r.stdout.split()[0], os.path.join(d, "liburbandict.so.1"))

    def test_a_wrong_library_variable_is_an_error(self):
        env = dict(os.environ, URBANDICT_LIBRARY="/nowhere/liburbandict.so.1")
        r = self._python("import sys; sys.path.insert(0, %r); import urbandict\n"
                         "try:\n    urbandict.version()\nexcept urbandict.Error as e:\n"
                         "    print(e.message); sys.exit(3)" % os.environ["URBANDICT_PYTHON"], env)
        self.assertEqual(r.returncode, 3, r.stderr)
        self.assertIn("/nowhere/liburbandict.so.1", r.stdout)


class Runs(Scratch):
    def test_inspect_report(self):
        report = urbandict.run("inspect", BUBENEC_INPUT)
        self.assertEqual(report["structures"]["count"], 406)
        self.assertEqual(report["inputs"]["parcels"]["crs"]["authority"], "EPSG:3857")

    def test_build_writes_the_declared_layers(self):
        out = os.path.join(self.dir, "bubenec.gpkg")
        seen = []
        report = urbandict.run("build", build_parameters(out), lambda f, m: seen.append((f, m)))
        self.assertEqual(report["output"]["path"], out)
        ds = ogr.Open(out)
        names = [layer["name"] for layer in report["output"]["layers"]]
        declared = [a for a in urbandict.algorithms() if a["id"] == "build"][0]["outputs"]
        # The report lists the layers the algorithm declares (the list grows with the engine),
        # and GDAL reads each with the count reported.
        self.assertEqual(sorted(names), sorted(declared))
        self.assertEqual(ds.GetLayerByName("structures").GetFeatureCount(), 406)
        for layer in report["output"]["layers"]:
            self.assertEqual(ds.GetLayerByName(layer["name"]).GetFeatureCount(), layer["features"])
        ds = None
        fractions = [f for f, _ in seen]
        self.assertGreater(len(seen), 3)
        self.assertEqual(fractions, sorted(fractions))
        self.assertEqual(fractions[-1], 1.0)
        self.assertTrue(all(isinstance(m, str) for _, m in seen))

    def test_errors_carry_the_engine_message_and_code(self):
        with self.assertRaises(urbandict.Error) as caught:
            urbandict.run("build", build_parameters(os.path.join(self.dir, "x.gpkg"), eps=0))
        self.assertEqual(caught.exception.code, urbandict.BAD_REQUEST)
        self.assertIn("parameters.eps: must be greater than 0", caught.exception.message)
        self.assertIn("bad request", str(caught.exception))
        with self.assertRaises(urbandict.Error) as caught:
            urbandict.run("inspect", {"parcels": "/nowhere/x.gpkg"})
        self.assertEqual(caught.exception.code, urbandict.INPUT_OPEN)
        self.assertIn("'/nowhere/x.gpkg' does not exist", caught.exception.message)
        with self.assertRaises(urbandict.Error) as caught:
            urbandict.run("build", build_parameters(BUBENEC))
        self.assertEqual(caught.exception.code, urbandict.OUTPUT)
        self.assertEqual(os.listdir(self.dir), [])

    def test_progress_returning_false_cancels_and_leaves_nothing(self):
        out = os.path.join(self.dir, "cancelled.gpkg")
        with self.assertRaises(urbandict.Interrupted) as caught:
            urbandict.run("build", build_parameters(out), lambda f, m: f < 0.3)
        self.assertEqual(caught.exception.code, urbandict.INTERRUPTED)
        self.assertIsNone(caught.exception.__cause__)
        self.assertEqual(os.listdir(self.dir), [])

    def test_an_exception_in_the_callback_stops_the_run_and_is_raised(self):
        out = os.path.join(self.dir, "raised.gpkg")

        def failing(fraction, message):
            if fraction >= 0.3:
                raise ValueError("callback failed at %.2f" % fraction)

        with self.assertRaises(urbandict.Interrupted) as caught:
            urbandict.run("build", build_parameters(out), failing)
        self.assertIsInstance(caught.exception.__cause__, ValueError)
        self.assertEqual(os.listdir(self.dir), [])

    def test_the_callback_survives_garbage_collection_during_the_run(self):
        # The ctypes callback object must be held for the whole call; collecting inside the
        # callback would crash the process if it were not.
        calls = []

        def collecting(fraction, message):
            gc.collect()
            calls.append(fraction)

        urbandict.run("inspect", BUBENEC_INPUT, collecting)
        self.assertEqual(calls[-1], 1.0)

    def test_cancel_from_another_thread(self):
        out = os.path.join(self.dir, "t.gpkg")
        started = threading.Event()
        with urbandict.Context() as ctx:
            def cancel_when_started():
                started.wait(60)
                ctx.cancel()
            canceller = threading.Thread(target=cancel_when_started)
            canceller.start()
            with self.assertRaises(urbandict.Interrupted):
                ctx.run("build", build_parameters(out), lambda f, m: started.set())
            canceller.join()
            self.assertEqual(os.listdir(self.dir), [])
            # The next run on the same context is not affected by the old cancel.
            self.assertEqual(ctx.run("inspect", BUBENEC_INPUT)["structures"]["count"], 406)

    def test_two_threads_two_contexts_match_sequential_runs(self):
        shapefile = os.path.join(TESTDATA, "alexandria_buildings_ftus.shp")
        jobs = {
            "bubenec": ("build", build_parameters(os.path.join(self.dir, "a.gpkg"))),
            "alexandria": ("build", {"buildings": shapefile, "height_field": "HEIGHT", "eps": 1.0,
                                     "output": os.path.join(self.dir, "b.gpkg")}),
        }

        def run_job(key, results):
            algorithm, parameters = jobs[key]
            with urbandict.Context() as ctx:
                results[key] = json.dumps(without_timings(ctx.run(algorithm, parameters)), sort_keys=True)

        def digests():
            out = {}
            for key, (_, parameters) in jobs.items():
                with open(parameters["output"], "rb") as f:
                    out[key] = hashlib.sha256(f.read()).hexdigest()
            return out

        sequential = {}
        for key in jobs:
            run_job(key, sequential)
        before = digests()
        for _, p in jobs.values():
            os.remove(p["output"])
        parallel = {}
        threads = [threading.Thread(target=run_job, args=(k, parallel)) for k in jobs]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        self.assertEqual(parallel, sequential)
        self.assertEqual(digests(), before)

    def test_one_context_refuses_two_concurrent_runs(self):
        with urbandict.Context() as ctx:
            inner = []

            def reenter(fraction, message):
                if not inner:
                    try:
                        ctx.run("inspect", BUBENEC_INPUT)
                    except urbandict.Error as e:
                        inner.append(e)

            ctx.run("inspect", BUBENEC_INPUT, reenter)
            self.assertEqual(inner[0].code, urbandict.MISUSE)

    def test_a_cancel_before_the_run_cancels_that_run_only(self):
        out = os.path.join(self.dir, "pre.gpkg")
        with urbandict.Context() as ctx:
            ctx.cancel()
            with self.assertRaises(urbandict.Interrupted):
                ctx.run("build", build_parameters(out))
            self.assertEqual(os.listdir(self.dir), [])
            self.assertEqual(ctx.run("inspect", BUBENEC_INPUT)["structures"]["count"], 406)

    def test_log_hears_warnings_failed_runs_included(self):
        shapefile = os.path.join(TESTDATA, "bad", "plots_nodbf.shp")
        heard = []
        with urbandict.Context() as ctx:
            ctx.set_log(lambda level, message: heard.append((level, message)))
            report = ctx.run("inspect", {"parcels": shapefile})
            for warning in report["warnings"]:
                self.assertIn((urbandict.LOG_WARNING, warning), heard)
            self.assertTrue(any(level == urbandict.LOG_NOTICE for level, _ in heard))
            del heard[:]
            with self.assertRaises(urbandict.Error) as caught:
                ctx.run("inspect", {"parcels": shapefile, "buildings": "/nowhere/b.gpkg"})
            self.assertEqual(caught.exception.code, urbandict.INPUT_OPEN)
            self.assertTrue(any(level == urbandict.LOG_WARNING and "no .dbf" in message
                                for level, message in heard), heard)
            ctx.set_log(None)
            del heard[:]
            ctx.run("inspect", {"parcels": shapefile})
            self.assertEqual(heard, [])

    def test_threads_change_no_byte(self):
        digests = []
        out = os.path.join(self.dir, "t.gpkg")  # the same path: the run table records it
        for threads in (1, 2):
            urbandict.run("build", build_parameters(out), threads=threads)
            with open(out, "rb") as f:
                digests.append(hashlib.sha256(f.read()).hexdigest())
            os.remove(out)
        self.assertEqual(digests[0], digests[1])
        with urbandict.Context() as ctx:
            with self.assertRaises(urbandict.Error) as caught:
                ctx.set_threads(-1)
            self.assertEqual(caught.exception.code, urbandict.MISUSE)

    def test_check_says_what_the_run_would_without_running(self):
        out = os.path.join(self.dir, "checked.gpkg")
        urbandict.check("build", build_parameters(out))
        self.assertEqual(os.listdir(self.dir), [])
        with self.assertRaises(urbandict.Error) as caught:
            urbandict.check("build", build_parameters(out, eps=0))
        self.assertEqual(caught.exception.code, urbandict.BAD_REQUEST)
        self.assertIn("parameters.eps: must be greater than 0", caught.exception.message)
        with self.assertRaises(urbandict.Error) as caught:
            urbandict.check("inspect", {"parcels": os.path.join(self.dir, "missing.gpkg")})
        self.assertEqual(caught.exception.code, urbandict.INPUT_OPEN)
        self.assertIn("does not exist", caught.exception.message)

    def test_closed_context(self):
        ctx = urbandict.Context()
        ctx.close()
        ctx.close()
        with self.assertRaises(urbandict.Error) as caught:
            ctx.run("inspect", BUBENEC_INPUT)
        self.assertEqual(caught.exception.code, urbandict.MISUSE)


if __name__ == "__main__":
    unittest.main(verbosity=2)
