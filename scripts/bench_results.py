#!/usr/bin/python3
"""The raw runs of the benchmark scripts, one JSON file per commit.

bench/results/<commit>.json (<commit>-dirty.json when the working tree had uncommitted changes
to tracked files, so a figure is never filed under code it was not measured on) holds
{"commit": FULL_HASH, "dirty": BOOL, "runs": [RUN, ...]}; each run is appended, never
rewritten, and carries the script, the arguments, the UTC date, the machine and the load
average beside its rows. scripts/bench_e2e.sh --results and scripts/bench_quality.py --results
write through this module; bench_e2e.sh calls it as

  scripts/bench_results.py e2e ROWS_FILE [ARG...]

with ROWS_FILE holding one line "parcels step seconds peak_kb" a step, and the script's ARGs.
The folder is URBANDICT_BENCH_RESULTS (default bench/results of the repository).
Standard-library Python only.
"""
import datetime
import json
import os
import platform
import subprocess
import sys

HERE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _git(*args):
    return subprocess.run(["git", "-C", HERE, *args], capture_output=True, text=True).stdout.strip()


def machine():
    cpu = "unknown CPU"
    mem_kb = 0
    try:
        with open("/proc/cpuinfo") as fh:
            cpu = next((line.split(":", 1)[1].strip() for line in fh if line.startswith("model name")), cpu)
        with open("/proc/meminfo") as fh:
            mem_kb = next((int(line.split()[1]) for line in fh if line.startswith("MemTotal")), 0)
    except OSError:
        pass
    return {"cores": os.cpu_count(), "cpu": cpu, "ram_gib": round(mem_kb / 1048576), "system": platform.platform()}


def load_average():
    try:
        return list(os.getloadavg())
    except OSError:
        return None


def append(script, args, rows, extra=None):
    """Appends one run to bench/results/<commit>.json; returns the file's path."""
    commit = _git("rev-parse", "HEAD") or "unknown"
    dirty = bool(_git("status", "--porcelain", "--untracked-files=no"))
    folder = os.environ.get("URBANDICT_BENCH_RESULTS", os.path.join(HERE, "bench", "results"))
    os.makedirs(folder, exist_ok=True)
    path = os.path.join(folder, commit[:12] + ("-dirty" if dirty else "") + ".json")
    data = {"commit": commit, "dirty": dirty, "runs": []}
    if os.path.exists(path):
        with open(path) as fh:
            data = json.load(fh)
    run = {"script": script, "args": list(args), "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
           "machine": machine(), "load_average": load_average()}
    run.update(extra or {})
    run["rows"] = rows
    data["runs"].append(run)
    partial = path + ".partial"
    with open(partial, "w") as fh:
        json.dump(data, fh, indent=1, ensure_ascii=False)
        fh.write("\n")
    os.replace(partial, path)
    return path


def main(argv):
    if len(argv) < 3 or argv[1] != "e2e":
        sys.exit(__doc__)
    rows = []
    with open(argv[2]) as fh:
        for line in fh:
            if not line.strip():
                continue
            parcels, step, seconds, kb = line.split()
            rows.append({"parcels": int(parcels), "step": step, "seconds": float(seconds), "peak_rss_kb": int(kb)})
    extra = {key: os.environ[var] for key, var in (("cli", "URBANDICT_CLI"), ("binaries", "URBANDICT_BENCH_BINARIES"),
                                                   ("layers", "URBANDICT_BENCH_LAYERS"), ("eps", "URBANDICT_BENCH_EPS")) if var in os.environ}
    print(append("scripts/bench_e2e.sh", argv[3:], rows, extra))


if __name__ == "__main__":
    main(sys.argv)
