#!/usr/bin/python3
"""The share of a build's time each stage takes, which the progress bar gives it.

Builds each sample city (twice) and two cities of 10 000 structures made from the Bubenec plots
by scripts/make_tiled_city.py (exact copies, and --distort 0.15), all at eps 1 m, and prints:
  * for each city, each stage's share of the build's time, from the report's dictionary.timing
    (the stages of engine/run/build_progress.hpp), and the mean over the sample cities and over
    the large cities: the tables sample_city_shares and large_city_shares hold these;
  * the shares within the search (neighbours, queue, scan, cover, mend), whose mean of the two
    kinds of city engine/dictionary/detail/queue.hpp holds as searched_neighbours, queue_drained and
    candidates_scanned;
  * how far the progress the build reports is from the share of time gone, at its worst, with
    the plan as built (through the Python binding's progress callback).

  scripts/progress_shares.py [--build build] [--work DIR]
Needs Debian's python3-gdal (for make_tiled_city.py).
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SAMPLE = os.path.join(HERE, "sample_gpkg")
STAGES = [("read", ["read_s"]), ("assembly", ["assembly_s"]), ("layer", ["signatures_s", "adjacency_s", "layer_turns_s"]),
          ("structures", ["summary_and_structures_s"]), ("dictionary", ["dictionary_s"]),
          ("instances", ["instances_s", "instance_rows_s"]), ("write", ["write_s"])]
SEARCH = ["dictionary_neighbours_s", "dictionary_queue_s", "dictionary_scan_s", "dictionary_cover_s", "dictionary_mend_s"]
SAMPLES = [
    ("bubenec", ["--parcels", SAMPLE + "/bubenec.gpkg", "--parcels-layer", "plots", "--buildings", SAMPLE + "/bubenec.gpkg",
                 "--buildings-layer", "buildings"]),
    ("tenerife", ["--parcels", SAMPLE + "/tenerife.gpkg", "--parcels-layer", "parcels", "--buildings", SAMPLE + "/tenerife.gpkg",
                  "--buildings-layer", "buildings", "--floors-field", "floors"]),
    ("atlanta", ["--parcels", SAMPLE + "/atlanta.gpkg", "--raster", SAMPLE + "/atlanta.tif", "--assume-crs", "EPSG:2240",
                 "--min-area", "0.5"]),
    ("alexandria", ["--parcels", SAMPLE + "/alexandria.gpkg", "--buildings", SAMPLE + "/alexandria.gpkg", "--buildings-layer",
                    "buildings", "--height-field", "HEIGHT"]),
]


def build(cli, args, out):
    r = subprocess.run([cli, "build", "-q", "--json", "--eps", "1", "--overwrite", "-o", out] + args,
                       stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, check=True)
    return json.loads(r.stdout)["dictionary"]["timing"]


def shares(timing):
    seconds = [sum(timing.get(k, 0.0) for k in keys) for _, keys in STAGES]
    total = sum(seconds)
    return [s / total for s in seconds]


def search_shares(timing):
    seconds = [timing.get(k, 0.0) for k in SEARCH]
    total = sum(seconds)
    return [s / total for s in seconds]


def worst_lag(library, args, out):
    """The largest |reported fraction - share of the time gone| over one build's progress."""
    sys.path.insert(0, os.path.join(HERE, "plugin", "python"))
    os.environ["URBANDICT_LIBRARY"] = library
    import urbandict
    parameters = {"eps": 1.0, "output": out, "overwrite": True}
    flags = dict(zip(args[0::2], args[1::2]))
    names = {"--parcels": "parcels", "--parcels-layer": "parcels_layer", "--buildings": "buildings",
             "--buildings-layer": "buildings_layer", "--floors-field": "floors_field", "--height-field": "height_field",
             "--raster": "raster", "--assume-crs": "assume_crs", "--min-area": "min_area_m2"}
    for flag, value in flags.items():
        parameters[names[flag]] = float(value) if flag == "--min-area" else value
    log = []
    start = time.monotonic()
    with urbandict.Context() as ctx:
        ctx.run("build", parameters, progress=lambda f, m: log.append((time.monotonic() - start, f)) or True)
    total = log[-1][0]
    return max(abs(f - t / total) for t, f in log)


def row(name, values):
    print("%-22s" % name + " ".join("%10.3f" % v for v in values))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", default=os.path.join(HERE, "build"))
    ap.add_argument("--work", default=None, help="where the 10 000-structure cities are made and kept")
    a = ap.parse_args()
    cli = os.path.join(a.build, "plugin", "cli", "urbandict")
    library = os.path.join(a.build, "plugin", "capi", "liburbandict.so.1")
    work = a.work or tempfile.mkdtemp(prefix="urbandict-progress-")
    os.makedirs(work, exist_ok=True)
    large = []
    for name, distort in (("tiled-10000", "0"), ("diverse-0.15-10000", "0.15")):
        path = os.path.join(work, name + ".gpkg")
        if not os.path.exists(path):
            subprocess.run(["/usr/bin/python3", os.path.join(HERE, "scripts", "make_tiled_city.py"), SAMPLE + "/bubenec.gpkg",
                            "--layer", "plots", "--parcels", "10000", "--distort", distort, "--seed", "3", "-o", path], check=True)
        large.append((name, ["--parcels", path, "--parcels-layer", "plots"]))
    out = os.path.join(work, "progress.gpkg")
    print("%-22s" % "city" + " ".join("%10s" % n for n, _ in STAGES) + "   worst lag")
    tables = {"sample": [], "large": []}
    search = {"sample": [], "large": []}
    for kind, cities, repeats in (("sample", SAMPLES, 2), ("large", large, 1)):
        for name, args in cities:
            for _ in range(repeats):
                timing = build(cli, args, out)
                tables[kind].append(shares(timing))
                search[kind].append(search_shares(timing))
                row(name, tables[kind][-1])
            print("%-22s%s   %.3f" % ("", " " * 10 * len(STAGES) + " " * (len(STAGES) - 1), worst_lag(library, args, out)))
    for kind, rows in tables.items():
        row("mean, %s" % kind, [sum(c) / len(rows) for c in zip(*rows)])
    print()
    print("%-22s" % "within the search" + " ".join("%10s" % k.replace("dictionary_", "").replace("_s", "") for k in SEARCH))
    means = {kind: [sum(c) / len(rows) for c in zip(*rows)] for kind, rows in search.items()}
    for kind, m in means.items():
        row("mean, %s" % kind, m)
    row("mean of the two", [(x + y) / 2 for x, y in zip(means["sample"], means["large"])])


if __name__ == "__main__":
    main()
