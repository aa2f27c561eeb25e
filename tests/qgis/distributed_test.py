"""urbandict.distributed on a real Dask LocalCluster of 2 worker processes, on a real diverse city.

    distributed_test.py  (URBANDICT_LIBRARY, URBANDICT_PYTHON, URBANDICT_SAMPLE_DATA, URBANDICT_SCRATCH)

1. The distributed build writes the same layers, table by table, as the build in partitions on
   one machine (urbandict.run with partition_size).
2. A worker killed while it runs a partition's task is survived: the task runs again on a
   worker the nanny restarts, and the output is still the same.
"""

import hashlib
import json
import os
import signal
import sqlite3
import subprocess
import sys
import tempfile
import threading
import time
import unittest

import jsonschema

sys.path.insert(0, os.environ["URBANDICT_PYTHON"])
import urbandict  # noqa: E402
from urbandict import distributed  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
with open(os.path.join(HERE, "..", "..", "schemas", "v1", "report.schema.json")) as f:
    REPORT_SCHEMA = json.load(f)
TILER = os.path.join(HERE, "..", "..", "scripts", "make_tiled_city.py")
# What a result holds of its own path (the request in the run table, the project's layer
# sources): every other table must be the same bytes.
OWN_PATH_TABLES = {"run", "qgis_projects"}


def table_digests(path):
    out = {}
    with sqlite3.connect(path) as db:
        for (name,) in db.execute("SELECT name FROM sqlite_master WHERE type = 'table' ORDER BY name"):
            h = hashlib.sha256()
            for row in db.execute('SELECT * FROM "%s"' % name):
                h.update(repr(row).encode())
            out[name] = h.hexdigest()
    return out


class Distributed(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        os.makedirs(os.environ["URBANDICT_SCRATCH"], exist_ok=True)
        cls.dir = tempfile.mkdtemp(prefix="distributed-", dir=os.environ["URBANDICT_SCRATCH"])
        cls.city = os.path.join(cls.dir, "city.gpkg")
        subprocess.run([sys.executable, TILER, os.path.join(os.environ["URBANDICT_SAMPLE_DATA"], "bubenec.gpkg"),
                        "--layer", "plots", "--parcels", "1600", "--distort", "0.15", "--seed", "5", "-o", cls.city],
                       check=True, stdout=subprocess.DEVNULL)

    def parameters(self, output, size):
        return {"parcels": self.city, "parcels_layer": "plots", "eps": 1.0, "partition_size": size,
                "output": os.path.join(self.dir, output), "overwrite": True}

    def test_same_layers_as_the_build_in_partitions_on_one_machine(self):
        local = urbandict.run("build", self.parameters("local.gpkg", 400))
        remote = distributed.build(self.parameters("dask.gpkg", 400), workers=2)
        self.assertGreater(remote["partitions"]["count"], 2)
        jsonschema.validate(remote, REPORT_SCHEMA)
        jsonschema.validate(distributed.run_step(self.parameters("unused.gpkg", 400), "plan"), REPORT_SCHEMA)
        one = dict(self.parameters("unused.gpkg", 400), work_dir=self.dir)
        partition = distributed.run_step(one, "partition", 1)
        jsonschema.validate(partition, REPORT_SCHEMA)
        self.assertEqual(partition["partition"]["index"], 1)
        self.assertTrue(os.path.exists(partition["partition"]["file"]))
        self.assertEqual(remote["dictionary"]["words"], local["dictionary"]["words"])
        a, b = table_digests(os.path.join(self.dir, "local.gpkg")), table_digests(os.path.join(self.dir, "dask.gpkg"))
        self.assertEqual(sorted(a), sorted(b))
        for table in sorted(set(a) - OWN_PATH_TABLES):
            self.assertEqual(a[table], b[table], table)
        # No partition file is left beside the output.
        self.assertFalse([f for f in os.listdir(self.dir) if f.startswith(".urbandict-partitions-")])

    def test_a_worker_killed_mid_run_is_survived(self):
        from dask.distributed import Client, LocalCluster

        local = urbandict.run("build", self.parameters("local_small.gpkg", 100))
        cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(cluster)
        try:
            done = {}

            def run():
                try:
                    done["report"] = distributed.build(self.parameters("killed.gpkg", 100), client=client)
                except BaseException as e:  # surfaced by the assertions below
                    done["error"] = e

            thread = threading.Thread(target=run)
            thread.start()
            killed = None
            deadline = time.time() + 120
            while killed is None and thread.is_alive() and time.time() < deadline:
                for worker, keys in client.processing().items():
                    if any(str(k).startswith("urbandict-partition-") for k in keys):
                        pid = client.run(os.getpid, workers=[worker])[worker]
                        os.kill(pid, signal.SIGKILL)
                        killed = (worker, list(keys))
                        break
                time.sleep(0.05)
            thread.join(600)
            self.assertIsNotNone(killed, "no partition task was seen running")
            self.assertNotIn("error", done)
            self.assertEqual(done["report"]["dictionary"]["words"], local["dictionary"]["words"])
        finally:
            client.close()
            cluster.close()
        a, b = table_digests(os.path.join(self.dir, "local_small.gpkg")), table_digests(os.path.join(self.dir, "killed.gpkg"))
        for table in sorted(set(a) - OWN_PATH_TABLES):
            self.assertEqual(a[table], b[table], table)


if __name__ == "__main__":
    unittest.main()
