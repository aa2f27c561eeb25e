"""The plugin zip loads on a QGIS machine that has nothing but QGIS.

- Every shared library in the zip needs only libraries that are in the zip or that a package
  of `apt-cache depends --recurse qgis` provides (read with readelf -d, mapped to packages
  with dpkg -S).
- liburbandict.so.1 looks beside itself first (RUNPATH $ORIGIN) and finds the zip's
  GeographicLib and KISS FFT there.
- With the system's GeographicLib and KISS FFT deleted (in an overlay, in a private mount
  namespace), the unpacked zip's library loads with LD_LIBRARY_PATH empty, and the same zip
  without its KISS FFT fails with a message naming it: from the binding (LibraryError) and
  from qgis_process (the provider loads, says why it has no algorithms, and nothing aborts).

Run by CTest with Debian's /usr/bin/python3; the namespace cases need root, unshare and overlayfs.
"""

import os
import re
import shutil
import subprocess
import sys
import unittest
import zipfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import qgis_support as qs  # noqa: E402

ZIP = os.environ["URBANDICT_QGIS_ZIP"]
HIDDEN = ("libGeographicLib.so.23", "libkissfft-float.so.131")  # what no QGIS package brings, bundled
BUNDLED = "libkissfft-float.so.131"


def dynamic_section(path):
    """(NEEDED sonames, RUNPATH) of a shared library, from readelf -d."""
    out = subprocess.run(["readelf", "-d", path], capture_output=True, text=True, check=True).stdout
    needed = re.findall(r"\(NEEDED\)\s+Shared library: \[([^\]]+)\]", out)
    runpath = re.findall(r"\((?:RUNPATH|RPATH)\)\s+Library (?:runpath|rpath): \[([^\]]+)\]", out)
    return needed, runpath


def system_path(soname):
    """Where the dynamic linker's cache has a library, or None."""
    out = subprocess.run(["/sbin/ldconfig", "-p"], capture_output=True, text=True, check=True).stdout
    for line in out.splitlines():
        name, _, path = line.strip().partition(" => ")
        if name.split(" ")[0] == soname and "x86-64" in name:
            return path
    return None


def packages_of(soname):
    """The Debian packages holding a file named soname."""
    r = subprocess.run(["dpkg", "-S", "*/" + soname], capture_output=True, text=True)
    found = set()
    for line in r.stdout.splitlines():
        packages, _, path = line.partition(": ")
        if os.path.basename(path) == soname:
            found |= {p.strip().split(":")[0] for p in packages.split(",")}
    return found


def qgis_dependencies():
    """Every package `apt-cache depends --recurse qgis` reaches (hard dependencies only)."""
    out = subprocess.run(["apt-cache", "depends", "--recurse", "--no-recommends", "--no-suggests",
                          "--no-conflicts", "--no-breaks", "--no-replaces", "--no-enhances", "qgis"],
                         capture_output=True, text=True, check=True).stdout
    names = set()
    for line in out.splitlines():
        token = line.split(":", 1)[1] if ":" in line else line
        token = token.strip().strip("<>")
        if token:
            names.add(token)
    return names


def can_hide_libraries():
    return os.geteuid() == 0 and shutil.which("unshare") and subprocess.run(
        ["unshare", "-m", "true"], capture_output=True).returncode == 0


def hidden_run(command, env):
    """Runs command (a list) on a system where HIDDEN are not installed: in a mount namespace
    of its own, an overlay over each one's directory in which their files are deleted, so the
    dynamic linker finds them nowhere, as on a machine without them."""
    folders = sorted({os.path.dirname(os.path.realpath(system_path(soname)))
                      for soname in HIDDEN if system_path(soname)})
    steps = []
    for folder in folders:
        layer = qs.scratch_dir("overlay")
        upper, work = os.path.join(layer, "upper"), os.path.join(layer, "work")
        os.makedirs(upper)
        os.makedirs(work)
        steps.append("mount -t overlay overlay -o lowerdir=%s,upperdir=%s,workdir=%s %s"
                     % (folder, upper, work, folder))
    steps += ["rm -f %s" % " ".join("%s/%s*" % (folder, soname) for folder in folders for soname in HIDDEN)]
    script = " && ".join(steps + ['exec "$@"'])
    return subprocess.run(["unshare", "-m", "--propagation", "private", "sh", "-c", script, "sh"] + command,
                          env=env, capture_output=True, text=True, timeout=300)


# Loads the binding the zip ships, from the unpacked plugin folder given as argv[1].
LOAD = """
import sys
sys.path.insert(0, sys.argv[1])
import urbandict
try:
    print("loaded", urbandict.version(), urbandict.library_path())
except urbandict.LibraryError as e:
    print("LibraryError", str(e), "missing=%s" % ",".join(e.missing))
"""


class ZipLibrariesTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.dir = qs.scratch_dir("zip-libraries")
        cls.plugins = os.path.join(cls.dir, "plugins")
        with zipfile.ZipFile(ZIP) as z:
            cls.names = z.namelist()
            z.extractall(cls.plugins)
        cls.libs = os.path.join(cls.plugins, "urbandict", "libs")

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.dir, ignore_errors=True)

    def clean_env(self):
        # Nothing of the test environment: no URBANDICT_LIBRARY, an empty LD_LIBRARY_PATH.
        return {"PATH": "/usr/bin:/bin:/usr/sbin:/sbin", "LD_LIBRARY_PATH": "", "LANG": "C.UTF-8"}

    def test_every_needed_library_is_in_the_zip_or_comes_with_qgis(self):
        shared = [n for n in self.names if re.search(r"\.so(\.[0-9]+)*$", n)]
        self.assertIn("urbandict/libs/liburbandict.so.1", shared)
        self.assertIn("urbandict/libs/" + BUNDLED, shared)
        in_zip = {os.path.basename(n) for n in shared}
        with_qgis = qgis_dependencies()
        self.assertIn("libgdal32", with_qgis)  # the listing is the real one
        for name in shared:
            needed, _ = dynamic_section(os.path.join(self.plugins, name))
            for soname in needed:
                if soname in in_zip:
                    continue
                packages = packages_of(soname)
                self.assertTrue(packages & with_qgis,
                                "%s needs %s (package %s), which no dependency of qgis brings and "
                                "the zip does not hold" % (name, soname, ", ".join(sorted(packages)) or "?"))

    def test_the_library_looks_beside_itself_first(self):
        needed, runpath = dynamic_section(os.path.join(self.libs, "liburbandict.so.1"))
        self.assertEqual(runpath, ["$ORIGIN"])  # exactly: no empty entry, which means "."
        # The zip's copies are the ones the linker takes, though the system has them too.
        ldd = subprocess.run(["ldd", os.path.join(self.libs, "liburbandict.so.1")], env=self.clean_env(),
                             capture_output=True, text=True, check=True).stdout
        for soname in HIDDEN:
            self.assertIn(soname, needed)
            self.assertIn("%s => %s" % (soname, os.path.join(self.libs, soname)), ldd)

    @unittest.skipUnless(can_hide_libraries(), "needs root, unshare -m and overlayfs to hide the system's libraries")
    def test_loads_with_the_system_libraries_hidden(self):
        r = hidden_run(["/usr/bin/python3", "-c", LOAD, self.libs], self.clean_env())
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("loaded ", r.stdout, r.stderr)
        self.assertIn(os.path.join(self.libs, "liburbandict.so.1"), r.stdout)

    @unittest.skipUnless(can_hide_libraries(), "needs root, unshare -m and overlayfs to hide the system's libraries")
    def test_a_missing_library_is_named_by_the_binding_and_by_qgis(self):
        broken = os.path.join(self.dir, "broken")
        shutil.copytree(self.plugins, broken)
        os.remove(os.path.join(broken, "urbandict", "libs", BUNDLED))
        libs = os.path.join(broken, "urbandict", "libs")
        # The control: with the system's copy hidden and the zip's removed, loading fails, and
        # the binding says which library is missing (str() of its error never fails).
        r = hidden_run(["/usr/bin/python3", "-c", LOAD, libs], self.clean_env())
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("LibraryError liburbandict cannot be loaded: ", r.stdout)
        self.assertIn("It needs %s, which the dynamic linker does not find" % BUNDLED, r.stdout)
        self.assertIn("missing=%s" % BUNDLED, r.stdout)
        # QGIS: enabling the plugin does not abort, the provider is there with no algorithms,
        # and qgis_process says why.
        home = qs.scratch_dir("zip-broken-home")
        env = qs.qgis_environment(home)
        # A fresh profile in which the plugin is not enabled yet: `plugins enable` loads it,
        # which is where a failing error message aborted QGIS.
        with open(os.path.join(home, ".local/share/QGIS/QGIS3/profiles/default/QGIS/QGIS3.ini"), "w") as f:
            f.write("[PythonPlugins]\n")
        env["QGIS_PLUGINPATH"] = broken
        env["LD_LIBRARY_PATH"] = ""
        try:
            enable = hidden_run([qs.QGIS_PROCESS, "plugins", "enable", "urbandict"], env)
            self.assertEqual(enable.returncode, 0, enable.stdout + enable.stderr)
            self.assertNotIn("str() failed", enable.stderr)
            listing = hidden_run([qs.QGIS_PROCESS, "list"], env)
            self.assertEqual(listing.returncode, 0, listing.stderr)
            self.assertNotIn("urbandict:build", listing.stdout)
            self.assertIn("urbandict: the urbandict algorithms are not available: liburbandict cannot "
                          "be loaded", listing.stderr)
            self.assertIn("It needs %s" % BUNDLED, listing.stderr)
            self.assertNotIn("str() failed", listing.stderr)
        finally:
            shutil.rmtree(home, ignore_errors=True)


if __name__ == "__main__":
    unittest.main(verbosity=2)
