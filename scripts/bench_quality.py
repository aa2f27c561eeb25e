#!/usr/bin/python3
"""How close the dictionary comes to the fewest words possible, on the real sample layers.

For each layer and eps: `urbandict build` (timed, words from its report); the eps-graph the
dictionary measures (build/tests/urbandict_eps_graph: word i covers structure j when the
sampled error of j under i is within eps); and the exact minimum number of words on that
graph, as an integer programme (minimum set cover) solved by HiGHS through scipy's milp.
With URBANDICT_BASELINE pointing at a scripted baseline (baseline_dictionary.py), its words
and time are shown beside, side by side in the same run.

  scripts/bench_quality.py [--build build] [--eps 0.5,1,2]
Needs python3-scipy and python3-numpy (Debian).
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
from scipy.optimize import LinearConstraint, Bounds, milp
from scipy.sparse import coo_matrix

HERE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LAYERS = [
    ("bubenec.gpkg", "plots", "parcels"),
    ("bubenec.gpkg", "buildings", "buildings"),
    ("tenerife.gpkg", "parcels", "parcels"),
]


def minimum_cover(graph_text):
    """The fewest words covering every structure, and the solver's status."""
    n = 0
    rows, cols = [], []
    for line in graph_text.splitlines():
        parts = line.split()
        if parts[0] == "n":
            n = int(parts[1])
        elif parts[0] != "fid":
            word, member = int(parts[0]), int(parts[1])
            rows.append(member)
            cols.append(word)
    rows += list(range(n))  # every structure covers itself
    cols += list(range(n))
    a = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n)).tocsr()
    a.data[:] = 1.0
    result = milp(c=np.ones(n), constraints=LinearConstraint(a, lb=np.ones(n), ub=np.inf),
                  integrality=np.ones(n), bounds=Bounds(0, 1), options={"time_limit": 600})
    if result.x is None:
        return None, result.message
    return int(round(result.x.sum())), result.message


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", default=os.path.join(HERE, "build"))
    ap.add_argument("--eps", default="0.5,1,2")
    ap.add_argument("--json")
    args = ap.parse_args()
    cli = os.path.join(args.build, "plugin", "cli", "urbandict")
    graph_tool = os.path.join(args.build, "tests", "urbandict_eps_graph")
    baseline = os.environ.get("URBANDICT_BASELINE")
    rows = []
    with tempfile.TemporaryDirectory() as scratch:
        for source, layer, role in LAYERS:
            path = os.path.join(HERE, "sample_gpkg", source)
            for eps in [float(e) for e in args.eps.split(",")]:
                out = os.path.join(scratch, "out.gpkg")
                flag = "--parcels" if role == "parcels" else "--buildings"
                start = time.perf_counter()
                report = json.loads(subprocess.run(
                    [cli, "build", flag, path, flag + "-layer", layer, "--eps", str(eps), "-o", out, "--overwrite", "--json"],
                    check=True, capture_output=True, text=True).stdout)
                seconds = time.perf_counter() - start
                words = report["dictionary"]["words"]
                graph = subprocess.run([graph_tool, path, layer, role, str(eps)], check=True, capture_output=True, text=True).stdout
                minimum, status = minimum_cover(graph)
                row = {"layer": f"{source}:{layer}", "eps": eps, "structures": report["dictionary"]["structures"], "words": words,
                       "minimum": minimum, "words_over_minimum": words / minimum if minimum else None, "seconds": seconds,
                       "iou": report["dictionary"]["iou"]["area_weighted_mean"], "solver": status}
                if baseline:
                    start = time.perf_counter()
                    b = json.loads(subprocess.run([sys.executable, baseline, path, "--layer", layer, "--eps", str(eps), "--quiet"],
                                                  check=True, capture_output=True, text=True).stdout)
                    row["baseline_words"] = b["results"][0]["words"]
                    row["baseline_seconds"] = time.perf_counter() - start
                rows.append(row)
                print(f"{row['layer']:28s} eps {eps:4g}: {words:4d} words, minimum {minimum}, "
                      f"ratio {row['words_over_minimum']:.3f}, IoU {row['iou']:.3f}, {seconds:.2f} s"
                      + (f"; baseline {row['baseline_words']} words in {row['baseline_seconds']:.2f} s" if baseline else ""),
                      flush=True)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1)


if __name__ == "__main__":
    main()
