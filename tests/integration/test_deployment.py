"""The reference deployment (deploy/deployment.py): PostgreSQL, two replicas
and nginx in front, on loopback ports. Resources created through nginx or
through one replica are read through the other; nginx spreads requests over
both (each /metrics names its replica); a replay streams through nginx; a
body past the replicas' --max-body gets their 413 problem document (from
nginx, which holds the same limit); both replicas exit 0.

A sweep of 300 runs through nginx, with one replica killed (SIGKILL) midway,
completes: every run recorded once, the aggregate equal to that of the same
sweep computed again by the replica left.

Usage: test_deployment.py path/to/formation-server."""
import asyncio
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import unittest


HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(HERE, "..", "..", "deploy"))
import deployment  # noqa: E402
from test_server import call  # noqa: E402
from test_shared_database import replay, replay_url, scenario  # noqa: E402

SERVER = None  # path to the binary, from argv


class Deployment(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.state = tempfile.mkdtemp(prefix="formation-deployment-")
        cls.deployment = deployment.start(cls.state, replicas=2, server=SERVER)
        cls.front = cls.deployment["url"]
        cls.replicas = ["http://127.0.0.1:%d" % r["port"] for r in cls.deployment["replicas"]]

    @classmethod
    def tearDownClass(cls):
        codes = deployment.stop(cls.state)
        shutil.rmtree(cls.state, ignore_errors=True)
        assert codes == {"replica-1": 0, "replica-2": 0}, codes

    def test_resources_go_through_any_replica(self):
        status, _, transform = call(self.front, "POST", "/api/v1/transforms",
                                    {"kind": "paper_hexagon"})
        self.assertEqual(status, 201, transform)
        for replica in self.replicas:
            status, _, read = call(replica, "GET", "/api/v1/transforms/" + transform["id"])
            self.assertEqual((status, read), (200, transform), replica)
        status, _, stabilizer = call(self.replicas[0], "POST", "/api/v1/stabilizers",
                                     {"transform_id": transform["id"]})
        self.assertEqual(status, 201, stabilizer)
        status, _, run = call(self.replicas[1], "POST", "/api/v1/simulations",
                              scenario(stabilizer["id"]))
        self.assertEqual((status, run.get("status")), (201, "completed"), run)
        status, _, trajectory = call(self.replicas[0], "GET",
                                     "/api/v1/simulations/%s/trajectory" % run["id"])
        self.assertEqual(status, 200)

        ws_front = self.front.replace("http://", "ws://")
        frames, code = asyncio.run(replay(replay_url(ws_front, run["id"])))
        self.assertEqual(code, 1000)
        self.assertEqual([f["t"] for f in frames], trajectory["t"])

        status, _, _ = call(self.front, "DELETE", "/api/v1/simulations/" + run["id"])
        self.assertEqual(status, 204)
        for replica in self.replicas:
            status, _, _ = call(replica, "GET", "/api/v1/simulations/" + run["id"])
            self.assertEqual(status, 404, replica)

    def test_nginx_spreads_requests_over_both_replicas(self):
        for replica, name in zip(self.replicas, ("replica-1", "replica-2")):
            status, _, text = call(replica, "GET", "/metrics")
            self.assertEqual(status, 200)
            self.assertIn('formation_simulations_running{replica="%s"}' % name, text)
        seen = set()
        for _ in range(20):
            status, _, text = call(self.front, "GET", "/metrics")
            self.assertEqual(status, 200)
            for name in ("replica-1", "replica-2"):
                if 'formation_simulations_running{replica="%s"}' % name in text:
                    seen.add(name)
        self.assertEqual(seen, {"replica-1", "replica-2"})

    def test_an_overlong_body_gets_the_413_problem(self):
        body = json.dumps({"kind": "jacobi", "n": 6, "pad": "x" * (9 << 20)}).encode()
        status, headers, problem = call(self.front, "POST", "/api/v1/transforms", raw=body)
        self.assertEqual(status, 413)
        self.assertEqual(headers.get("Content-Type"), "application/problem+json")
        self.assertEqual(problem["type"], "urn:formation:problem:body-too-large")

    def test_readiness_through_nginx(self):
        status, _, ready = call(self.front, "GET", "/readyz")
        self.assertEqual((status, ready), (200, {"status": "ready"}))


def sweep_body(stabilizer_id, count=300):
    """count runs of the paper's hexagon from random initial positions."""
    simulation = scenario(stabilizer_id)
    simulation["initial"] = {"random": {"radius": 5}}
    simulation["duration"], simulation["sample_interval"] = 200, 1
    return {"simulation": simulation, "count": count, "seed": 5}


def psql(url, sql):
    """The rows of a query, as lists of texts."""
    out = subprocess.run(["psql", "-At", "-F", "\t", "-v", "ON_ERROR_STOP=1", url, "-c", sql],
                         check=True, capture_output=True, text=True).stdout
    return [line.split("\t") for line in out.splitlines() if line]


class SweepWithAReplicaKilled(unittest.TestCase):
    def setUp(self):
        self.state = tempfile.mkdtemp(prefix="formation-sweep-deployment-")
        self.deployment = deployment.start(self.state, replicas=2, server=SERVER,
                                           extra_flags=("--lease-seconds", "1"))
        self.front = self.deployment["url"]

    def tearDown(self):
        codes = deployment.stop(self.state)
        shutil.rmtree(self.state, ignore_errors=True)
        self.assertEqual(codes, {"replica-1": -signal.SIGKILL, "replica-2": 0})

    def sweep(self, body):
        """Posts the sweep through nginx: its Location."""
        status, headers, started = call(self.front, "POST", "/api/v1/sweeps", body)
        self.assertEqual(status, 202, started)
        return headers["Location"]

    def wait(self, location, done, seconds=120):
        deadline = time.monotonic() + seconds
        while True:
            status, _, sweep = call(self.front, "GET", location)
            self.assertEqual(status, 200, sweep)
            if done(sweep) or time.monotonic() > deadline:
                return sweep
            time.sleep(0.02)

    def test_the_sweep_completes_each_run_once(self):
        status, _, stabilizer = call(self.front, "POST", "/api/v1/stabilizers",
                                     {"transform": {"kind": "paper_hexagon"}})
        self.assertEqual(status, 201, stabilizer)
        body = sweep_body(stabilizer["id"])
        location = self.sweep(body)
        seen = self.wait(location, lambda s: s["counts"]["done"] >= 50)
        self.assertLess(seen["counts"]["done"], 250, "the sweep went too fast to kill midway")
        victim = self.deployment["replicas"][0]
        os.kill(victim["pid"], signal.SIGKILL)
        sweep = self.wait(location, lambda s: s["status"] != "running")
        self.assertEqual(sweep["status"], "completed", sweep["counts"])
        self.assertEqual(sweep["counts"], {"queued": 0, "running": 0, "done": 300,
                                           "cancelled": 0})
        status, _, runs = call(self.front, "GET", location + "/runs?limit=500")
        self.assertEqual(status, 200)
        self.assertEqual([r["index"] for r in runs["items"]], list(range(300)))
        sweep_id = location.rsplit("/", 1)[1]
        owners = dict(psql(self.deployment["database"],
                           "SELECT owner, count(*) FROM sweep_runs WHERE sweep_id = '%s' "
                           "GROUP BY owner" % sweep_id))
        self.assertIn("replica-1", owners, "the killed replica had recorded runs")
        self.assertIn("replica-2", owners)
        retried = psql(self.deployment["database"],
                       "SELECT count(*) FROM sweep_runs WHERE sweep_id = '%s' AND attempt > 1"
                       % sweep_id)[0][0]
        print("runs recorded by replica: %s; claimed again after the kill: %s"
              % (owners, retried), file=sys.stderr)

        again = self.wait(self.sweep(body), lambda s: s["status"] != "running")
        self.assertEqual(again["counts"]["done"], 300)
        self.assertEqual(again["aggregate"], sweep["aggregate"])


if __name__ == "__main__":
    SERVER = sys.argv.pop(1)
    unittest.main()
