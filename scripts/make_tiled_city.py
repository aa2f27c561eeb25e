#!/usr/bin/python3
"""Make a big synthetic city out of a small real one, for end-to-end benchmarks.

Usage:
    make_tiled_city.py SRC --layer plots [--buildings-layer buildings] --parcels N -o OUT.gpkg
                       [--seed 1] [--jitter 25] [--gap 10] [--distort D] [--overwrite]

The output is made of real shapes only: every parcel and building in OUT is a rotated,
translated copy of a parcel or building of SRC; nothing is simplified, generated or invented.
With --distort D > 0 each copy of the block is also stretched by factors drawn in [1-D, 1+D]
along x and y and sheared by up to D/2 before it is rotated, so that no two copies of a shape
are alike, as in a real city (a city of exact copies flatters a dictionary: every shape has
hundreds of twins); the buildings move with their parcels.

How:
  * the source parcels (and buildings, from the same data source) are reprojected to
    EPSG:32633 (WGS 84 / UTM 33N, which covers Prague), a local metric frame, so that a copy
    keeps its true ground size and shape;
  * the whole block (all parcels plus all buildings, together) is copied onto a square grid of
    cells; each copy is rotated by a random angle about the block centre and shifted by a random
    offset of at most --jitter metres in x and y;
  * the cell spacing is 2 * (R + jitter) + gap, with R the largest distance from the block
    centre to any vertex, so copies never overlap, whatever the angles;
  * copies are written in order until exactly N parcels are written; the last copy may be
    partial: it keeps its first parcels by source FID and the buildings whose home parcel (the
    parcel holding most of the building) is among them.

Output layers `plots` and `buildings` (the latter only with --buildings-layer), EPSG:32633, with
fields `src_fid` (the FID of the source feature) and `copy` (the copy index, 0-based). Null or
empty source geometries are skipped (and counted on stderr); degenerate ones are kept, as real
data has them.

The file is deterministic: the same SRC, options and seed give the same bytes (random numbers
from Python's `random.Random(seed)`, OGR_CURRENT_DATE fixed, one transaction per layer).

Needs Debian's /usr/bin/python3 (python3-gdal, python3-numpy).
"""

import argparse
import math
import os
import random
import struct
import sys

import numpy as np
from osgeo import gdal, ogr, osr

gdal.UseExceptions()
ogr.UseExceptions()
osr.UseExceptions()

TARGET_EPSG = 32633
FIXED_DATE = "2000-01-01T00:00:00Z"


def to_polygons(geom):
    """A 2-D linear geometry as ('P' | 'M', [polygon = [ring = (n, 2) float64 array]])."""
    if geom.HasCurveGeometry():
        geom = geom.GetLinearGeometry()
    flat = ogr.GT_Flatten(geom.GetGeometryType())
    if flat == ogr.wkbPolygon:
        kind, parts = "P", [geom]
    elif flat == ogr.wkbMultiPolygon:
        kind, parts = "M", [geom.GetGeometryRef(i) for i in range(geom.GetGeometryCount())]
    else:
        raise SystemExit("make_tiled_city: unsupported geometry type %s (polygons only)"
                         % geom.GetGeometryName())
    polys = []
    for poly in parts:
        rings = []
        for r in range(poly.GetGeometryCount()):
            pts = poly.GetGeometryRef(r).GetPoints()
            rings.append(np.array([(p[0], p[1]) for p in pts], dtype=np.float64))
        polys.append(rings)
    return kind, polys


def polygon_wkb(rings):
    out = [struct.pack("<BII", 1, 3, len(rings))]
    for ring in rings:
        out.append(struct.pack("<I", len(ring)))
        out.append(np.ascontiguousarray(ring, dtype="<f8").tobytes())
    return b"".join(out)


def to_wkb(kind, polys):
    if kind == "P":
        return polygon_wkb(polys[0])
    return struct.pack("<BII", 1, 6, len(polys)) + b"".join(polygon_wkb(p) for p in polys)


def transform_shape(shape, rot, centre, dest):
    """Apply the 2x2 matrix rot (a rotation, after a stretch and shear with --distort) about
    centre, then move centre to dest."""
    kind, polys = shape
    return kind, [[(ring - centre) @ rot.T + dest for ring in poly] for poly in polys]


def read_layer(ds, name, ct):
    lyr = ds.GetLayerByName(name)
    if lyr is None:
        raise SystemExit("make_tiled_city: no layer %r in the source (layers: %s)"
                         % (name, ", ".join(ds.GetLayer(i).GetName()
                                           for i in range(ds.GetLayerCount()))))
    if lyr.GetSpatialRef() is None:
        raise SystemExit("make_tiled_city: layer %r declares no CRS" % name)
    feats, skipped = [], 0
    for f in lyr:
        g = f.GetGeometryRef()
        if g is None or g.IsEmpty():
            skipped += 1
            continue
        g = g.Clone()
        g.FlattenTo2D()
        g.Transform(ct)
        feats.append((f.GetFID(), g))
    feats.sort(key=lambda t: t[0])
    return feats, skipped, ogr.GT_Flatten(lyr.GetGeomType())


def home_parcels(buildings, parcels):
    """For each building, the index of the parcel holding most of its area, or None."""
    penv = [g.GetEnvelope() for _, g in parcels]
    homes = []
    for _, b in buildings:
        bx0, bx1, by0, by1 = b.GetEnvelope()
        best, best_area = None, 0.0
        for i, (_, p) in enumerate(parcels):
            x0, x1, y0, y1 = penv[i]
            if x1 < bx0 or x0 > bx1 or y1 < by0 or y0 > by1:
                continue
            try:
                a = b.Intersection(p).GetArea()
            except RuntimeError:  # invalid source geometry: GEOS refuses it
                a = 0.0
            if a > best_area:
                best, best_area = i, a
        homes.append(best)
    return homes


def create_layer(ds, name, srs, gtype):
    lyr = ds.CreateLayer(name, srs, gtype, options=["GEOMETRY_NAME=geom", "FID=fid"])
    lyr.CreateField(ogr.FieldDefn("src_fid", ogr.OFTInteger64))
    lyr.CreateField(ogr.FieldDefn("copy", ogr.OFTInteger))
    return lyr


def write_layer(ds, lyr, items):
    """items: iterable of (src_fid, copy, wkb)."""
    defn = lyr.GetLayerDefn()
    ds.StartTransaction()
    n = 0
    for src_fid, copy, wkb in items:
        f = ogr.Feature(defn)
        f.SetField(0, src_fid)
        f.SetField(1, copy)
        f.SetGeometryDirectly(ogr.CreateGeometryFromWkb(wkb))
        lyr.CreateFeature(f)
        n += 1
    ds.CommitTransaction()
    return n


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("src", help="source data set (any OGR source)")
    ap.add_argument("--layer", required=True, help="parcel layer of SRC")
    ap.add_argument("--buildings-layer", help="building layer of SRC (optional)")
    ap.add_argument("--parcels", type=int, required=True, help="number of parcels to write")
    ap.add_argument("-o", "--output", required=True, help="output GeoPackage")
    ap.add_argument("--seed", type=int, default=1, help="random seed (default 1)")
    ap.add_argument("--jitter", type=float, default=25.0,
                    help="largest random offset of a copy in x and in y, metres (default 25)")
    ap.add_argument("--gap", type=float, default=10.0,
                    help="smallest gap between the discs holding two copies, metres (default 10)")
    ap.add_argument("--distort", type=float, default=0.0,
                    help="stretch each copy by [1-D, 1+D] along x and y and shear it by up to D/2 (default 0)")
    ap.add_argument("--overwrite", action="store_true", help="replace OUT if it exists")
    a = ap.parse_args()
    if not 0.0 <= a.distort < 0.5:
        ap.error("--distort must be in [0, 0.5)")
    if a.parcels < 1:
        ap.error("--parcels must be >= 1")
    if a.jitter < 0 or a.gap <= 0:
        ap.error("--jitter must be >= 0 and --gap > 0")
    if os.path.exists(a.output) and not a.overwrite:
        ap.error("%s exists (use --overwrite)" % a.output)

    gdal.SetConfigOption("OGR_CURRENT_DATE", FIXED_DATE)

    dst_srs = osr.SpatialReference()
    dst_srs.ImportFromEPSG(TARGET_EPSG)
    dst_srs.SetAxisMappingStrategy(osr.OAMS_TRADITIONAL_GIS_ORDER)

    src = gdal.OpenEx(a.src, gdal.OF_VECTOR | gdal.OF_READONLY)
    if src is None:
        raise SystemExit("make_tiled_city: cannot open %s" % a.src)

    def ct_for(name):
        s = src.GetLayerByName(name)
        srs = s.GetSpatialRef() if s is not None else None
        if srs is None:
            return None
        srs = srs.Clone()
        srs.SetAxisMappingStrategy(osr.OAMS_TRADITIONAL_GIS_ORDER)
        return osr.CoordinateTransformation(srs, dst_srs)

    parcels, p_skipped, p_gtype = read_layer(src, a.layer, ct_for(a.layer))
    buildings, b_skipped, b_gtype = [], 0, ogr.wkbPolygon
    if a.buildings_layer:
        buildings, b_skipped, b_gtype = read_layer(src, a.buildings_layer,
                                                   ct_for(a.buildings_layer))
    if not parcels:
        raise SystemExit("make_tiled_city: layer %r has no parcel with a geometry" % a.layer)

    p_shapes = [to_polygons(g) for _, g in parcels]
    b_shapes = [to_polygons(g) for _, g in buildings]
    homes = home_parcels(buildings, parcels)

    # Block centre (bounding-box centre) and radius over every vertex of parcels and buildings.
    allpts = np.vstack([ring for _, polys in p_shapes + b_shapes for poly in polys for ring in poly])
    lo, hi = allpts.min(axis=0), allpts.max(axis=0)
    centre = (lo + hi) / 2.0
    radius = float(np.sqrt(((allpts - centre) ** 2).sum(axis=1)).max())
    # A stretch of 1 + D and a shear of D / 2 take a vertex at most (1 + D)(1 + D / 2) as far.
    spacing = 2.0 * (radius * (1.0 + a.distort) * (1.0 + a.distort / 2.0) + a.jitter * math.sqrt(2.0)) + a.gap

    per_copy = len(parcels)
    ncopies = -(-a.parcels // per_copy)
    cols = int(math.ceil(math.sqrt(ncopies)))
    rng = random.Random(a.seed)
    placements = []  # (rotation matrix, destination of the block centre)
    for c in range(ncopies):
        theta = rng.uniform(0.0, 2.0 * math.pi)
        dx, dy = rng.uniform(-a.jitter, a.jitter), rng.uniform(-a.jitter, a.jitter)
        row, col = divmod(c, cols)
        cs, sn = math.cos(theta), math.sin(theta)
        rot = np.array([[cs, -sn], [sn, cs]])
        if a.distort > 0:
            # Drawn after the copy's angle and offset, so --distort 0 gives the same file as before.
            sx, sy = rng.uniform(1 - a.distort, 1 + a.distort), rng.uniform(1 - a.distort, 1 + a.distort)
            shear = rng.uniform(-a.distort / 2, a.distort / 2)
            rot = rot @ np.array([[sx, sx * shear], [0.0, sy]])
        dest = centre + np.array([col * spacing + dx, row * spacing + dy])
        placements.append((rot, dest))

    def plot_items():
        left = a.parcels
        for c, (rot, dest) in enumerate(placements):
            for i, shape in enumerate(p_shapes):
                if left == 0:
                    return
                yield parcels[i][0], c, to_wkb(*transform_shape(shape, rot, centre, dest))
                left -= 1

    last_count = a.parcels - (ncopies - 1) * per_copy  # parcels of the last copy

    def building_items():
        for c, (rot, dest) in enumerate(placements):
            partial = c == ncopies - 1 and last_count < per_copy
            for j, shape in enumerate(b_shapes):
                if partial and (homes[j] is None or homes[j] >= last_count):
                    continue
                yield buildings[j][0], c, to_wkb(*transform_shape(shape, rot, centre, dest))

    tmp = a.output + ".tmp-%d.gpkg" % os.getpid()
    if os.path.exists(tmp):
        os.remove(tmp)
    drv = ogr.GetDriverByName("GPKG")
    try:
        ds = drv.CreateDataSource(tmp)
        plyr = create_layer(ds, "plots", dst_srs, p_gtype)
        n_p = write_layer(ds, plyr, plot_items())
        n_b = 0
        if a.buildings_layer:
            blyr = create_layer(ds, "buildings", dst_srs, b_gtype)
            n_b = write_layer(ds, blyr, building_items())
        ds = None
        os.replace(tmp, a.output)
    except BaseException:
        ds = None
        if os.path.exists(tmp):
            os.remove(tmp)
        raise

    width = cols * spacing
    height = int(math.ceil(ncopies / cols)) * spacing
    print("make_tiled_city: %s: %d plots, %d buildings in %d copies of %d plots + %d buildings "
          "(grid %d columns, cell %.0f m, block radius %.0f m, about %.1f x %.1f km), EPSG:%d, "
          "seed %d; skipped null/empty source geometries: %d plots, %d buildings"
          % (a.output, n_p, n_b, ncopies, per_copy, len(buildings), cols, spacing, radius,
             width / 1000.0, height / 1000.0, TARGET_EPSG, a.seed, p_skipped, b_skipped),
          file=sys.stderr)


if __name__ == "__main__":
    main()
