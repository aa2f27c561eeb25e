#!/usr/bin/python3
"""Writes a synthetic city whose copies of one building carry one texture, turned with them.

make_textured_copies.py OUT_DIR: OUT_DIR/copies.gpkg (layer buildings, EPSG:32633) and
OUT_DIR/copies.tif (UInt16, 0.25 m, the same CRS, nodata 0). Six copies of an L-shaped
footprint at the angles below, each pixel inside a copy the texture at the point of the
shape it shows; outside, a background that differs everywhere. Rebuilt from one word, every
copy must come back as its own pixels (tests/e2e/image_export_test.cpp).
"""
import math
import sys

import numpy as np
from osgeo import gdal, ogr, osr

SHAPE = [(0, 0), (12, 0), (12, 4), (5, 4), (5, 8), (0, 8)]
ANGLES = [0, 23, 71, 137, 200, 311]
PIXEL = 0.25
CELL = 40.0
ORIGIN = (500000.0, 5550000.0)


def centroid(points):
    a = cx = cy = 0.0
    for (x0, y0), (x1, y1) in zip(points, points[1:] + points[:1]):
        c = x0 * y1 - x1 * y0
        a += c
        cx += (x0 + x1) * c
        cy += (y0 + y1) * c
    return cx / (3 * a), cy / (3 * a)


def texture(x, y):
    """The building's own pattern, in metres of the shape about its centroid."""
    return 1000 + 400 * np.sin(0.9 * x) * np.cos(0.6 * y) + 30 * x + 15 * y


def main(out):
    cx, cy = centroid(SHAPE)
    cols, rows = 3, 2
    width, height = int(cols * CELL / PIXEL), int(rows * CELL / PIXEL)
    srs = osr.SpatialReference()
    srs.ImportFromEPSG(32633)
    xs = ORIGIN[0] + (np.arange(width) + 0.5) * PIXEL
    ys = ORIGIN[1] + rows * CELL - (np.arange(height) + 0.5) * PIXEL
    X, Y = np.meshgrid(xs, ys)
    image = 200 + 50 * np.sin(0.3 * X + 0.2 * Y) + 0.001 * (X - ORIGIN[0]) ** 2
    vector = ogr.GetDriverByName("GPKG").CreateDataSource(out + "/copies.gpkg")
    layer = vector.CreateLayer("buildings", srs, ogr.wkbPolygon)
    for k, angle in enumerate(ANGLES):
        t = math.radians(angle)
        centre = (ORIGIN[0] + (k % cols + 0.5) * CELL, ORIGIN[1] + (k // cols + 0.5) * CELL)
        ring = ogr.Geometry(ogr.wkbLinearRing)
        for px, py in SHAPE + SHAPE[:1]:
            u, v = px - cx, py - cy
            ring.AddPoint_2D(centre[0] + u * math.cos(t) - v * math.sin(t), centre[1] + u * math.sin(t) + v * math.cos(t))
        polygon = ogr.Geometry(ogr.wkbPolygon)
        polygon.AddGeometry(ring)
        feature = ogr.Feature(layer.GetLayerDefn())
        feature.SetGeometry(polygon)
        layer.CreateFeature(feature)
        # Each pixel near the copy shows the shape's texture at the point it covers (turned back).
        dx, dy = X - centre[0], Y - centre[1]
        u = dx * math.cos(t) + dy * math.sin(t)
        v = -dx * math.sin(t) + dy * math.cos(t)
        near = (np.abs(u) < 12) & (np.abs(v) < 12)
        image[near] = texture(u[near], v[near])[...]
    vector = None
    raster = gdal.GetDriverByName("GTiff").Create(out + "/copies.tif", width, height, 1, gdal.GDT_UInt16, ["TILED=YES", "COMPRESS=DEFLATE"])
    raster.SetGeoTransform((ORIGIN[0], PIXEL, 0, ORIGIN[1] + rows * CELL, 0, -PIXEL))
    raster.SetProjection(srs.ExportToWkt())
    band = raster.GetRasterBand(1)
    band.SetNoDataValue(0)
    band.WriteArray(np.clip(np.round(image), 1, 65535).astype(np.uint16))
    raster = None


if __name__ == "__main__":
    main(sys.argv[1])
