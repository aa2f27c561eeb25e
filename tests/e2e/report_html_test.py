"""The planners' HTML report on the real sample data, through the CLI: a well-formed page that
needs nothing from outside (no script, no fetch), whose figures are the result's own, the same
bytes on every run, and that really renders: headless Chromium takes a screenshot (kept as a
test artifact under the build directory) that GDAL then reads.

Run by CTest with Debian's /usr/bin/python3; needs the `chromium` package (scripts/setup.sh).
"""

import colorsys
import html.parser
import json
import math
import os
import re
import shutil
import sqlite3
import subprocess
import sys
import unittest
import xml.etree.ElementTree as ET

from osgeo import gdal

gdal.UseExceptions()

CLI = os.environ["URBANDICT_CLI"]
SAMPLE = os.environ["URBANDICT_SAMPLE_DATA"]
ARTIFACTS = os.environ["URBANDICT_ARTIFACTS"]
CHROMIUM = os.environ.get("URBANDICT_CHROMIUM", "/usr/bin/chromium")
BUBENEC = os.path.join(SAMPLE, "bubenec.gpkg")
THUMBNAILS_SHOWN = 60


def run(*args):
    r = subprocess.run([CLI] + list(args), capture_output=True, text=True, timeout=300)
    return r


def id_colour(key):
    # The styles' QGIS expression color_hsva(floor(id * 137.508) % 360, 59, 82).
    hue = math.floor(key * 137.508) % 360
    r, g, b = colorsys.hsv_to_rgb(hue / 360.0, 0.59, 0.82)
    return tuple(int(round(c * 255)) for c in (r, g, b))


VOID = {"meta", "br", "img", "hr", "input", "link"}


class Checker(html.parser.HTMLParser):
    """Balanced tags, and everything a self-contained page must not have."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.stack, self.problems, self.tags = [], [], {}
        self.rows, self.cards, self.figures, self.map_words, self.map_sites = {}, {}, [], 0, 0
        self._cell, self._card, self._text = None, None, ""

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.tags[tag] = self.tags.get(tag, 0) + 1
        if tag in ("script", "iframe", "object", "embed", "link", "img"):
            self.problems.append("a <%s>" % tag)
        for name in ("src", "href", "xlink:href"):
            if name in a:
                self.problems.append("%s=%s" % (name, a[name]))
        if tag == "tr" and "data-key" in a:
            self._cell = [a["data-key"], a["data-value"], None]
        if tag == "td" and self._cell is not None:
            self._text = ""
        if tag == "div" and a.get("class") == "card":
            self._card = a["data-key"]
        if tag == "div" and a.get("class") == "value" and self._card:
            self._text = ""
        if tag == "figure":
            self.figures.append((int(a["data-word"]), int(a["data-members"])))
        if tag == "path" and "data-word" in a:
            self.map_words += 1
        if tag == "path" and "data-cluster" in a:
            self.map_sites += 1
        if tag not in VOID:
            self.stack.append(tag)

    def handle_startendtag(self, tag, attrs):
        # <path .../> inside SVG: an element that closes itself.
        self.handle_starttag(tag, attrs)
        if tag not in VOID:
            self.stack.pop()

    def handle_endtag(self, tag):
        if tag == "td" and self._cell is not None:
            self._cell[2] = self._text.strip()
            self.rows[self._cell[0]] = (self._cell[1], self._cell[2])
            self._cell = None
        if tag == "div" and self._card and self._text:
            self.cards[self._card] = self._text.strip()
            self._card, self._text = None, ""
        if not self.stack or self.stack[-1] != tag:
            self.problems.append("</%s> closes <%s>" % (tag, self.stack[-1] if self.stack else "nothing"))
            return
        self.stack.pop()

    def handle_data(self, data):
        self._text += data


class ReportTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        os.makedirs(ARTIFACTS, exist_ok=True)
        cls.dir = os.path.join(ARTIFACTS, "report")
        shutil.rmtree(cls.dir, ignore_errors=True)
        os.makedirs(cls.dir)
        cls.result = os.path.join(cls.dir, "bubenec.gpkg")
        cls.page = os.path.join(cls.dir, "bubenec.html")
        cls.built_page = os.path.join(cls.dir, "from-build.html")
        b = run("build", "--parcels", BUBENEC, "--parcels-layer", "plots", "--buildings", BUBENEC,
                "--buildings-layer", "buildings", "--eps", "1", "-q", "-o", cls.result,
                "--html", cls.built_page)
        assert b.returncode == 0, b.stderr
        r = run("report", "--result", cls.result, "--html", cls.page, "--json", "-q")
        assert r.returncode == 0, r.stderr
        cls.report = json.loads(r.stdout)
        with open(cls.page, encoding="utf-8") as f:
            cls.text = f.read()
        cls.checker = Checker()
        cls.checker.feed(cls.text)
        cls.checker.close()
        db = sqlite3.connect("file:%s?mode=ro" % cls.result, uri=True)
        cls.run_table = dict(db.execute("SELECT key, value FROM run"))
        cls.words = db.execute("SELECT word_id, member_count FROM dictionary ORDER BY fid").fetchall()
        cls.clusters = db.execute("SELECT count(*) FROM clusters").fetchone()[0]
        db.close()

    def test_well_formed_and_self_contained(self):
        self.assertTrue(self.text.startswith("<!DOCTYPE html>"))
        self.assertEqual(self.checker.problems, [])
        self.assertEqual(self.checker.stack, [])
        self.assertNotIn("url(", self.text)
        self.assertNotIn("@import", self.text)
        # Every SVG is XML on its own: 3 plots, the map and one per word pictured.
        svgs = re.findall(r"<svg\b.*?</svg>", self.text, flags=re.S)
        self.assertEqual(len(svgs), 4 + len(self.checker.figures))
        for svg in svgs:
            root = ET.fromstring(svg)
            self.assertEqual(root.tag, "{http://www.w3.org/2000/svg}svg")
        ids = {ET.fromstring(s).get("id") for s in svgs}
        self.assertTrue({"words-vs-error", "benefit", "cost", "map"} <= ids, ids)

    def test_numbers_are_the_results(self):
        metrics = {k: v for k, v in self.run_table.items() if k.startswith("metric.")}
        self.assertGreater(len(metrics), 15)
        self.assertEqual(set(self.checker.rows), set(metrics))
        for key, value in metrics.items():
            stored, shown = self.checker.rows[key]
            self.assertEqual(stored, value, key)
            try:
                number = float(value)
            except ValueError:
                self.assertEqual(shown, value, key)
                continue
            # Shown to four significant digits.
            self.assertAlmostEqual(float(shown), number, delta=max(abs(number) * 5e-4, 1e-12), msg=key)
        self.assertEqual(self.checker.cards["metric.words"], self.run_table["metric.words"])
        self.assertEqual(self.checker.cards["metric.structures"], self.run_table["count.structures"])
        self.assertEqual(self.report["report"]["words"], len(self.words))
        self.assertEqual(self.report["report"]["metrics"], len(metrics))
        # The map holds every word and every site; the pictures the most used words, in order.
        self.assertEqual(self.checker.map_words, len(self.words))
        self.assertEqual(self.checker.map_sites, self.clusters)
        by_use = sorted(self.words, key=lambda w: -w[1])[:THUMBNAILS_SHOWN]
        self.assertEqual(self.checker.figures, by_use)
        self.assertIn("273 words re-instantiate all 406 structures", self.text)

    def test_same_bytes_every_time_and_from_build(self):
        again = os.path.join(self.dir, "again.html")
        r = run("report", "--result", self.result, "--html", again, "-q")
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(again, "rb") as a, open(self.page, "rb") as b, open(self.built_page, "rb") as c:
            first = b.read()
            self.assertEqual(a.read(), first)
            # build --html reads back the file it published: the same page.
            self.assertEqual(c.read(), first)

    def test_renders_in_headless_chromium(self):
        shot = os.path.join(ARTIFACTS, "report-screenshot.png")
        if os.path.exists(shot):
            os.remove(shot)
        profile = os.path.join(self.dir, "chromium-profile")
        r = subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
                            "--no-first-run", "--user-data-dir=" + profile, "--window-size=1280,3200",
                            "--screenshot=" + shot, "file://" + self.page],
                           capture_output=True, text=True, timeout=120,
                           env=dict(os.environ, HOME=self.dir))
        self.assertEqual(r.returncode, 0, r.stderr)
        ds = gdal.Open(shot)
        self.assertEqual((ds.RasterXSize, ds.RasterYSize), (1280, 3200))
        pixels = list(zip(*(bytes(ds.GetRasterBand(b + 1).ReadRaster()) for b in range(3))))
        colours = set(pixels)
        self.assertGreater(len(colours), 100, "the screenshot is (nearly) blank")
        # The map's words are drawn in their colours: many of them show.
        seen = {w for w, _ in self.words if id_colour(w) in colours}
        self.assertGreater(len(seen), 50, "few word colours on the screenshot")
        ds = None


if __name__ == "__main__":
    sys.exit(0 if unittest.main(verbosity=2, exit=False).result.wasSuccessful() else 1)
