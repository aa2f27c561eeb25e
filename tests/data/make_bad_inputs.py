#!/usr/bin/python3
"""Write the deliberately bad / awkward test inputs of urbandict into tests/data/bad/.

Every file is derived from the real Prague-Bubenec data (momepy bubenec.gpkg, layers
`plots` and `buildings`, EPSG:3857); see tests/data/README.md for what each one is for.

Usage: /usr/bin/python3 tests/data/make_bad_inputs.py SHARED_DATA_DIR OUT_DIR
(called by scripts/make_sample_data.sh). Needs GDAL's osgeo bindings. Deterministic:
fixed plot/building selection, fixed random seed, fixed GeoPackage timestamps.
"""
import math
import os
import random
import shutil
import sys

os.environ.setdefault("OGR_CURRENT_DATE", "2000-01-01T00:00:00.000Z")
os.environ.setdefault("GDAL_PAM_ENABLED", "NO")

from osgeo import gdal, ogr, osr  # noqa: E402

gdal.UseExceptions()
ogr.UseExceptions()

SRC_DIR = sys.argv[1] if len(sys.argv) > 1 else os.path.join(
    os.path.dirname(os.path.abspath(__file__)), "..", "..", "..", "shared", "data")
OUT = sys.argv[2] if len(sys.argv) > 2 else os.path.join(
    os.path.dirname(os.path.abspath(__file__)), "bad")
BUB = os.path.join(SRC_DIR, "momepy-bubenec", "bubenec.gpkg")

SRS = osr.SpatialReference()
SRS.ImportFromEPSG(3857)
SRS.SetAxisMappingStrategy(osr.OAMS_TRADITIONAL_GIS_ORDER)
PLOT_FIELDS = [("ID", ogr.OFTString), ("ID_2", ogr.OFTString), ("TYPPPD_KOD", ogr.OFTString),
               ("KATUZE_KOD", ogr.OFTInteger), ("OBEC_KOD", ogr.OFTInteger)]


def load(layer_name):
    ds = gdal.OpenEx(BUB, gdal.OF_VECTOR)
    lyr = ds.GetLayerByName(layer_name)
    lyr.ResetReading()
    out = []
    for f in lyr:
        out.append({"fid": f.GetFID(), "attrs": f.items(),
                    "geom": f.GetGeometryRef().Clone()})
    ds = None
    out.sort(key=lambda r: r["fid"])
    return out


PLOTS = load("plots")
BUILDINGS = load("buildings")
BY_FID = {p["fid"]: p for p in PLOTS}
assert len(PLOTS) == 407 and len(BUILDINGS) == 144


def ring_pts(geom):
    """Exterior ring of a Polygon as a list of (x, y), closing point included."""
    r = geom.GetGeometryRef(0)
    return [(r.GetX(i), r.GetY(i)) for i in range(r.GetPointCount())]


def polygon(*rings, z=None):
    g = ogr.Geometry(ogr.wkbPolygon25D if z is not None else ogr.wkbPolygon)
    for pts in rings:
        r = ogr.Geometry(ogr.wkbLinearRing)
        for x, y in pts:
            if z is None:
                r.AddPoint_2D(x, y)
            else:
                r.AddPoint(x, y, z)
        g.AddGeometry(r)
    return g


def quiet_is_valid(g):
    gdal.PushErrorHandler("CPLQuietErrorHandler")
    try:
        return g.IsValid()
    finally:
        gdal.PopErrorHandler()


def signed_area(pts):
    return 0.5 * sum(x0 * y1 - x1 * y0 for (x0, y0), (x1, y1) in zip(pts, pts[1:]))


def create(path, driver="GPKG", dsco=None):
    if os.path.exists(path):
        gdal.GetDriverByName(driver).Delete(path)
    return gdal.GetDriverByName(driver).Create(path, 0, 0, 0, gdal.GDT_Unknown,
                                               options=dsco or [])


def add_fields(lyr, fields):
    for name, typ in fields:
        lyr.CreateField(ogr.FieldDefn(name, typ))


def put(lyr, geom, **values):
    f = ogr.Feature(lyr.GetLayerDefn())
    for k, v in values.items():
        if v is None:
            f.SetFieldNull(k)
        else:
            f.SetField(k, v)
    if geom is not None:
        f.SetGeometry(geom)
    lyr.CreateFeature(f)


def plot_values(p):
    return {k: p["attrs"][k] for k, _ in PLOT_FIELDS}


if os.path.isdir(OUT):
    shutil.rmtree(OUT)
os.makedirs(OUT)
FIRST20 = PLOTS[:20]

# ------------------------------------------------ plots_nocrs.shp: 20 plots, no .prj
ds = create(os.path.join(OUT, "plots_nocrs.shp"), "ESRI Shapefile")
lyr = ds.CreateLayer("plots_nocrs", None, ogr.wkbPolygon)
add_fields(lyr, [("src_fid", ogr.OFTInteger)] + PLOT_FIELDS)
for p in FIRST20:
    put(lyr, p["geom"], src_fid=p["fid"], **plot_values(p))
ds = None
assert not os.path.exists(os.path.join(OUT, "plots_nocrs.prj"))

# ------------------------------------------------ plot_points.gpkg: centroids as "parcels"
ds = create(os.path.join(OUT, "plot_points.gpkg"))
lyr = ds.CreateLayer("points", SRS, ogr.wkbPoint)
add_fields(lyr, [("src_fid", ogr.OFTInteger)] + PLOT_FIELDS)
for p in FIRST20:
    put(lyr, p["geom"].Centroid(), src_fid=p["fid"], **plot_values(p))
ds = None

# ------------------------------------------------ corrupt.gpkg: 2 KiB real header + noise
with open(BUB, "rb") as fh:
    head = fh.read(2048)
rng = random.Random(20240613)
with open(os.path.join(OUT, "corrupt.gpkg"), "wb") as fh:
    fh.write(head + bytes(rng.getrandbits(8) for _ in range(64 * 1024 - len(head))))

# ------------------------------------------------ not_a_dataset.gpkg: prose
with open(os.path.join(OUT, "not_a_dataset.gpkg"), "w", encoding="utf-8") as fh:
    fh.write("This file is not a GeoPackage.\n"
             "It is plain text with a .gpkg extension, written by make_bad_inputs.py\n"
             "so that urbandict's input handling can be tested on it.\n"
             "A reader should report that it cannot open it as a dataset.\n")

# ------------------------------------------------ geometry_problems.gpkg
ds = create(os.path.join(OUT, "geometry_problems.gpkg"))
lyr = ds.CreateLayer("plots", SRS, ogr.wkbPolygon)
add_fields(lyr, [("src_fid", ogr.OFTInteger), ("case", ogr.OFTString)] + PLOT_FIELDS)
for p in PLOTS[:12]:                                  # fids 1..12 unchanged
    put(lyr, p["geom"], src_fid=p["fid"], case="ok", **plot_values(p))
pool = iter(PLOTS[12:])                               # problem cases use other plots


def next_plot(ok=lambda p: True):
    for p in pool:
        if p["geom"].GetGeometryCount() == 1 and ok(p):
            return p
    raise RuntimeError("no suitable plot")


# bowtie: swap two consecutive vertices of a real ring so that it self-intersects
def bowtie_of(p):
    pts = ring_pts(p["geom"])[:-1]
    for i in range(1, len(pts) - 1):
        q = pts[:]
        q[i], q[i + 1] = q[i + 1], q[i]
        g = polygon(q + [q[0]])
        if not quiet_is_valid(g):
            return g
    return None


p = next_plot(lambda p: bowtie_of(p) is not None)
put(lyr, bowtie_of(p), src_fid=p["fid"], case="bowtie", **plot_values(p))

put(lyr, ogr.CreateGeometryFromWkt("POLYGON EMPTY"), src_fid=None, case="empty")
put(lyr, None, src_fid=None, case="null")

# zero_area: first two vertices A, B of a real plot and C' = B + (B - A) on the same line
p = next_plot()
(ax, ay), (bx, by) = ring_pts(p["geom"])[:2]
put(lyr, polygon([(ax, ay), (bx, by), (2 * bx - ax, 2 * by - ay), (ax, ay)]),
    src_fid=p["fid"], case="zero_area", **plot_values(p))

# sliver: a real plot squashed in x about its centroid to 0.01 CRS units (1 cm of EPSG:3857)
p = next_plot()
pts = ring_pts(p["geom"])
x0, x1 = min(x for x, _ in pts), max(x for x, _ in pts)
cx = 0.5 * (x0 + x1)
k = 0.01 / (x1 - x0)
put(lyr, polygon([(cx + (x - cx) * k, y) for x, y in pts]),
    src_fid=p["fid"], case="sliver", **plot_values(p))

# duplicate_vertex_spike: after vertex i insert S = V_i + 50 m outward, then V_i again
p = next_plot()
pts = ring_pts(p["geom"])
ccw = signed_area(pts) > 0
i = 1                                                    # spike at vertex 1
(px, py), (qx, qy), (rx, ry) = pts[0], pts[1], pts[2]


# outward direction: bisector of the outward normals of the two edges at V_i
def out_normal(ax_, ay_, bx_, by_):
    dx, dy = bx_ - ax_, by_ - ay_
    ln = math.hypot(dx, dy)
    return (dy / ln, -dx / ln) if ccw else (-dy / ln, dx / ln)


n1, n2 = out_normal(px, py, qx, qy), out_normal(qx, qy, rx, ry)
nx, ny = n1[0] + n2[0], n1[1] + n2[1]
ln = math.hypot(nx, ny) or 1.0
spike = (qx + 50.0 * nx / ln, qy + 50.0 * ny / ln)
put(lyr, polygon(pts[:i + 1] + [spike, pts[i]] + pts[i + 1:]),
    src_fid=p["fid"], case="duplicate_vertex_spike", **plot_values(p))

# nan: a real plot with one ordinate replaced by NaN (OGR/GPKG writes it as is)
p = next_plot()
pts = ring_pts(p["geom"])
pts[2] = (float("nan"), pts[2][1])
put(lyr, polygon(pts), src_fid=p["fid"], case="nan", **plot_values(p))

# hole_outside_shell: a real plot shell + that ring shrunk to 30 % and moved east of the shell
p = next_plot()
pts = ring_pts(p["geom"])
xs, ys = [x for x, _ in pts], [y for _, y in pts]
cx, cy = 0.5 * (min(xs) + max(xs)), 0.5 * (min(ys) + max(ys))
dx = 1.5 * (max(xs) - min(xs))
hole = [(cx + dx + 0.3 * (x - cx), cy + 0.3 * (y - cy)) for x, y in reversed(pts)]
put(lyr, polygon(pts, hole), src_fid=p["fid"], case="hole_outside_shell", **plot_values(p))
ds = None

# ------------------------------------------------ mixed_types.gpkg: wkbUnknown layer
ds = create(os.path.join(OUT, "mixed_types.gpkg"))
lyr = ds.CreateLayer("mixed", SRS, ogr.wkbUnknown)
add_fields(lyr, [("src_fid", ogr.OFTInteger), ("kind", ogr.OFTString)])
for p in PLOTS[:5]:
    put(lyr, p["geom"], src_fid=p["fid"], kind="plot")
for p in PLOTS[5:7]:
    put(lyr, p["geom"].Centroid(), src_fid=p["fid"], kind="plot centroid")
p = PLOTS[7]
line = ogr.Geometry(ogr.wkbLineString)
for x, y in ring_pts(p["geom"]):
    line.AddPoint_2D(x, y)
put(lyr, line, src_fid=p["fid"], kind="plot boundary")
ds = None

# ------------------------------------------------ plots_3d_curved.gpkg
ds = create(os.path.join(OUT, "plots_3d_curved.gpkg"))
lyr = ds.CreateLayer("plots_z", SRS, ogr.wkbPolygon25D)
add_fields(lyr, [("src_fid", ogr.OFTInteger)] + PLOT_FIELDS)
for p in PLOTS[:5]:
    rings = []
    for k in range(p["geom"].GetGeometryCount()):
        r = p["geom"].GetGeometryRef(k)
        rings.append([(r.GetX(i), r.GetY(i)) for i in range(r.GetPointCount())])
    put(lyr, polygon(*rings, z=200.0), src_fid=p["fid"], **plot_values(p))

lyr = ds.CreateLayer("plots_curved", SRS, ogr.wkbCurvePolygon)
add_fields(lyr, [("src_fid", ogr.OFTInteger), ("kind", ogr.OFTString)])


def arc_plot(p, bulge=0.1):
    """Real ring whose longest edge is replaced by an outward CircularString arc."""
    pts = ring_pts(p["geom"])[:-1]
    n = len(pts)
    ccw = signed_area(pts + [pts[0]]) > 0
    i = max(range(n), key=lambda j: math.dist(pts[j], pts[(j + 1) % n]))
    (ax_, ay_), (bx_, by_) = pts[i], pts[(i + 1) % n]
    ln = math.dist(pts[i], pts[(i + 1) % n])
    dx, dy = (bx_ - ax_) / ln, (by_ - ay_) / ln
    nx, ny = (dy, -dx) if ccw else (-dy, dx)
    mid = (0.5 * (ax_ + bx_) + bulge * ln * nx, 0.5 * (ay_ + by_) + bulge * ln * ny)
    rest = [pts[(i + 1 + j) % n] for j in range(n)] + [pts[i]]
    fmt = lambda q: f"{q[0]!r} {q[1]!r}"
    wkt = (f"CURVEPOLYGON(COMPOUNDCURVE(CIRCULARSTRING({fmt(pts[i])},{fmt(mid)},"
           f"{fmt(pts[(i + 1) % n])}),({','.join(fmt(q) for q in rest)})))")
    return ogr.CreateGeometryFromWkt(wkt)


p = next(q for q in PLOTS[20:] if q["geom"].GetGeometryCount() == 1
         and quiet_is_valid(arc_plot(q).GetLinearGeometry()))
put(lyr, arc_plot(p), src_fid=p["fid"], kind="plot ring, longest edge as arc")
p = PLOTS[21] if PLOTS[21]["fid"] != p["fid"] else PLOTS[22]
c = p["geom"].Centroid()
cx, cy = c.GetX(), c.GetY()
put(lyr, ogr.CreateGeometryFromWkt(
    f"CURVEPOLYGON(CIRCULARSTRING({cx + 10!r} {cy!r},{cx - 10!r} {cy!r},{cx + 10!r} {cy!r}))"),
    src_fid=p["fid"], kind="circle r=10 at plot centroid")
ds = None

# ------------------------------------------------ buildings_outside.gpkg
# 3 buildings moved 5 km east on the ground: in EPSG:3857 that is 5000 / cos(lat) units
R = 6378137.0
bs = BUILDINGS[:6]
lat = math.atan(math.sinh(bs[0]["geom"].Centroid().GetY() / R))
SHIFT = round(5000.0 / math.cos(lat))
ds = create(os.path.join(OUT, "buildings_outside.gpkg"))
lyr = ds.CreateLayer("buildings", SRS, ogr.wkbPolygon)
add_fields(lyr, [("uID", ogr.OFTInteger), ("src_fid", ogr.OFTInteger), ("case", ogr.OFTString),
                 ("shift_x", ogr.OFTReal)])
for j, b in enumerate(bs):
    g = b["geom"].Clone()
    moved = j < 3
    if moved:
        for k in range(g.GetGeometryCount()):
            r = g.GetGeometryRef(k)
            for i in range(r.GetPointCount()):
                r.SetPoint_2D(i, r.GetX(i) + SHIFT, r.GetY(i))
    put(lyr, g, uID=b["attrs"]["uID"], src_fid=b["fid"],
        case="outside" if moved else "ok", shift_x=float(SHIFT) if moved else 0.0)
ds = None

# ------------------------------------------------ odd_names.gpkg
ODD_LAYER = 'plots "quoted" ; DROP TABLE x; é'
ODD_FIELD = 'height m "x"'
ds = create(os.path.join(OUT, "odd_names.gpkg"))
lyr = ds.CreateLayer(ODD_LAYER, SRS, ogr.wkbPolygon)
add_fields(lyr, [("src_fid", ogr.OFTInteger), (ODD_FIELD, ogr.OFTReal)])
for p in PLOTS[:5]:
    put(lyr, p["geom"], **{"src_fid": p["fid"], ODD_FIELD: 10.0})
ds = None

# ================================================ the bad-input corpus of tests/e2e (issue 7)
# One layer per geometry problem, each holding four good plots (so the run can complete) and
# the problem feature(s), `case` naming them; see tests/e2e/bad_input_cases.json for what each
# must give.
GOOD4 = PLOTS[:4]
CASE_FIELDS = [("src_fid", ogr.OFTInteger), ("case", ogr.OFTString)]
problem_pool = iter(PLOTS[40:])


def another_plot(ok=lambda p: True):
    for p in problem_pool:
        if p["geom"].GetGeometryCount() == 1 and ok(p):
            return p
    raise RuntimeError("no suitable plot")


def moved(geom, fx, fy=None):
    """A copy of a polygon with every vertex mapped through (fx(x), fy(y))."""
    g = geom.Clone()
    fy = fy or (lambda y: y)
    for k in range(g.GetGeometryCount()):
        r = g.GetGeometryRef(k)
        for i in range(r.GetPointCount()):
            r.SetPoint_2D(i, fx(r.GetX(i)), fy(r.GetY(i)))
    return g


def with_measure(geom, z=None):
    """A copy of a 2D polygon with M (= vertex index) on each vertex, and Z if given."""
    g = ogr.Geometry(ogr.wkbPolygonZM if z is not None else ogr.wkbPolygonM)
    for k in range(geom.GetGeometryCount()):
        src = geom.GetGeometryRef(k)
        r = ogr.Geometry(ogr.wkbLinearRing)
        for i in range(src.GetPointCount()):
            if z is None:
                r.AddPointM(src.GetX(i), src.GetY(i), float(i))
            else:
                r.AddPointZM(src.GetX(i), src.GetY(i), z, float(i))
        g.AddGeometry(r)
    return g


def case_layer(ds, name, geom_type, problems, good=GOOD4):
    """A layer of `good` plots (case 'ok') followed by `problems`: (case, geometry, src_fid)."""
    lyr = ds.CreateLayer(name, SRS, geom_type)
    add_fields(lyr, CASE_FIELDS)
    for p in good:
        put(lyr, p["geom"], src_fid=p["fid"], case="ok")
    for case, geom, src_fid in problems:
        put(lyr, geom, src_fid=src_fid, case=case)
    return lyr


ds = create(os.path.join(OUT, "geometry_cases.gpkg"))
p = another_plot(lambda p: bowtie_of(p) is not None)
case_layer(ds, "self_intersecting", ogr.wkbPolygon, [("bowtie", bowtie_of(p), p["fid"])])
case_layer(ds, "empty", ogr.wkbPolygon, [("empty", ogr.CreateGeometryFromWkt("POLYGON EMPTY"), None)])
case_layer(ds, "null", ogr.wkbPolygon, [("null", None, None)])
p = another_plot()
(ax, ay), (bx, by) = ring_pts(p["geom"])[:2]
case_layer(ds, "zero_area", ogr.wkbPolygon, [
    ("collinear", polygon([(ax, ay), (bx, by), (2 * bx - ax, 2 * by - ay), (ax, ay)]), p["fid"]),
    ("one_point", polygon([(ax, ay)] * 4), p["fid"])])
p = another_plot()
pts = ring_pts(p["geom"])
cx = 0.5 * (min(x for x, _ in pts) + max(x for x, _ in pts))
k = 0.01 / (max(x for x, _ in pts) - min(x for x, _ in pts))
case_layer(ds, "sliver", ogr.wkbPolygon, [("sliver", polygon([(cx + (x - cx) * k, y) for x, y in pts]), p["fid"])])
# Huge coordinates: a plot moved 1e10 units north (far outside Web Mercator's +-2.0e7), and a
# plot scaled by 1e300 about the origin (ordinates ~1e306: areas overflow to infinity).
p, q = another_plot(), another_plot()
case_layer(ds, "huge_coordinate", ogr.wkbPolygon, [
    ("moved_1e10_north", moved(p["geom"], lambda x: x, lambda y: y + 1e10), p["fid"]),
    ("scaled_1e300", moved(q["geom"], lambda x: x * 1e300, lambda y: y * 1e300), q["fid"])])
p, q = another_plot(), another_plot()
pts_nan, pts_inf = ring_pts(p["geom"]), ring_pts(q["geom"])
pts_nan[2] = (float("nan"), pts_nan[2][1])
pts_inf[1] = (pts_inf[1][0], float("inf"))
case_layer(ds, "nan", ogr.wkbPolygon, [("nan", polygon(pts_nan), p["fid"]), ("infinite", polygon(pts_inf), q["fid"])])
# Duplicated features: plot 1 again (geometry and attributes), plot 2's geometry again.
case_layer(ds, "duplicated", ogr.wkbPolygon, [("duplicate_of_1", GOOD4[0]["geom"], GOOD4[0]["fid"]),
                                               ("duplicate_of_2", GOOD4[1]["geom"], GOOD4[1]["fid"])])
# Points and lines where parcels (polygons) are expected.
lyr = ds.CreateLayer("lines", SRS, ogr.wkbLineString)
add_fields(lyr, CASE_FIELDS)
for p in GOOD4:
    line = ogr.Geometry(ogr.wkbLineString)
    for x, y in ring_pts(p["geom"]):
        line.AddPoint_2D(x, y)
    put(lyr, line, src_fid=p["fid"], case="plot boundary")
lyr = ds.CreateLayer("points", SRS, ogr.wkbMultiPoint)
add_fields(lyr, CASE_FIELDS)
for p in GOOD4:
    mp = ogr.Geometry(ogr.wkbMultiPoint)
    mp.AddGeometry(p["geom"].Centroid())
    put(lyr, mp, src_fid=p["fid"], case="plot centroid")
# A generic layer: a collection holding a plot and its centroid, and a polyhedral surface.
p, q = another_plot(), another_plot()
gc = ogr.Geometry(ogr.wkbGeometryCollection)
gc.AddGeometry(p["geom"])
gc.AddGeometry(p["geom"].Centroid())
ps = ogr.CreateGeometryFromWkt("POLYHEDRALSURFACE(" + q["geom"].ExportToWkt()[len("POLYGON "):] + ")")
case_layer(ds, "collections", ogr.wkbUnknown, [("collection_polygon_point", gc, p["fid"]),
                                                ("polyhedral_surface", ps, q["fid"])])
# Measured geometries (M = vertex index), with and without Z.
lyr = ds.CreateLayer("plots_m", SRS, ogr.wkbPolygonM)
add_fields(lyr, CASE_FIELDS)
for p in GOOD4:
    put(lyr, with_measure(p["geom"]), src_fid=p["fid"], case="M")
lyr = ds.CreateLayer("plots_zm", SRS, ogr.wkbPolygonZM)
add_fields(lyr, CASE_FIELDS)
for p in GOOD4:
    put(lyr, with_measure(p["geom"], z=200.0), src_fid=p["fid"], case="ZM")
# No features at all; and only unusable ones.
lyr = ds.CreateLayer("no_features", SRS, ogr.wkbPolygon)
add_fields(lyr, CASE_FIELDS)
case_layer(ds, "all_unusable", ogr.wkbPolygon, [("empty", ogr.CreateGeometryFromWkt("POLYGON EMPTY"), None),
                                                 ("null", None, None), ("nan", polygon(pts_nan), None)], good=[])
ds = None

# ------------------------------------------------ CRS cases
# Plots in a CRS of Mars (IAU_2015:49910, equirectangular on the Mars sphere: PROJ relates it
# to no Earth CRS), and in a local engineering CRS (no datum: nowhere on any body).
MARS = osr.SpatialReference()
MARS.ImportFromWkt(osr.SpatialReference(wkt=gdal.Info(gdal.Translate("/vsimem/m.tif", gdal.Open(
    os.path.join(SRC_DIR, "opengeos-alexandria-buildings-dsm", "hag.tif")), srcWin=[0, 0, 1, 1],
    outputSRS="IAU_2015:49910"), format="json")["coordinateSystem"]["wkt"]).ExportToWkt())
gdal.Unlink("/vsimem/m.tif")
MARS.SetAxisMappingStrategy(osr.OAMS_TRADITIONAL_GIS_ORDER)
LOCAL = osr.SpatialReference()
LOCAL.SetLocalCS("site grid (no datum)")
LOCAL.SetLinearUnits("metre", 1.0)
# The plots keep their shapes and are moved so that plot 1's centroid is at (0, 0): on Mars
# near the origin of the map, where the coordinates are a place on that body.
C1 = PLOTS[0]["geom"].Centroid()
for fname, srs in (("plots_mars.gpkg", MARS), ("plots_engineering.gpkg", LOCAL)):
    ds = create(os.path.join(OUT, fname))
    lyr = ds.CreateLayer("plots", srs, ogr.wkbPolygon)
    add_fields(lyr, [("src_fid", ogr.OFTInteger)])
    for p in PLOTS[:5]:
        put(lyr, moved(p["geom"], lambda x: x - C1.GetX(), lambda y: y - C1.GetY()), src_fid=p["fid"])
    ds = None

# ------------------------------------------------ broken files
# A GeoPackage of 60 plots cut after half its bytes.
ds = create("/vsimem/plots60.gpkg")
lyr = ds.CreateLayer("plots", SRS, ogr.wkbPolygon)
add_fields(lyr, [("src_fid", ogr.OFTInteger)] + PLOT_FIELDS)
for p in PLOTS[:60]:
    put(lyr, p["geom"], src_fid=p["fid"], **plot_values(p))
ds = None
f = gdal.VSIFOpenL("/vsimem/plots60.gpkg", "rb")
whole = gdal.VSIFReadL(1, 10 ** 7, f)
gdal.VSIFCloseL(f)
gdal.Unlink("/vsimem/plots60.gpkg")
with open(os.path.join(OUT, "truncated.gpkg"), "wb") as fh:
    fh.write(whole[:len(whole) // 2])

# Shapefiles (EPSG:3857, with a .prj) missing their .shx or their .dbf.
for stem, missing in (("plots_noshx", ".shx"), ("plots_nodbf", ".dbf")):
    ds = create(os.path.join(OUT, stem + ".shp"), "ESRI Shapefile")
    lyr = ds.CreateLayer(stem, SRS, ogr.wkbPolygon)
    add_fields(lyr, [("src_fid", ogr.OFTInteger)])
    for p in FIRST20:
        put(lyr, p["geom"], src_fid=p["fid"])
    ds = None
    os.remove(os.path.join(OUT, stem + missing))

# GeoTIFFs cut from the Alexandria height-above-ground raster (EPSG:26918, 2 m): a 128 x 128
# window over the buildings of sample_gpkg/alexandria.gpkg, uncompressed Float32 (64 KiB of
# pixels after a header of a few hundred bytes).
HAG = gdal.Open(os.path.join(SRC_DIR, "opengeos-alexandria-buildings-dsm", "hag.tif"))
WIN = [HAG.RasterXSize // 2 - 64, HAG.RasterYSize // 2 - 64, 128, 128]


def hag_crop(path, **kw):
    gdal.Translate(path, HAG, srcWin=WIN, format="GTiff", creationOptions=["TILED=NO"], **kw)


hag_crop("/vsimem/crop.tif")
f = gdal.VSIFOpenL("/vsimem/crop.tif", "rb")
crop = bytearray(gdal.VSIFReadL(1, 10 ** 7, f))
gdal.VSIFCloseL(f)
gdal.Unlink("/vsimem/crop.tif")
assert crop[:4] == b"II*\x00"
# broken header: the offset of the first IFD points past the end of the file
broken = bytearray(crop)
broken[4:8] = (len(crop) + 4096).to_bytes(4, "little")
with open(os.path.join(OUT, "raster_broken_header.tif"), "wb") as fh:
    fh.write(broken)
# truncated: the header (IFD at the start, as GDAL writes it) intact, half the pixels gone
ifd = int.from_bytes(crop[4:8], "little")
assert ifd < 4096, "GDAL wrote the IFD at the end: the truncated case would lose its header"
with open(os.path.join(OUT, "raster_truncated.tif"), "wb") as fh:
    fh.write(crop[:len(crop) // 2])
# the same pixels in the Mars CRS (same numbers, another body)
hag_crop(os.path.join(OUT, "raster_mars.tif"), outputSRS="IAU_2015:49910")
# the same pixels without any georeferencing
band = HAG.GetRasterBand(1)
ng = gdal.GetDriverByName("GTiff").Create(os.path.join(OUT, "raster_no_georef.tif"), 128, 128, 1, band.DataType)
ng.GetRasterBand(1).WriteRaster(0, 0, 128, 128, band.ReadRaster(*WIN))
ng = None
HAG = None

# ------------------------------------------------ odd field and layer names (buildings)
ODD2_LAYER = "bâtiments 'single' \"double\" -- ; DELETE FROM gpkg_contents"
ODD2_FIELDS = ["étages 'n'", "h\"; DROP TABLE gpkg_contents; --", "label text"]
ds = create(os.path.join(OUT, "odd_fields.gpkg"))
lyr = ds.CreateLayer(ODD2_LAYER, SRS, ogr.wkbPolygon)
add_fields(lyr, [("src_fid", ogr.OFTInteger), (ODD2_FIELDS[0], ogr.OFTInteger),
                 (ODD2_FIELDS[1], ogr.OFTReal), (ODD2_FIELDS[2], ogr.OFTString)])
for j, b in enumerate(BUILDINGS[:6]):
    put(lyr, b["geom"], **{"src_fid": b["fid"], ODD2_FIELDS[0]: 2 + j % 3, ODD2_FIELDS[1]: 7.5 + j,
                           ODD2_FIELDS[2]: "tall"})
ds = None

# ------------------------------------------------ checks
gdal.PushErrorHandler("CPLQuietErrorHandler")
try:
    ok = True
    ds = gdal.OpenEx(os.path.join(OUT, "corrupt.gpkg"), gdal.OF_VECTOR)
    for i in range(ds.GetLayerCount()):
        for _ in ds.GetLayer(i):
            pass
except Exception as e:  # expected
    ok = False
    print(f"   corrupt.gpkg: GDAL fails as intended: {str(e).splitlines()[0]}")
finally:
    gdal.PopErrorHandler()
if ok:
    sys.exit("corrupt.gpkg was read without error: not corrupt enough")

try:
    gdal.PushErrorHandler("CPLQuietErrorHandler")
    gdal.OpenEx(os.path.join(OUT, "not_a_dataset.gpkg"), gdal.OF_VECTOR)
    sys.exit("not_a_dataset.gpkg opened")
except RuntimeError as e:
    print(f"   not_a_dataset.gpkg: GDAL fails as intended: {str(e).splitlines()[0]}")
finally:
    gdal.PopErrorHandler()

ds = gdal.OpenEx(os.path.join(OUT, "geometry_problems.gpkg"), gdal.OF_VECTOR)
gdal.PushErrorHandler("CPLQuietErrorHandler")
sql = ds.ExecuteSQL('SELECT "case", src_fid, ST_IsEmpty(geom) AS empty, '
                    'ST_IsValidReason(geom) AS reason, ST_Area(geom) AS area FROM plots '
                    "WHERE \"case\" <> 'ok' OR NOT ST_IsValid(geom)", dialect="SQLite")
for f in sql:
    print(f"   geometry_problems: {f['case']:<24} src_fid={f['src_fid']!s:<5} "
          f"area={f['area']!s:<22.22} {f['reason']}")
ds.ReleaseResultSet(sql)
gdal.PopErrorHandler()
ds = None

ds = gdal.OpenEx(os.path.join(OUT, "odd_names.gpkg"), gdal.OF_VECTOR)
lyr = ds.GetLayer(0)
assert lyr.GetName() == ODD_LAYER, lyr.GetName()
assert lyr.GetLayerDefn().GetFieldIndex(ODD_FIELD) >= 0
assert lyr.GetFeatureCount() == 5
ds = None
print(f"   bad inputs written to {OUT}")
