#!/usr/bin/python3
"""Writes a GeoJSON FeatureCollection of polygons as a TopoJSON topology, for the tests.

Each ring becomes an arc of its own (no shared arcs, no quantization: both are optional in
TopoJSON), so the coordinates are the GeoJSON's, and the topology, like most TopoJSON files,
names no CRS.

Usage: geojson_to_topojson.py IN.geojson OUT.json OBJECT_NAME
"""
import json
import sys

source, target, name = sys.argv[1:4]
collection = json.load(open(source))
arcs, geometries = [], []


def arc_indices(rings):
    out = []
    for ring in rings:
        arcs.append(ring)
        out.append([len(arcs) - 1])
    return out


for feature in collection["features"]:
    g = feature["geometry"]
    if g["type"] == "Polygon":
        geometries.append({"type": "Polygon", "arcs": arc_indices(g["coordinates"]), "properties": feature["properties"]})
    elif g["type"] == "MultiPolygon":
        geometries.append({"type": "MultiPolygon", "arcs": [arc_indices(p) for p in g["coordinates"]], "properties": feature["properties"]})
    else:
        sys.exit("%s: a %s, not a polygon" % (source, g["type"]))
topology = {"type": "Topology", "objects": {name: {"type": "GeometryCollection", "geometries": geometries}}, "arcs": arcs}
json.dump(topology, open(target, "w"))
