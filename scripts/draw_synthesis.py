"""Draws a synthesize output (synthetic_parcels by word, unfitted hatched, synthetic_buildings black) to a PNG, as docs/images/synthesize-tenerife.png: /usr/bin/python3 scripts/draw_synthesis.py OUT.gpkg OUT.png"""
import sys
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.patches import Polygon as Patch
from osgeo import ogr
import colorsys

def rings(g):
    g = ogr.ForceToMultiPolygon(g)
    for p in g:
        r = p.GetGeometryRef(0)
        yield [(r.GetX(i), r.GetY(i)) for i in range(r.GetPointCount())]

def colour(word):
    h = (int(word * 137.508) % 360) / 360.0
    return colorsys.hsv_to_rgb(h, 0.59, 0.82)

ds = ogr.Open(sys.argv[1])
fig, ax = plt.subplots(figsize=(9, 7), dpi=110)
for f in ds.GetLayerByName("synthetic_parcels"):
    for r in rings(f.GetGeometryRef()):
        ax.add_patch(Patch(r, closed=True, facecolor=colour(f["word_id"]), edgecolor="#4d4d4d", linewidth=0.4, alpha=0.75))
for f in ds.GetLayerByName("unfitted"):
    for r in rings(f.GetGeometryRef()):
        ax.add_patch(Patch(r, closed=True, facecolor="none", edgecolor="#d7301f", hatch="////", linewidth=0.6))
for f in ds.GetLayerByName("synthetic_buildings"):
    for r in rings(f.GetGeometryRef()):
        ax.add_patch(Patch(r, closed=True, facecolor="#252525", edgecolor="#000000", linewidth=0.5))
ax.autoscale_view()
ax.set_aspect("equal")
ax.set_axis_off()
ax.set_title("Tenerife parcels in the style of Bubeneč (eps 2 m): colour = word, hatched = unfitted, black = placed buildings", fontsize=8)
fig.tight_layout()
fig.savefig(sys.argv[2])
