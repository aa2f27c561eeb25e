"""urbandict.distributed: a build in partitions on Dask distributed.

    python3 -m urbandict.distributed build --scheduler tcp://HOST:8786 --work-dir /shared/work \\
        --parcels /shared/city.gpkg --eps 1 --partition-size 200000 -o /shared/city_dictionary.gpkg

The options are those of ``urbandict build`` (the engine's schema), with:

--scheduler ADDRESS  the Dask scheduler to submit to; omitted, a LocalCluster is started on this
                     machine (--workers processes, one thread each).
--workers N          the LocalCluster's worker processes (default 2).
--work-dir DIR       the folder of the partitions' files; every worker must reach it (shared
                     storage). Omitted with a LocalCluster: a folder beside the output, removed
                     after.

It plans the partitions on the client (the parcels' centroids), submits one task per partition
(``build`` with partition_step "partition": each worker reads the inputs by path and writes
its partition's file into the work directory), then one merge task (partition_step "merge"),
which reads the files and publishes the output atomically, as ``build`` does. What travels
between the machines is files and JSON reports, never engine objects. A task whose worker dies
is run again elsewhere (Dask's own retry); a partition's file is replaced whole, so the result is
the same bytes as a build in partitions on one machine, whatever the workers and their order.
"""

import argparse
import json
import os
import shutil
import sys
import tempfile

import urbandict

__all__ = ["build", "main", "run_step"]


def run_step(parameters, step, index=None):
    """One step of the build, run where the task runs; returns the engine's report (a dict)."""
    request = dict(parameters)
    request["partition_step"] = step
    if index is not None:
        request["partition_index"] = index
    return urbandict.run("build", request)


def _partition_count(parameters):
    return run_step(parameters, "plan")["partitions"]["count"]


def build(parameters, client=None, scheduler=None, workers=2, retries=2):
    """Builds in partitions on Dask and returns the merge's report.

    ``parameters`` are build's (a dict, as urbandict.run takes them), with ``partition_size``
    and, past one machine, ``work_dir``. ``client`` is a dask.distributed Client to use;
    else one for ``scheduler``, or for a LocalCluster of ``workers`` processes.
    """
    from dask.distributed import Client, LocalCluster

    parameters = dict(parameters)
    if "partition_size" not in parameters:
        raise urbandict.Error("a distributed build needs partition_size", urbandict.BAD_REQUEST)
    own_cluster = None
    own_client = None
    scratch = None
    try:
        if client is None:
            if scheduler:
                own_client = Client(scheduler)
            else:
                own_cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                           dashboard_address=None)
                own_client = Client(own_cluster)
            client = own_client
        if "work_dir" not in parameters:
            if scheduler:
                raise urbandict.Error("a build on a scheduler needs work_dir, a folder every worker reaches",
                                      urbandict.BAD_REQUEST)
            out_dir = os.path.dirname(os.path.abspath(parameters["output"]))
            scratch = tempfile.mkdtemp(prefix=".urbandict-partitions-", dir=out_dir)
            parameters["work_dir"] = scratch
        os.makedirs(parameters["work_dir"], exist_ok=True)
        count = _partition_count(parameters)
        # pure=False: a task is run for what it writes, not for a value Dask may reuse.
        tasks = [client.submit(run_step, parameters, "partition", i, key="urbandict-partition-%d" % i,
                               retries=retries, pure=False) for i in range(count)]
        client.gather(tasks)
        merge = client.submit(run_step, parameters, "merge", key="urbandict-merge", retries=retries, pure=False)
        return merge.result()
    finally:
        if own_client is not None:
            own_client.close()
        if own_cluster is not None:
            own_cluster.close()
        if scratch is not None:
            shutil.rmtree(scratch, ignore_errors=True)


def _parser(build_schema):
    parser = argparse.ArgumentParser(prog="python3 -m urbandict.distributed",
                                     description="A build in partitions on Dask distributed.")
    commands = parser.add_subparsers(dest="command", required=True)
    p = commands.add_parser("build", help="build a dictionary in partitions")
    p.add_argument("--scheduler", help="Dask scheduler address (tcp://HOST:8786); omitted, a LocalCluster")
    p.add_argument("--workers", type=int, default=2, help="the LocalCluster's worker processes")
    p.add_argument("--json", action="store_true", help="print the merge's JSON report")
    types = {"number": float, "integer": int, "string": str}
    for spec in build_schema["parameters"]:
        if spec["id"] in ("partition_step", "partition_index"):
            continue  # the steps are this module's to run
        names = [spec["cli"]] + ([spec["cli_short"]] if "cli_short" in spec else [])
        if spec.get("type") == "boolean":
            p.add_argument(*names, dest=spec["id"], action="store_true", help=spec.get("description"))
        else:
            p.add_argument(*names, dest=spec["id"], type=types.get(spec.get("type"), str), help=spec.get("description"))
    return parser


def main(argv=None):
    build_schema = next(a for a in urbandict.algorithms() if a["id"] == "build")
    args = _parser(build_schema).parse_args(argv)
    ids = {spec["id"] for spec in build_schema["parameters"]}
    parameters = {k: v for k, v in vars(args).items() if k in ids and v is not None and v is not False}
    try:
        report = build(parameters, scheduler=args.scheduler, workers=args.workers)
    except urbandict.Error as e:
        print("urbandict.distributed: error: %s" % e.message, file=sys.stderr)
        return 1
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        d = report["dictionary"]
        print("output     %s: %d words for %d structures in %d partitions, every one within eps %g m"
              % (report["output"]["path"], d["words"], d["structures"], report["partitions"]["count"], d["eps"]))
    return 0


if __name__ == "__main__":
    # Run as a script (python3 -m), this file is __main__: the tasks must name the module by
    # its importable name, or the workers could not find them.
    from urbandict import distributed as _self
    sys.exit(_self.main())
