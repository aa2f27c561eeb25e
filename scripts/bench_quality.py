#!/usr/bin/python3
"""Fewest words, side by side in one run: urbandict, a scripted baseline and the exact minimum.

For every city and eps it prints, and writes with --json:
  * urbandict build: words, area-weighted IoU, seconds (one build per eps);
  * the scripted baseline (URBANDICT_BASELINE=path/to/baseline_dictionary.py) at 512 rays, as
    strict as the error urbandict holds, and at its default 64 rays: words, IoU, and seconds
    for that eps alone (its reading, signatures and candidates, which it shares between the eps
    of one run, plus that eps' clustering and evaluation); its answers are kept in --work;
  * the exact minimum where the layer has at most --minimum-limit structures: the eps-graph at
    the error urbandict holds its instances to (build/tests/urbandict_eps_graph), solved as a
    minimum set cover by HiGHS through scipy's milp (a time limit gives its best cover and the
    solver's lower bound: "1 548-1 560").
The cities: the real sample layers; a tiled city of exact copies of the Bubenec plots; and
diverse cities, each copy of the block stretched and sheared (make_tiled_city.py --distort), so
that no two copies of a shape are alike. They are made once into --work and kept there.

  scripts/bench_quality.py [--build build] [--work DIR] [--sizes 10000,100000] [--eps 0.5,1,2]
                         [--distort 0.05,0.15] [--minimum-limit 10000] [--time-limit 300]
                         [--only diverse|tiled|real] [--json OUT] [--results]
--results also appends the run's rows to bench/results/<commit>.json (scripts/bench_results.py).
Needs Debian's python3-gdal, python3-numpy and python3-scipy.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
from scipy.optimize import Bounds, LinearConstraint, milp
from scipy.sparse import coo_matrix

HERE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PYTHON = "/usr/bin/python3"  # Debian's, with the GDAL bindings


def minimum_cover(graph_text, time_limit):
    """(best cover found, solver's lower bound, status) on an eps-graph's text."""
    n = 0
    rows, cols = [], []
    for line in graph_text.splitlines():
        parts = line.split()
        if parts[0] == "n":
            n = int(parts[1])
        elif parts[0] != "fid":
            cols.append(int(parts[0]))
            rows.append(int(parts[1]))
    rows += list(range(n))  # every structure covers itself
    cols += list(range(n))
    a = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n)).tocsr()
    a.data[:] = 1.0
    result = milp(c=np.ones(n), constraints=LinearConstraint(a, lb=np.ones(n), ub=np.inf), integrality=np.ones(n),
                  bounds=Bounds(0, 1), options={"time_limit": time_limit})
    best = int(round(result.x.sum())) if result.x is not None else None
    bound = getattr(result, "mip_dual_bound", None)
    bound = int(np.ceil(bound - 1e-6)) if bound is not None and np.isfinite(bound) else best
    return best, bound, result.message


def run_urbandict(cli, path, layer, role, eps, scratch):
    out = os.path.join(scratch, "urbandict.gpkg")
    flag = "--parcels" if role == "parcels" else "--buildings"
    start = time.perf_counter()
    report = json.loads(subprocess.run([cli, "build", flag, path, flag + "-layer", layer, "--eps", str(eps), "-o", out,
                                        "--overwrite", "--json"], check=True, capture_output=True, text=True).stdout)
    seconds = time.perf_counter() - start
    d = report["dictionary"]
    return {"words": d["words"], "structures": d["structures"], "iou": d["iou"]["area_weighted_mean"], "seconds": seconds,
            "timing": d.get("timing", {})}


def run_baseline(baseline, path, layer, eps_list, rays, work):
    """Words, IoU and one-eps seconds per eps from one run of the baseline over every eps. The
    baseline is not ours and does not change with our code: its answer is kept in `work`,
    beside the city, and read again while the city, the baseline and the eps are the same."""
    eps_text = ",".join(str(e) for e in eps_list)
    stamp = f"{os.path.basename(path)}-{layer}-{rays}-{eps_text}-{int(os.path.getmtime(path))}-{int(os.path.getmtime(baseline))}"
    out = os.path.join(work, f"baseline-{stamp}.json")
    if not os.path.exists(out):
        subprocess.run([PYTHON, baseline, path, "--layer", layer, "--eps", eps_text, "--K", str(rays), "--json", out + ".partial",
                        "--quiet"], check=True, capture_output=True, text=True)
        os.replace(out + ".partial", out)
    with open(out) as fh:
        b = json.load(fh)
    shared = sum(b["times_s"].get(k, 0.0) for k in ("load", "signatures", "candidates"))
    return {r["eps"]: {"words": r["words"], "iou": r["area_weighted_iou"], "seconds": shared + r["clustering_s"] + r["evaluate_s"]}
            for r in b["results"]}


def make_city(work, name, parcels, distort):
    path = os.path.join(work, f"{name}.gpkg")
    if not os.path.exists(path):
        # The tiled city is bench_e2e.sh's (seed 1); the diverse ones are drawn with seed 3.
        args = [PYTHON, os.path.join(HERE, "scripts", "make_tiled_city.py"), os.path.join(HERE, "sample_gpkg", "bubenec.gpkg"),
                "--layer", "plots", "--parcels", str(parcels), "--seed", "3" if distort > 0 else "1", "-o", path]
        if distort > 0:
            args += ["--distort", str(distort)]
        subprocess.run(args, check=True, capture_output=True, text=True)
    return path


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", default=os.path.join(HERE, "build"))
    ap.add_argument("--work", default=os.path.join(tempfile.gettempdir(), "urbandict-bench-words"))
    ap.add_argument("--sizes", default="10000,100000")
    ap.add_argument("--eps", default="0.5,1,2")
    ap.add_argument("--distort", default="0.05,0.15")
    ap.add_argument("--minimum-limit", type=int, default=10000)
    ap.add_argument("--time-limit", type=float, default=300.0)
    ap.add_argument("--only", choices=["diverse", "tiled", "real"])
    ap.add_argument("--no-baseline-512", action="store_true", help="leave out the baseline at 512 rays (slow at 100 000)")
    ap.add_argument("--json")
    ap.add_argument("--results", action="store_true", help="append the run to bench/results/<commit>.json")
    args = ap.parse_args()
    cli = os.path.join(args.build, "plugin", "cli", "urbandict")
    graph_tool = os.path.join(args.build, "tests", "urbandict_eps_graph")
    baseline = os.environ.get("URBANDICT_BASELINE")
    eps_list = [float(e) for e in args.eps.split(",")]
    os.makedirs(args.work, exist_ok=True)

    cities = []  # (label, path, layer, role)
    if args.only in (None, "real"):
        cities += [("Bubenec plots", os.path.join(HERE, "sample_gpkg", "bubenec.gpkg"), "plots", "parcels"),
                   ("Bubenec buildings", os.path.join(HERE, "sample_gpkg", "bubenec.gpkg"), "buildings", "buildings"),
                   ("Tenerife parcels", os.path.join(HERE, "sample_gpkg", "tenerife.gpkg"), "parcels", "parcels")]
    for size in [int(s) for s in args.sizes.split(",")]:
        if args.only in (None, "tiled"):
            cities.append((f"tiled {size}", make_city(args.work, f"tiled-{size}", size, 0.0), "plots", "parcels"))
        if args.only in (None, "diverse"):
            for d in [float(x) for x in args.distort.split(",")]:
                cities.append((f"diverse {d:g} {size}", make_city(args.work, f"diverse-{d:g}-{size}", size, d), "plots", "parcels"))

    rows = []
    with tempfile.TemporaryDirectory() as scratch:
        for label, path, layer, role in cities:
            base = {}
            if baseline:
                for rays in ([64] if args.no_baseline_512 else [512, 64]):
                    base[rays] = run_baseline(baseline, path, layer, eps_list, rays, args.work)
            for eps in eps_list:
                u = run_urbandict(cli, path, layer, role, eps, scratch)
                row = {"city": label, "eps": eps, "structures": u["structures"], "words": u["words"], "iou": u["iou"], "seconds": u["seconds"],
                       "timing": u["timing"]}
                for rays, results in base.items():
                    b = results.get(eps)
                    if b is None:
                        continue
                    row[f"baseline_{rays}_words"] = b["words"]
                    row[f"baseline_{rays}_iou"] = b["iou"]
                    row[f"baseline_{rays}_seconds"] = b["seconds"]
                if u["structures"] <= args.minimum_limit:
                    graph = subprocess.run([graph_tool, path, layer, role, str(eps)], check=True, capture_output=True, text=True).stdout
                    best, bound, status = minimum_cover(graph, args.time_limit)
                    row.update({"minimum": best, "minimum_bound": bound, "solver": status})
                rows.append(row)
                text = f"{label:22s} eps {eps:4g}: {u['words']:6d} words, IoU {u['iou']:.3f}, {u['seconds']:7.1f} s"
                for rays in base:
                    if f"baseline_{rays}_words" in row:
                        text += (f" | baseline {rays} rays {row[f'baseline_{rays}_words']:6d} words"
                                 f" ({row['words'] / row[f'baseline_{rays}_words']:.3f} x), IoU {row[f'baseline_{rays}_iou']:.3f},"
                                 f" {row[f'baseline_{rays}_seconds']:7.1f} s")
                if "minimum" in row and row["minimum"]:
                    low = row["minimum_bound"] if row["minimum_bound"] is not None else row["minimum"]
                    text += f" | minimum {low}-{row['minimum']} ({u['words'] / low:.3f} x the bound)"
                print(text, flush=True)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1)
    if args.results:
        import bench_results
        print("raw run appended to", bench_results.append("scripts/bench_quality.py", sys.argv[1:], rows,
                                                          {"baseline": baseline}))


if __name__ == "__main__":
    main()
