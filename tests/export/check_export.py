#!/usr/bin/python3
"""Checks urbandict's 3D exports with readers that are not ours.

CityJSON: validated against the official CityJSON 2.0.2 JSON Schemas (python3-jsonschema),
then every GeometryInstance is applied to its template (matrix, then the reference point, as
the specification says) and the ground vertices of the instantiated buildings are compared
with the result's instance_buildings, taken into the file's CRS by GDAL/PROJ.

glTF: check_glb.mjs reads it with the Khronos glTF-Validator and with three.js (which draws
EXT_mesh_gpu_instancing, and a file without it as one plain mesh per structure); the
instances' ground vertices are compared the same way, and every roof must face up and every
floor down as three.js renders them.

Usage: check_export.py RESULT.gpkg [--cityjson FILE] [--glb FILE --node-path DIR]
       [--schemas DIR] [--tolerance METRES] [--min-mirrored N]
Prints a JSON summary; exits 1 on the first failed check.
"""
import argparse
import json
import math
import os
import pathlib
import subprocess
import sys

import jsonschema
from osgeo import ogr, osr

ogr.UseExceptions()
osr.UseExceptions()


def fail(message):
    print("FAIL: " + message, file=sys.stderr)
    sys.exit(1)


def instance_buildings(result, epsg):
    """structure_id -> ground vertices of its instance_buildings, in EPSG:epsg."""
    ds = ogr.Open(result)
    layer = ds.GetLayerByName("instance_buildings")
    target = osr.SpatialReference()
    target.ImportFromEPSG(epsg)
    target.SetAxisMappingStrategy(osr.OAMS_TRADITIONAL_GIS_ORDER)
    source = layer.GetSpatialRef().Clone()
    source.SetAxisMappingStrategy(osr.OAMS_TRADITIONAL_GIS_ORDER)
    transform = osr.CoordinateTransformation(source, target)
    out = {}
    for f in layer:
        g = f.GetGeometryRef().Clone()
        g.Transform(transform)
        points = out.setdefault(f.GetField("structure_id"), [])
        for polygon in g:
            for ring in polygon:
                points.extend((ring.GetX(i), ring.GetY(i)) for i in range(ring.GetPointCount()))
    mirrored = {f.GetField("structure_id"): f.GetField("mirrored") for f in ds.GetLayerByName("instances")}
    return out, mirrored


def farthest(a, b):
    """Largest distance from a point of a to its nearest point of b."""
    return max(min(math.hypot(p[0] - q[0], p[1] - q[1]) for q in b) for p in a)


def compare(name, placed, truth, mirrored, tolerance, min_mirrored):
    """placed: structure_id -> ground vertices from the export."""
    if not placed:
        fail(name + ": no instances")
    worst, mirrored_checked = 0.0, 0
    for structure, points in placed.items():
        if structure not in truth:
            fail("%s: structure %d has buildings in the export but none in instance_buildings" % (name, structure))
        d = max(farthest(points, truth[structure]), farthest(truth[structure], points))
        worst = max(worst, d)
        if d > tolerance:
            fail("%s: structure %d lands %.4f m from its instance_buildings (tolerance %.3f m)" % (name, structure, d, tolerance))
        mirrored_checked += 1 if mirrored.get(structure) else 0
    if mirrored_checked < min_mirrored:
        fail("%s: only %d mirrored instances checked, %d wanted" % (name, mirrored_checked, min_mirrored))
    return {"instances": len(placed), "mirrored": mirrored_checked, "max_distance_m": worst}


def check_cityjson(path, schemas, result, tolerance, min_mirrored):
    doc = json.load(open(path))
    store = {}
    for f in pathlib.Path(schemas).glob("*.json"):
        s = json.load(open(f))
        store[s["$id"]] = s
    main = store[next(k for k in store if k.endswith("/cityjson.schema.json"))]
    resolver = jsonschema.RefResolver(base_uri=main["$id"], referrer=main, store=store)
    errors = sorted(jsonschema.Draft7Validator(main, resolver=resolver).iter_errors(doc), key=lambda e: list(e.path))
    if errors:
        fail("CityJSON schema: %d errors, first: %s at %s" % (len(errors), errors[0].message[:300], list(errors[0].path)))
    epsg = int(doc["metadata"]["referenceSystem"].rsplit("/", 1)[1])
    truth, mirrored = instance_buildings(result, epsg)
    scale, translate = doc["transform"]["scale"], doc["transform"]["translate"]
    templates = doc["geometry-templates"]["templates"]
    template_vertices = doc["geometry-templates"]["vertices-templates"]
    placed = {}
    for obj in doc["CityObjects"].values():
        for g in obj["geometry"]:
            if g["type"] != "GeometryInstance":
                continue
            ref = doc["vertices"][g["boundaries"][0]]
            rx, ry = (ref[i] * scale[i] + translate[i] for i in range(2))
            m = g["transformationMatrix"]
            used = set()

            def walk(x):
                if isinstance(x, list):
                    for y in x:
                        walk(y)
                else:
                    used.add(x)
            walk(templates[g["template"]]["boundaries"])
            points = []
            for i in sorted(used):
                x, y, z = template_vertices[i]
                if abs(z) > 1e-9:
                    continue
                points.append((m[0] * x + m[1] * y + m[2] * z + m[3] + rx, m[4] * x + m[5] * y + m[6] * z + m[7] + ry))
            placed[obj["attributes"]["structure_id"]] = points
    summary = compare("CityJSON", placed, truth, mirrored, tolerance, min_mirrored)
    summary["epsg"] = epsg
    summary["templates"] = len(templates)
    return summary


def check_glb(path, node_path, result, tolerance, min_mirrored):
    script = os.path.join(os.path.dirname(os.path.abspath(__file__)), "check_glb.mjs")
    run = subprocess.run(["node", script, path], capture_output=True, text=True, env=dict(os.environ, NODE_PATH=node_path))
    if run.returncode != 0:
        fail("glTF readers: " + run.stderr[-2000:])
    read = json.loads(run.stdout)
    if read["errors"] != 0:
        fail("glTF-Validator: %d errors: %s" % (read["errors"], json.dumps(read["messages"])[:2000]))
    if read["roofsDown"] or read["floorsUp"] or read["roofsUp"] == 0:
        fail("glTF winding: %d roof triangles face down, %d floor triangles up (of %d)" % (read["roofsDown"], read["floorsUp"], read["roofsUp"]))
    epsg = int(read["extras"]["crs"].split(":")[1])
    ox, oy = read["extras"]["origin"][0], read["extras"]["origin"][1]
    truth, mirrored = instance_buildings(result, epsg)
    placed = {i["structure_id"]: [(x + ox, -z + oy) for x, z in i["ground"]] for i in read["instances"]}
    summary = compare("glTF", placed, truth, mirrored, tolerance, min_mirrored)
    summary.update({"epsg": epsg, "validator_errors": 0, "validator_warnings": read["warnings"], "roof_triangles_up": read["roofsUp"],
                    "extensions_used": read["extensionsUsed"], "meshes": read["meshes"], "mesh_nodes": read["meshNodes"],
                    "instanced": sum(1 for i in read["instances"] if i["instanced"])})
    return summary


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("result")
    parser.add_argument("--cityjson")
    parser.add_argument("--glb")
    parser.add_argument("--node-path")
    parser.add_argument("--schemas", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "data", "cityjson-schemas-2.0.2"))
    parser.add_argument("--tolerance", type=float, default=0.02)
    parser.add_argument("--min-mirrored", type=int, default=0)
    a = parser.parse_args()
    summary = {}
    if a.cityjson:
        summary["cityjson"] = check_cityjson(a.cityjson, a.schemas, a.result, a.tolerance, a.min_mirrored)
    if a.glb:
        summary["glb"] = check_glb(a.glb, a.node_path, a.result, a.tolerance, a.min_mirrored)
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
