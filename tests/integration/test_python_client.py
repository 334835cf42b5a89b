#!/usr/bin/python3
"""Integration tests of the Python client and the `formation` command
(clients/python) against the real formation-server: REST methods, the
202-and-poll path, streams and replays, and the CLI as a subprocess.
Expected values are computed here from the answers' own raw data (matrices,
positions, trajectories), never taken from the code under test.
Run: /usr/bin/python3 test_python_client.py PATH/TO/formation-server"""
import json
import math
import os
import socket
import subprocess
import sys
import tempfile
import time
import unittest
import urllib.request
import xml.etree.ElementTree as ET

HERE = os.path.dirname(os.path.abspath(__file__))
CLIENT_DIR = os.path.normpath(os.path.join(HERE, "..", "..", "clients", "python"))
sys.path.insert(0, HERE)
sys.path.insert(0, CLIENT_DIR)

from server_process import Server  # noqa: E402
from formation_client import Client, FormationError, to_complex, to_complexes  # noqa: E402

SERVER = None  # path to the binary, from argv


# -- independent checks -----------------------------------------------------
def matrix(rows):
    return [[to_complex(x) for x in row] for row in rows]


def matmul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(len(b))) for j in range(len(b[0]))]
            for i in range(len(a))]


def det(m):
    """Determinant by Gaussian elimination with partial pivoting."""
    a = [row[:] for row in m]
    n, result = len(a), 1
    for c in range(n):
        p = max(range(c, n), key=lambda r: abs(a[r][c]))
        if a[p][c] == 0:
            return 0
        if p != c:
            a[c], a[p] = a[p], a[c]
            result = -result
        result *= a[c][c]
        for r in range(c + 1, n):
            f = a[r][c] / a[c][c]
            for k in range(c, n):
                a[r][k] -= f * a[c][k]
    return result


def distances(points):
    """For each point, the sorted distances to the others."""
    zs = to_complexes(points)
    return [sorted(abs(z - w) for j, w in enumerate(zs) if j != i) for i, z in enumerate(zs)]


def min_pairwise(points):
    return min(d[0] for d in distances(points))


def same_multiset(a, b, tol):
    rest = list(b)
    for x in a:
        match = min(rest, key=lambda y: abs(x - y))
        if abs(x - match) > tol:
            return False
        rest.remove(match)
    return not rest


def free_port():
    """A port nothing listens on (bound, then released)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def metric(base, name):
    with urllib.request.urlopen(base + "/metrics", timeout=10) as r:
        for line in r.read().decode().splitlines():
            if line.startswith(name + " "):
                return float(line.split()[1])
    raise KeyError(name)


def hexagon_run(duration=20.0, sample_interval=0.5):
    """The paper's hexagon (side 2) from a line of agents, avoidance on."""
    return {"transform": {"kind": "paper_hexagon"},
            "formation": {"shape": {"kind": "paper_hexagon", "side": 2}},
            "avoidance": {"detection_radius": 1, "avoidance_radius": 0.4},
            "initial": {"positions": [[1.5 * i - 3.75, -4.0] for i in range(6)]},
            "duration": duration, "sample_interval": sample_interval}


# a run of about a second (single core): the 202 path sees it running
LONG_RUN = hexagon_run(duration=6000, sample_interval=1)


class Servers:
    """One server answering synchronously, one that answers every run 202."""
    sync = None
    background = None

    @classmethod
    def start(cls):
        cls.sync = Server(SERVER)
        cls.background = Server(SERVER, "--sync-budget-ms", "0")

    @classmethod
    def stop(cls):
        for server in (cls.sync, cls.background):
            if server is not None:
                code, log = server.stop()
                assert code == 0, log


def setUpModule():
    Servers.start()


def tearDownModule():
    Servers.stop()


# -- REST ---------------------------------------------------------------------
class RestTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.client = Client(Servers.sync.base, timeout=30)

    def test_health(self):
        self.assertEqual(self.client.health(), {"status": "ok"})

    def test_transform_is_jacobi_coordinates_and_is_stored(self):
        masses = [1, 2, 3, 4]
        t = self.client.create_transform({"kind": "jacobi", "n": 4, "masses": masses})
        self.assertTrue(t["id"].startswith("tr_"), t)
        phi, inverse = matrix(t["matrix"]), matrix(t["inverse"])
        self.assertEqual((t["n"], len(phi)), (4, 4))
        # relative coordinates: every row but the last sums to zero; the last
        # is the centre of mass, m_i / sum(m)
        for row in phi[:-1]:
            self.assertAlmostEqual(abs(sum(row)), 0.0, places=12)
        for got, m in zip(phi[-1], masses):
            self.assertAlmostEqual(got, m / sum(masses), places=12)
        product = matmul(phi, inverse)
        for i in range(4):
            for j in range(4):
                self.assertAlmostEqual(abs(product[i][j] - (i == j)), 0.0, places=10)
        self.assertEqual(self.client.transform(t["id"]), t)

    def test_stabilizer_eigenvalues_and_verify_agree(self):
        t = self.client.create_transform({"kind": "jacobi", "n": 5})
        s = self.client.stabilize({"transform_id": t["id"], "rate": 1})
        self.assertTrue(s["stable"], s)
        d = to_complexes(s["d"])
        sigma = s["pairing"]  # coordinate k driven by agent sigma[k]: row k of P inv(Phi)
        inverse = matrix(t["inverse"])
        m = [[d[k] * x for x in inverse[sigma[k]]] for k in range(5)]  # D P inv(Phi)
        eig = to_complexes(s["eigenvalues"])
        self.assertEqual(len(eig), 5)
        self.assertTrue(all(e.real > 0 for e in eig), eig)
        self.assertAlmostEqual(min(e.real for e in eig), 1.0, places=6)  # rate 1
        # they are the eigenvalues of D P inv(Phi): trace, determinant, and
        # det(M - lambda I) = 0 for each
        self.assertAlmostEqual(abs(sum(eig) - sum(m[i][i] for i in range(5))), 0.0, places=8)
        self.assertLess(abs(math.prod(eig) - det(m)), 1e-8 * max(1.0, abs(det(m))))
        scale = max(abs(x) for row in m for x in row)
        for e in eig:
            shifted = [[m[i][j] - (e if i == j else 0) for j in range(5)] for i in range(5)]
            self.assertLess(abs(det(shifted)), 1e-8 * max(1.0, scale) ** 5, e)
        # the closed loop: the same spectrum, negated
        closed = to_complexes(s["closed_loop_eigenvalues"])
        self.assertTrue(all(c.real < 0 for c in closed), closed)
        self.assertTrue(same_multiset([-c for c in closed], eig, 1e-8))
        v = self.client.verify({"transform_id": t["id"], "d": s["d"], "pairing": sigma})
        self.assertTrue(v["stable"], v)
        self.assertTrue(same_multiset(to_complexes(v["eigenvalues"]), eig, 1e-8))
        # -D: the trace turns negative, so some eigenvalue has Re < 0
        negated = self.client.verify({"transform_id": t["id"], "pairing": sigma,
                                      "d": [[-x.real, -x.imag] for x in d]})
        self.assertFalse(negated["stable"], negated)
        self.assertLess(min(e.real for e in to_complexes(negated["eigenvalues"])), 0)

    def test_no_stabilizer_is_a_problem_flagged_as_such(self):
        with self.assertRaises(FormationError) as caught:
            self.client.stabilize({"transform": {"kind": "matrix", "matrix": [[0, 1], [1, 0]]},
                                   "pairing": "given"})
        e = caught.exception
        self.assertEqual(e.status, 422)
        self.assertEqual(e.type, "urn:formation:problem:proved-impossible")
        self.assertTrue(e.no_stabilizer)
        self.assertIn("trace", e.detail)
        self.assertEqual(e.problem["status"], 422)

    def test_formation_is_a_regular_polygon_at_its_centroid(self):
        f = self.client.create_formation({"shape": {"kind": "regular_polygon", "n": 5, "side": 2},
                                          "centroid": {"x": 3, "y": -1}})
        points = f["positions_at_0"]
        self.assertEqual((f["n"], len(points)), (5, 5))
        for others in distances(points):  # two neighbours at the side length
            self.assertAlmostEqual(others[0], 2.0, places=9)
            self.assertAlmostEqual(others[1], 2.0, places=9)
            self.assertGreater(others[2], 2.5)
        centre = sum(to_complexes(points)) / 5
        self.assertAlmostEqual(abs(centre - complex(3, -1)), 0.0, places=9)

    def test_simulate_synchronously_then_document_and_trajectory(self):
        seen = []
        run = self.client.simulate(hexagon_run(), progress=seen.append)
        self.assertEqual(seen, [])  # answered 201: nothing to poll
        self.assertEqual(run["status"], "completed", run)
        self.assertEqual(self.client.simulation(run["id"]), run)
        traj = self.client.trajectory(run["id"])
        self.assertEqual(len(traj["t"]), 41)  # 0, 0.5, ..., 20
        self.assertEqual(run["samples"], 41)
        for a, b in zip(traj["t"], traj["t"][1:]):
            self.assertAlmostEqual(b - a, 0.5)
        summary = run["summary"]
        self.assertEqual(traj["error"][-1], summary["final_error"])
        self.assertLess(summary["final_error"], 1e-4)
        # the summary's minimum is over the whole run, so no sample is closer
        sampled = min(min_pairwise(z) for z in traj["z"])
        self.assertGreaterEqual(sampled, summary["min_distance"] - 1e-9)
        self.assertGreater(summary["min_distance"], 0.4)  # the avoidance radius
        self.assertEqual(summary["collisions"], 0)
        # the agents end on a hexagon of side 2
        for others in distances(traj["z"][-1]):
            self.assertAlmostEqual(others[0], 2.0, places=3)
            self.assertAlmostEqual(others[1], 2.0, places=3)

    def test_bad_body_is_422_with_a_field_pointer(self):
        with self.assertRaises(FormationError) as caught:
            self.client.create_transform({"kind": "jacobi", "n": 3, "masses": [1, -1, 1]})
        e = caught.exception
        self.assertEqual(e.status, 422)
        self.assertEqual([f["pointer"] for f in e.fields], ["/masses/1"])
        self.assertFalse(e.no_stabilizer)
        self.assertIn("/masses/1", str(e))

    def test_missing_ids_are_404(self):
        for call in (self.client.transform, self.client.simulation, self.client.trajectory,
                     self.client.cancel):
            with self.subTest(call=call.__name__):
                with self.assertRaises(FormationError) as caught:
                    call("si_nope")
                self.assertEqual(caught.exception.status, 404)
                self.assertEqual(caught.exception.type, "urn:formation:problem:not-found")

    def test_an_id_cannot_walk_to_another_route(self):
        with self.assertRaises(FormationError) as caught:
            self.client.transform("../simulations")
        self.assertEqual(caught.exception.status, 404)

    def test_unreachable_server_has_no_status(self):
        dead = Client("http://127.0.0.1:%d" % free_port(), timeout=5)
        for call in (dead.health, lambda: dead.simulate(hexagon_run()),
                     lambda: dead.stream(hexagon_run())):
            with self.assertRaises(FormationError) as caught:
                call()
            self.assertIsNone(caught.exception.status)
            self.assertEqual(caught.exception.problem, {})
            self.assertEqual(caught.exception.fields, [])

    def test_plot_svg_is_an_svg_document(self):
        run = self.client.simulate(hexagon_run(duration=5, sample_interval=0.5))
        svg = self.client.plot_svg(run["id"])
        root = ET.fromstring(svg)
        self.assertEqual(root.tag, "{http://www.w3.org/2000/svg}svg")
        title = root.find("{http://www.w3.org/2000/svg}title")
        self.assertIn(run["id"], title.text)  # the plot of this run
        self.assertGreater(len(list(root.iter())), 6)  # something is drawn
        with self.assertRaises(FormationError) as caught:
            self.client.plot_svg("si_nope")
        self.assertEqual(caught.exception.status, 404)

    def test_gain_and_transient_views_of_a_stabilizer(self):
        t = self.client.create_transform({"kind": "jacobi", "n": 4})
        s = self.client.stabilize({"transform_id": t["id"], "rate": 1})
        self.assertEqual(self.client.stabilizer(s["id"]), s)
        g = self.client.gain(s["id"])
        inverse, d, sigma = matrix(t["inverse"]), to_complexes(s["d"]), s["pairing"]
        k_z = matrix(g["gain_z"])
        # column sigma[k] of K_z = inv(Phi) D P is d_k times column k of inv(Phi)
        worst = max(abs(k_z[i][sigma[k]] - inverse[i][k] * d[k]) for i in range(4) for k in range(4))
        self.assertLess(worst, 1e-12)
        curve = self.client.transient(s["id"], horizon=2, points=5)
        self.assertEqual(curve["times"], [0.0, 0.5, 1.0, 1.5, 2.0])
        self.assertEqual(curve["norms"][0], 1.0)
        self.assertLessEqual(max(curve["norms"]), s["quality"]["transient_peak"]["upper"])
        other = self.client.stabilize({"transform_id": t["id"], "rate": 1, "pairing": "given"})
        svg = self.client.transient_svg(s["id"], compare=[other["id"]], points=50)
        root = ET.fromstring(svg)
        lines = [e for e in root.iter("{http://www.w3.org/2000/svg}polyline")]
        self.assertEqual(len(lines), 2)
        with self.assertRaises(FormationError) as caught:
            self.client.transient(s["id"], points=1)
        self.assertEqual(caught.exception.status, 400)


class BackgroundRunTest(unittest.TestCase):
    """--sync-budget-ms 0: every run answers 202; the client polls."""

    @classmethod
    def setUpClass(cls):
        cls.client = Client(Servers.background.base, timeout=30)

    def test_wait_reports_monotone_progress_then_the_finished_document(self):
        seen = []
        run = self.client.simulate(LONG_RUN, poll_interval=0.02, progress=seen.append)
        self.assertEqual(run["status"], "completed", run)
        self.assertEqual(run["summary"]["stop"], "completed")
        self.assertEqual(run["samples"], 6001)
        self.assertGreaterEqual(len(seen), 3, seen)
        self.assertEqual(seen, sorted(seen))
        self.assertTrue(all(0 <= f <= 1 for f in seen), seen)
        self.assertTrue(any(0 < f < 1 for f in seen), seen)  # seen running
        self.assertEqual(seen[-1], 1.0)
        self.assertEqual(self.client.simulation(run["id"]), run)

    def test_no_wait_then_409_then_cancel_then_delete(self):
        body = dict(LONG_RUN, duration=10 ** 6, sample_interval=10)
        started = self.client.simulate(body, wait=False)
        self.assertEqual(started["status"], "running", started)
        with self.assertRaises(FormationError) as caught:
            self.client.trajectory(started["id"])
        self.assertEqual(caught.exception.status, 409)
        cancelled = self.client.cancel(started["id"])
        self.assertEqual(cancelled["status"], "cancelled")
        self.assertLess(cancelled["progress"], 1.0)
        self.assertEqual(self.client.cancel(started["id"]), {})  # finished: deleted (204)
        with self.assertRaises(FormationError) as caught:
            self.client.simulation(started["id"])
        self.assertEqual(caught.exception.status, 404)


def hexagon_sweep():
    """Four runs: two avoidance radii by two detection radii."""
    return {"simulation": hexagon_run(duration=10, sample_interval=0.5),
            "grid": {"/avoidance/avoidance_radius": [0.3, 0.4],
                     "/avoidance/detection_radius": [1.0, 1.5]}}


class SweepTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.client = Client(Servers.sync.base, timeout=30)

    def test_start_follow_and_fetch_a_sweep(self):
        started = self.client.start_sweep(hexagon_sweep())
        self.assertEqual((started["status"], started["runs"]), ("running", 4), started)
        seen = []
        sweep = self.client.wait_for_sweep(started["id"], poll_interval=0.02,
                                           progress=seen.append)
        self.assertEqual(sweep["status"], "completed", sweep)
        self.assertEqual(seen[-1], 1.0)
        self.assertEqual(seen, sorted(seen))
        self.assertEqual(sweep["aggregate"]["runs"], 4)
        runs = list(self.client.sweep_runs(started["id"], page_size=3))  # two pages
        self.assertEqual([r["index"] for r in runs], [0, 1, 2, 3])
        alone = hexagon_run(duration=10, sample_interval=0.5)
        alone["avoidance"] = {"avoidance_radius": 0.4, "detection_radius": 1.5}
        summary = self.client.simulate(alone)["summary"]
        self.assertEqual(runs[3]["parameters"], {"/avoidance/avoidance_radius": 0.4,
                                                 "/avoidance/detection_radius": 1.5})
        self.assertEqual(runs[3]["min_distance"], summary["min_distance"])
        self.assertEqual(runs[3]["final_error"], summary["final_error"])
        csv = self.client.sweep_runs_csv(started["id"]).splitlines()
        self.assertEqual(len(csv), 5)
        self.assertTrue(csv[0].startswith("index,"), csv[0])
        self.assertEqual(self.client.cancel_sweep(started["id"]), {})  # finished: deleted
        with self.assertRaises(FormationError) as caught:
            self.client.sweep(started["id"])
        self.assertEqual(caught.exception.status, 404)

    def test_a_bad_sweep_raises_with_its_pointer(self):
        with self.assertRaises(FormationError) as caught:
            self.client.start_sweep({"simulation": hexagon_run(), "count": 0})
        self.assertEqual(caught.exception.status, 422)
        self.assertIn("/count", str(caught.exception))


# -- streams ------------------------------------------------------------------
class StreamTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.client = Client(Servers.sync.base, timeout=30)

    def assertIncreasing(self, frames):
        ts = [f["t"] for f in frames]
        self.assertTrue(all(a < b for a, b in zip(ts, ts[1:])), ts)

    def test_live_frames_in_order_then_summary_of_the_stored_run(self):
        with self.client.stream(hexagon_run(duration=3, sample_interval=0.05),
                                fps="max", speed="max") as s:
            frames = list(s)
        self.assertEqual([f["seq"] for f in frames], list(range(61)))
        self.assertIncreasing(frames)
        self.assertAlmostEqual(frames[-1]["t"], 3.0)
        self.assertTrue(all(len(f["z"]) == 6 and f["type"] == "frame" for f in frames))
        self.assertEqual(s.summary["type"], "summary")
        self.assertEqual(s.simulation_id, s.summary["simulation_id"])
        self.assertEqual(s.close_code, 1000)
        doc = self.client.simulation(s.simulation_id)
        self.assertEqual((doc["status"], doc["source"]), ("completed", "stream"))
        self.assertEqual(doc["summary"], s.summary["summary"])
        traj = self.client.trajectory(s.simulation_id)
        self.assertEqual(traj["t"], [f["t"] for f in frames])
        self.assertEqual(traj["z"], [f["z"] for f in frames])

    def test_pause_holds_frames_and_resume_continues_without_a_jump(self):
        with self.client.stream(hexagon_run(duration=4, sample_interval=0.05)) as s:
            frames = [next(s) for _ in range(5)]
            s.pause()
            try:  # frames already on their way
                while True:
                    frames.append(s.receive(timeout=0.3))
            except TimeoutError:
                pass
            with self.assertRaises(TimeoutError):
                s.receive(timeout=1.0)
            s.resume()
            after = s.receive(timeout=2.0)
            self.assertLess(after["t"] - frames[-1]["t"], 0.25)  # re-anchored
            s.stop()
            rest = list(s)
        self.assertIncreasing(frames + [after] + rest)
        self.assertEqual(s.summary["summary"]["stop"], "cancelled")

    def test_set_speed_changes_how_fast_simulated_time_passes(self):
        with self.client.stream(hexagon_run(duration=60, sample_interval=0.05), speed=1) as s:
            def rate(seconds):
                first = next(s)
                begin, last = time.monotonic(), first
                while time.monotonic() - begin < seconds:
                    last = next(s)
                return (last["t"] - first["t"]) / (time.monotonic() - begin)
            slow = rate(0.8)
            s.set_speed(5)
            fast = rate(0.8)
            s.stop()
            list(s)
        self.assertGreater(slow, 0.5)
        self.assertLess(slow, 1.5)
        self.assertGreater(fast / slow, 2.5)
        self.assertEqual(s.summary["summary"]["stop"], "cancelled")

    def test_retarget_converges_to_the_new_shape(self):
        new_shape = {"shape": {"kind": "regular_polygon", "n": 6, "side": 3}}
        with self.client.stream(hexagon_run(duration=24, sample_interval=0.05), speed=12) as s:
            before = []
            for f in s:
                before.append(f)
                if f["t"] >= 12:
                    break
            s.retarget(new_shape)
            after = list(s)
        self.assertLess(before[-1]["error"], 1e-2)  # on the hexagon by then
        self.assertIncreasing(before + after)
        self.assertGreater(after[0]["error"], 1.0)  # the new shape is far
        self.assertAlmostEqual(after[-1]["t"], 24.0)
        for others in distances(after[-1]["z"]):  # a hexagon of side 3 now
            self.assertAlmostEqual(others[0], 3.0, places=2)
            self.assertAlmostEqual(others[1], 3.0, places=2)
        doc = self.client.simulation(s.simulation_id)
        self.assertEqual([seg["formation"] for seg in doc["segments"]][1], new_shape)

    def test_an_error_message_raises_and_the_run_goes_on(self):
        wrong = {"shape": {"kind": "regular_polygon", "n": 5, "side": 1}}
        with self.client.stream(hexagon_run(duration=2, sample_interval=0.05), speed=4) as s:
            next(s)
            s.retarget(wrong)
            with self.assertRaises(FormationError) as caught:
                for _ in s:
                    pass
            rest = list(s)  # iterating again continues the run
        self.assertEqual(caught.exception.status, 422)
        self.assertIn("5 points", caught.exception.detail)
        self.assertTrue(rest)
        self.assertAlmostEqual(rest[-1]["t"], 2.0)
        self.assertEqual(s.summary["summary"]["stop"], "completed")

    def test_an_invalid_start_raises_with_its_pointer_then_ends(self):
        body = {"transform": {"kind": "jacobi", "n": 3}}  # no formation
        with self.client.stream(body) as s:
            with self.assertRaises(FormationError) as caught:
                next(s)
            self.assertEqual(list(s), [])
        self.assertEqual(caught.exception.status, 422)
        self.assertIn("/formation", [f["pointer"] for f in caught.exception.fields])
        self.assertIsNone(s.summary)

    def test_replay_matches_the_stored_trajectory(self):
        run = self.client.simulate(hexagon_run(duration=4, sample_interval=0.1))
        traj = self.client.trajectory(run["id"])
        with self.client.replay(run["id"], fps="max", speed="max") as r:
            frames = list(r)
        self.assertEqual([f["t"] for f in frames], traj["t"])
        self.assertEqual([f["z"] for f in frames], traj["z"])
        self.assertEqual([f["error"] for f in frames], traj["error"])
        self.assertEqual(r.summary["summary"], run["summary"])
        self.assertEqual(r.simulation_id, run["id"])

    def test_desired_positions_on_request(self):
        run = self.client.simulate(hexagon_run(duration=2, sample_interval=0.1))
        with self.client.replay(run["id"], fps="max", speed="max", desired=True) as r:
            frames = list(r)
        with self.client.stream(hexagon_run(duration=1, sample_interval=0.1), fps="max",
                                speed="max", desired=True) as s:
            frames += list(s)
        for f in frames:  # the frame's error is the distance to its desired positions
            gap = sum((a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2 for a, b in zip(f["z"], f["desired"]))
            self.assertAlmostEqual(gap ** 0.5, f["error"], delta=1e-9 * (1 + f["error"]))
        with self.client.replay(run["id"], fps="max", speed="max") as r:
            self.assertNotIn("desired", next(iter(r)))

    def test_replay_of_an_unknown_run_raises_404(self):
        with self.client.replay("si_nope") as r:
            with self.assertRaises(FormationError) as caught:
                list(r)
        self.assertEqual(caught.exception.status, 404)

    def test_a_refused_upgrade_is_a_problem_with_its_status(self):
        with Server(SERVER, "--max-streams", "1") as server:
            client = Client(server.base, timeout=10)
            with client.stream(hexagon_run(duration=600, sample_interval=0.05)) as first:
                next(first)
                with self.assertRaises(FormationError) as caught:
                    client.stream(hexagon_run())
            self.assertEqual(caught.exception.status, 503)

    def test_leaving_early_closes_the_stream_on_the_server(self):
        begin = time.monotonic()
        with self.client.stream(hexagon_run(duration=600, sample_interval=0.05)) as s:
            next(s)
            self.assertGreaterEqual(metric(Servers.sync.base, "formation_websocket_streams_open"), 1)
        self.assertLess(time.monotonic() - begin, 3)  # no close timeout waited
        deadline = time.monotonic() + 2
        while metric(Servers.sync.base, "formation_websocket_streams_open") and time.monotonic() < deadline:
            time.sleep(0.05)
        self.assertEqual(metric(Servers.sync.base, "formation_websocket_streams_open"), 0)
        with self.assertRaises(FormationError):
            s.pause()  # closed


# -- the CLI ------------------------------------------------------------------
class CliTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="formation-cli-")
        cls.run_file = cls.write("run.json", hexagon_run())
        cls.long_file = cls.write("long.json", LONG_RUN)

    @classmethod
    def write(cls, name, body):
        path = os.path.join(cls.tmp, name)
        with open(path, "w") as f:
            f.write(body if isinstance(body, str) else json.dumps(body))
        return path

    def formation(self, *args, server=None, stdin=None, env_server=None):
        env = dict(os.environ, PYTHONPATH=CLIENT_DIR)
        env.pop("FORMATION_SERVER", None)
        if env_server:
            env["FORMATION_SERVER"] = env_server
        argv = [sys.executable, "-m", "formation_client"]
        if server is not False:
            argv += ["--server", server or Servers.sync.base]
        return subprocess.run(argv + list(args), input=stdin, capture_output=True, text=True,
                              env=env, timeout=60)

    def ok(self, *args, **kw):
        p = self.formation(*args, **kw)
        self.assertEqual(p.returncode, 0, p.stderr)
        return p

    def test_transform_json_by_default_in_a_pipe_and_a_table(self):
        t = json.loads(self.ok("transform", "--paper").stdout)
        self.assertEqual((t["kind"], t["n"], len(t["matrix"])), ("paper_hexagon", 6, 6))
        table = self.ok("transform", "--get", t["id"], "--table").stdout
        self.assertIn(t["id"], table)
        self.assertIn("eigenvalues", table)
        self.assertIn("condition number", table)
        self.assertEqual(sum(line.strip().startswith("[") for line in table.splitlines()), 6)
        named = json.loads(self.ok("transform", "-", "--name", "cli", "--json",
                                   stdin='{"kind": "jacobi", "n": 3}').stdout)
        self.assertEqual((named["kind"], named["n"], named["name"]), ("jacobi", 3, "cli"))
        masses = json.loads(self.ok("transform", "--jacobi", "3", "--masses", "1,1,2").stdout)
        self.assertEqual([round(x.real, 12) for x in matrix(masses["matrix"])[-1]],
                         [0.25, 0.25, 0.5])

    def test_stabilize_and_verify(self):
        t = json.loads(self.ok("transform", "--jacobi", "4").stdout)
        s = json.loads(self.ok("stabilize", "--transform", t["id"], "--rate", "2").stdout)
        self.assertTrue(s["stable"])
        self.assertAlmostEqual(min(to_complex(e).real for e in s["eigenvalues"]), 2.0, places=6)
        table = self.ok("stabilize", "--paper", "--table").stdout
        for item in ("stable", "yes", "closed-loop eigenvalues", "D\n"):
            self.assertIn(item, table)
        sigma = ",".join(str(k) for k in s["pairing"])
        v = json.loads(self.ok("verify", "--transform", t["id"], "--d", json.dumps(s["d"]),
                               "--pairing", sigma).stdout)
        self.assertTrue(v["stable"])
        negated = [[-to_complex(x).real, 0] for x in s["d"]]
        table = self.ok("verify", "--transform", t["id"], "--d", json.dumps(negated),
                        "--pairing", sigma, "--table").stdout
        self.assertRegex(table, r"stable\s+no")

    def test_verify_takes_the_pairing_its_d_was_made_for(self):
        bad = self.formation("verify", "--jacobi", "3", "--d", "1,1,1", "--pairing", "matched")
        self.assertEqual(bad.returncode, 2, bad.stderr)
        v = json.loads(self.ok("verify", "--jacobi", "3", "--d", "1,1,1", "--pairing", "2,0,1").stdout)
        self.assertEqual(v["pairing"], [2, 0, 1])

    def test_stabilize_with_a_pairing_and_an_objective_prints_the_report(self):
        s = json.loads(self.ok("stabilize", "--jacobi", "12", "--pairing", "matched",
                               "--objective", "lq", "--effort-weight", "0.5").stdout)
        self.assertEqual(s["objective"], "lq")
        self.assertEqual(sorted(s["pairing"]), list(range(12)))
        self.assertNotEqual(s["pairing"], list(range(12)))
        self.assertEqual(s["quality"]["effort_weight"], 0.5)
        table = self.ok("stabilize", "--jacobi", "6", "--pairing", "5,0,1,2,3,4", "--table").stdout
        for item in ("pairing", "5 0 1 2 3 4", "transient peak", "LQ cost / optimum",
                     "stability radius", "delay margin", "sampling limit"):
            self.assertIn(item, table)
        assigned = json.loads(self.ok("stabilize", "--jacobi", "4", "--objective", "assign",
                                      "--spectrum", "1,2,3,4").stdout)
        self.assertLess(assigned["assignment"]["residual"], 1e-6)
        bad = self.formation("stabilize", "--jacobi", "4", "--pairing", "0,1,x")
        self.assertEqual(bad.returncode, 2, bad.stderr)

    def test_no_stabilizer_exits_4_with_the_reason(self):
        p = self.formation("stabilize", "-", stdin='{"transform": {"kind": "matrix", '
                           '"matrix": [[0, 1], [1, 0]]}, "pairing": "given"}')
        self.assertEqual(p.returncode, 4, p.stderr)
        self.assertIn("No stabilizer exists", p.stderr)
        self.assertIn("trace", p.stderr)
        self.assertEqual(p.stdout, "")

    def test_simulate_table(self):
        table = self.ok("simulate", self.run_file, "--table").stdout
        for item in ("completed", "final error", "min distance", "collisions", "samples"):
            self.assertIn(item, table)
        self.assertRegex(table, r"collisions\s+0\n")

    def test_simulate_reports_progress_on_stderr_while_polling(self):
        p = self.ok("simulate", self.long_file, "--poll-interval", "0.05",
                    server=Servers.background.base)
        run = json.loads(p.stdout)
        self.assertEqual(run["status"], "completed")
        lines = p.stderr.strip().splitlines()
        self.assertGreaterEqual(len(lines), 2, p.stderr)
        self.assertTrue(all(run["id"] in line and "%" in line for line in lines), p.stderr)
        self.assertTrue(lines[-1].endswith("100%"), p.stderr)
        started = json.loads(self.ok("simulate", self.long_file, "--no-wait",
                                     server=Servers.background.base).stdout)
        self.assertEqual(started["status"], "running")
        Client(Servers.background.base).cancel(started["id"])

    def test_sweep_table_csv_get_and_cancel(self):
        sweep_file = self.write("sweep.json", hexagon_sweep())
        csv_file = os.path.join(self.tmp, "runs.csv")
        table = self.ok("sweep", sweep_file, "--table", "--csv", csv_file,
                        "--poll-interval", "0.05").stdout
        for item in ("completed", "4 done", "converged", "min distance", "settling time"):
            self.assertIn(item, table)
        with open(csv_file) as f:
            self.assertEqual(len(f.read().splitlines()), 5)
        started = json.loads(self.ok("sweep", sweep_file, "--no-wait").stdout)
        self.assertEqual((started["status"], started["runs"]), ("running", 4))
        followed = json.loads(self.ok("sweep", "--get", started["id"]).stdout)
        self.assertEqual(followed["status"], "completed")
        self.assertEqual(followed["id"], started["id"])
        deleted = json.loads(self.ok("sweep", "--cancel", started["id"]).stdout)
        self.assertEqual(deleted, {"id": started["id"], "status": "deleted"})
        p = self.formation("sweep", "--get", started["id"])
        self.assertEqual(p.returncode, 1, p.stderr)
        p = self.formation("sweep", sweep_file, "--get", started["id"])
        self.assertEqual(p.returncode, 2, p.stderr)

    def test_stream_summary_frames_and_replay(self):
        p = self.ok("stream", self.run_file, "--speed", "max", "--fps", "max")
        summary = json.loads(p.stdout)
        self.assertEqual(summary["type"], "summary")
        self.assertIn("frames 41", p.stderr)
        lines = self.ok("stream", self.run_file, "--speed", "max", "--fps", "max",
                        "--frames", "--json").stdout.splitlines()
        messages = [json.loads(line) for line in lines]
        self.assertEqual([m["type"] for m in messages], ["frame"] * 41 + ["summary"])
        ts = [m["t"] for m in messages[:-1]]
        self.assertTrue(all(a < b for a, b in zip(ts, ts[1:])))
        table = self.ok("stream", "--replay", summary["simulation_id"], "--speed", "max",
                        "--fps", "max", "--table").stdout
        self.assertIn(summary["simulation_id"], table)
        self.assertIn("final error", table)
        rows = self.ok("stream", "--replay", summary["simulation_id"], "--speed", "max",
                       "--fps", "max", "--frames", "--table").stdout.splitlines()
        self.assertIn("min distance", rows[0])
        ts = [float(row.split()[0]) for row in rows[1:42]]
        self.assertEqual(ts, [0.5 * i for i in range(41)])

    def test_plot_writes_an_svg_file(self):
        run = json.loads(self.ok("simulate", self.run_file).stdout)
        out = os.path.join(self.tmp, "run.svg")
        self.ok("plot", run["id"], "-o", out)
        self.assertEqual(ET.parse(out).getroot().tag, "{http://www.w3.org/2000/svg}svg")

    def test_a_problem_exits_1_with_the_detail_on_stderr(self):
        p = self.formation("transform", "--jacobi", "3", "--masses", "1,-1,1")
        self.assertEqual(p.returncode, 1, p.stderr)
        self.assertIn("masses must be finite and positive", p.stderr)
        self.assertIn("/masses/1", p.stderr)
        p = self.formation("stream", "--replay", "si_nope")
        self.assertEqual(p.returncode, 1, p.stderr)
        self.assertIn("404", p.stderr)

    def test_no_server_exits_3(self):
        dead = "http://127.0.0.1:%d" % free_port()
        p = self.formation("transform", "--paper", server=dead)
        self.assertEqual(p.returncode, 3, p.stderr)
        self.assertIn("cannot reach", p.stderr)
        p = self.formation("stream", self.run_file, server=False, env_server=dead)
        self.assertEqual(p.returncode, 3, p.stderr)

    def test_the_server_comes_from_the_environment(self):
        p = self.formation("transform", "--paper", server=False, env_server=Servers.sync.base)
        self.assertEqual(p.returncode, 0, p.stderr)

    def test_usage_errors_exit_2(self):
        bad_json = self.write("bad.json", "{not json")
        for args in ([], ["transform"], ["frobnicate"], ["simulate", "/nonexistent/run.json"],
                     ["simulate", bad_json], ["stream", self.run_file, "--fps", "0"],
                     ["verify", "--paper"], ["stabilize", "--paper", "--jacobi", "3"]):
            with self.subTest(args=args):
                p = self.formation(*args)
                self.assertEqual(p.returncode, 2, p.stderr)
                self.assertIn("usage:", p.stderr)

    def test_help_documents_the_exit_codes(self):
        text = self.ok("--help").stdout
        self.assertIn("exit codes", text)
        for code in ("0", "1", "2", "3", "4"):
            self.assertRegex(text, r"\n  %s +\S" % code)


class TokenTest(unittest.TestCase):
    """A server started with a token: the client, its streams and the CLI carry it."""
    TOKEN = "python-client-token-0123456789"

    @classmethod
    def setUpClass(cls):
        cls.server = Server(SERVER, token=cls.TOKEN)
        cls.tmp = tempfile.mkdtemp(prefix="formation-token-")
        cls.token_file = os.path.join(cls.tmp, "token")
        with open(cls.token_file, "w") as f:
            f.write(cls.TOKEN + "\n")
        cls.run_file = os.path.join(cls.tmp, "run.json")
        with open(cls.run_file, "w") as f:
            json.dump(hexagon_run(duration=3, sample_interval=1), f)

    @classmethod
    def tearDownClass(cls):
        code, log = cls.server.stop()
        assert code == 0, log
        assert cls.TOKEN not in log, "the token was logged"

    def test_without_the_token_the_answer_is_401(self):
        with self.assertRaises(FormationError) as refused:
            Client(self.server.base).create_transform({"kind": "jacobi", "n": 3})
        self.assertEqual(refused.exception.status, 401)
        with self.assertRaises(FormationError) as wrong:
            Client(self.server.base, token="not-the-token-at-all").transform("tr_0")
        self.assertEqual(wrong.exception.status, 401)
        # liveness needs none
        self.assertEqual(Client(self.server.base).health(), {"status": "ok"})

    def test_rest_and_streams_with_the_token(self):
        client = Client(self.server.base, token=self.TOKEN)
        t = client.create_transform({"kind": "jacobi", "n": 3})
        self.assertEqual(client.transform(t["id"])["n"], 3)
        with client.stream(hexagon_run(duration=3, sample_interval=1), speed="max", fps="max") as s:
            frames = [m for m in s]
        self.assertEqual([f["t"] for f in frames], [0.0, 1.0, 2.0, 3.0])
        with client.replay(s.simulation_id, speed="max", fps="max") as r:
            replayed = [m["t"] for m in r]
        self.assertEqual(replayed, [0.0, 1.0, 2.0, 3.0])
        with self.assertRaises(FormationError) as refused:
            Client(self.server.base).stream(hexagon_run(duration=3, sample_interval=1))
        self.assertEqual(refused.exception.status, 401)

    def formation(self, *args, env_token=None):
        env = dict(os.environ, PYTHONPATH=CLIENT_DIR)
        env.pop("FORMATION_AUTH_TOKEN", None)
        if env_token:
            env["FORMATION_AUTH_TOKEN"] = env_token
        return subprocess.run([sys.executable, "-m", "formation_client", "--server", self.server.base,
                               *args], capture_output=True, text=True, env=env, timeout=60)

    def test_the_command_takes_a_token_file_or_the_environment(self):
        p = self.formation("--token-file", self.token_file, "transform", "--jacobi", "3")
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertEqual(json.loads(p.stdout)["n"], 3)
        p = self.formation("transform", "--jacobi", "3", env_token=self.TOKEN)
        self.assertEqual(p.returncode, 0, p.stderr)
        p = self.formation("stream", self.run_file, "--speed", "max", env_token=self.TOKEN)
        self.assertEqual(p.returncode, 0, p.stderr)
        p = self.formation("transform", "--jacobi", "3")
        self.assertEqual(p.returncode, 1, p.stderr)
        self.assertIn("401", p.stderr)
        p = self.formation("--token-file", os.path.join(self.tmp, "missing"), "transform", "--paper")
        self.assertEqual(p.returncode, 2, p.stderr)


if __name__ == "__main__":
    SERVER = sys.argv.pop(1)
    unittest.main(verbosity=2)
