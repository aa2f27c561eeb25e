"""What the QGIS tests share: a throwaway QGIS profile with the urbandict plugin enabled, and
qgis_process.bin run headless in it."""

import json
import os
import shutil
import subprocess
import tempfile

QGIS_PROCESS = "/usr/bin/qgis_process.bin"  # /usr/bin/qgis_process, Debian's wrapper, fails
PLUGIN_DIR = os.environ["URBANDICT_QGIS_PLUGIN_DIR"]  # holds the staged urbandict/ of the zip
TESTDATA = os.environ["URBANDICT_TEST_DATA"]
SCRATCH = os.environ["URBANDICT_SCRATCH"]


def scratch_dir(hint):
    os.makedirs(SCRATCH, exist_ok=True)
    return tempfile.mkdtemp(prefix=hint + "-", dir=SCRATCH)


# QGIS writes beside what it opens (a GeoPackage's header bytes, a raster's statistics in an
# .aux.xml): the tests open a copy of the sample data, never the repository's own files.
SAMPLE = shutil.copytree(os.environ["URBANDICT_SAMPLE_DATA"], os.path.join(scratch_dir("sample"), "sample_gpkg"))


def qgis_environment(home):
    """Environment for a headless QGIS whose profile lives in `home` and loads our plugin."""
    profile = os.path.join(home, ".local/share/QGIS/QGIS3/profiles/default/QGIS")
    os.makedirs(profile, exist_ok=True)
    os.chmod(home, 0o700)  # Qt insists on a private runtime directory
    # A plugin on QGIS_PLUGINPATH is only listed until it is enabled in the profile.
    with open(os.path.join(profile, "QGIS3.ini"), "w") as f:
        f.write("[PythonPlugins]\nurbandict=true\n")
    env = dict(os.environ)
    env.update(HOME=home, XDG_RUNTIME_DIR=home, QT_QPA_PLATFORM="offscreen",
               QGIS_PLUGINPATH=PLUGIN_DIR)
    # The plugin must find the library it ships, not the one the other tests point at.
    env.pop("URBANDICT_LIBRARY", None)
    return env


class QgisProcess:
    def __init__(self, hint):
        self.home = scratch_dir(hint + "-home")
        self.env = qgis_environment(self.home)

    def __call__(self, *args, timeout=300):
        return subprocess.run([QGIS_PROCESS] + list(args), env=self.env, capture_output=True,
                              text=True, timeout=timeout, cwd=self.home)

    def run_json(self, algorithm, **parameters):
        """Runs an algorithm with --json; returns (exit code, parsed JSON or None, stdout+stderr)."""
        args = ["run", algorithm, "--json", "--"] + ["%s=%s" % kv for kv in parameters.items()]
        r = self(*args)
        try:
            start = r.stdout.index("{")
            parsed = json.loads(r.stdout[start:])
        except ValueError:
            parsed = None
        return r.returncode, parsed, r.stdout + r.stderr

    def close(self):
        shutil.rmtree(self.home, ignore_errors=True)
