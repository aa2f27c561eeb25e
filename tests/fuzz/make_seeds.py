#!/usr/bin/python3
"""Writes the fuzz targets' seed corpora (tests/fuzz/corpus/<target>/) from the real sample data:
request JSON like the tests and the docs send, WKB of real Tenerife parcels with their buildings,
and small groups of real Tenerife parcels quantised as run_input.cpp decodes them.
Run from anywhere: /usr/bin/python3 tests/fuzz/make_seeds.py"""
import json
import os
import struct

from osgeo import ogr

here = os.path.dirname(os.path.abspath(__file__))
repo = os.path.dirname(os.path.dirname(here))
tenerife = os.path.join(repo, "sample_gpkg", "tenerife.gpkg")
BASE_X, BASE_Y, STEP = 358850, 3124100, 0.05  # as in run_input.cpp


def write(target, name, data):
    folder = os.path.join(here, "corpus", target)
    os.makedirs(folder, exist_ok=True)
    with open(os.path.join(folder, name), "wb") as f:
        f.write(data)


def requests():
    sample = "sample_gpkg/"
    city = {"parcels": sample + "tenerife.gpkg", "parcels_layer": "parcels",
            "buildings": sample + "tenerife.gpkg", "buildings_layer": "buildings", "floors_field": "floors"}
    seeds = {
        "inspect": {"algorithm": "inspect", "parameters": {"parcels": sample + "bubenec.gpkg", "parcels_layer": "plots"}},
        "inspect_raster": {"algorithm": "inspect", "parameters": {"parcels": sample + "atlanta.gpkg", "raster": sample + "atlanta.tif",
                                                                  "assume_crs": "EPSG:2240", "min_area_m2": 0.5}},
        "build": {"algorithm": "build", "parameters": dict(city, eps=1.5, output="out.gpkg", overwrite=True)},
        "build_all": {"algorithm": "build", "parameters": dict(city, eps=0.5, output="out.gpkg", angles=128, oversample=4, rings=8,
                                                               parcel_weight=1, building_weight=0.5, height_weight=0.1, image_weight=0,
                                                               mirror=True, error_norm="max", error_units="relative", k=16,
                                                               **{"lambda": 0.3}, cluster_radius_max_m=100.0, adjacency_gap_m=2,
                                                               min_iou=0.5, local_search="none", storey_height_m=3.2,
                                                               building_share_min=0.2)},
        "compare": {"algorithm": "compare", "parameters": dict(city, fid_a=1, fid_b=2, mirror=True)},
        "neighbours": {"algorithm": "neighbours", "parameters": dict(city, fid=3, k=5, candidates="size_window", window=32)},
        "bad_type": {"algorithm": "build", "parameters": {"parcels": 3, "eps": "one", "output": None}},
        "bad_range": {"algorithm": "neighbours", "parameters": {"parcels": "x.gpkg", "fid": 1.5, "k": 0, "angles": 7}},
        "unknown": {"algorithm": "build", "parameters": {"eps": 1, "output": "o.gpkg", "colour": "red"}, "extra": []},
    }
    for name, request in seeds.items():
        write("request", name + ".json", json.dumps(request, ensure_ascii=False).encode())
    write("request", "non_ascii.json", json.dumps({"algorithm": "inspect", "parameters": {
        "parcels": "données/parcelles \"cadastre\".gpkg", "parcels_layer": "parcelas'; DROP TABLE x;--"}},
        ensure_ascii=False).encode())


def features(layer_name):
    ds = ogr.Open(tenerife)
    layer = ds.GetLayerByName(layer_name)
    out = []
    for f in layer:
        g = f.GetGeometryRef()
        out.append((f.GetFID(), g.Clone(), f.GetField("floors") if layer_name == "buildings" else None))
    return out


def geometry(parcels, buildings):
    written = 0
    for fid, parcel, _ in parcels:
        on_it = [b for b in buildings if b[1].Intersects(parcel)]
        if not on_it:
            continue
        a = parcel.ExportToIsoWkb()
        b = on_it[0][1].ExportToIsoWkb()
        write("geometry", "parcel_%d_building_%d" % (fid, on_it[0][0]), struct.pack("<H", len(a)) + a + b)
        written += 1
        if written == 8:
            break
    for fid, parcel, _ in parcels[:3]:
        a = parcel.ExportToIsoWkb()
        write("geometry", "parcel_%d" % fid, struct.pack("<H", len(a)) + a)


def quantised(g, kind):
    ring = g.GetGeometryRef(0) if g.GetGeometryName() == "POLYGON" else g.GetGeometryRef(0).GetGeometryRef(0)
    points = ring.GetPoints()[:-1]
    if len(points) > 16:
        return None
    data = struct.pack("<BB", kind, len(points) - 3)
    for x, y, *_ in points:
        data += struct.pack("<hh", round((x - BASE_X) / STEP), round((y - BASE_Y) / STEP))
    return data


def runs(parcels, buildings):
    small = [p for p in parcels if quantised(p[1], 0) is not None]
    for seed in range(6):
        group = small[seed * 4:seed * 4 + 4]
        data = struct.pack("<BB", 40 + 30 * seed, (seed % 4) << 3 | (seed & 1))
        for _, parcel, _ in group:
            data += quantised(parcel, 0)
            for _, b, floors in buildings:
                q = quantised(b, 1 | (int(floors or 0) & 0x7F) << 1)
                if q is not None and b.Intersects(parcel):
                    data += q
                    break
        write("run", "tenerife_group_%d" % seed, data)
        # The same city held in a zip, a gzip, a tar and in memory; the last two seeds with one
        # byte of the archive changed.
        container = seed % 4 | (4 if seed >= 4 else 0) | (seed * 5) << 3
        write("vsi", "tenerife_group_%d_in_%s" % (seed, ["zip", "gzip", "tar", "memory"][seed % 4]), bytes([container & 0xFF]) + data)


def edit(table, row, column, kind, value=b""):
    return bytes([table, row, column, kind, len(value)]) + value


def results():
    # command: 0 cut (eps 0.1 + bits 2-7 / 8), 1 export (format bits 2-4, all layers bit 5),
    # 2 report, 3 synthesize; then edits [table][row][column][kind][n][value] (result_input.cpp).
    write("result", "cut_unchanged", bytes([0 | 11 << 2]))
    write("result", "export_geojson_all_unchanged", bytes([1 | 1 << 2 | 1 << 5]))
    write("result", "export_cityjson_unchanged", bytes([1 | 4 << 2]))
    write("result", "report_unchanged", bytes([2]))
    write("result", "synthesize_unchanged", bytes([3]))
    write("result", "cut_text_in_a_number", bytes([0 | 3 << 2]) + edit(0, 3, 5, 3, b"abc") + edit(7, 1, 2, 3, b"\xff\xfe"))
    write("result", "export_nan_and_null", bytes([1 | 5 << 2]) + edit(1, 0, 3, 2, b"\x00\x00\x00\x00\x00\x00\xf8\x7f") + edit(2, 5, 4, 0))
    write("result", "report_rows_deleted", bytes([2]) + edit(3, 0, 0, 5) + edit(4, 9, 0, 6))
    write("result", "synthesize_geometry_blob", bytes([3]) + edit(1, 2, 1, 4, b"GP\x00\x01garbage") + edit(5, 0, 2, 7, b"\x02"))


requests()
parcels, buildings = features("parcels"), features("buildings")
geometry(parcels, buildings)
runs(parcels, buildings)
results()
