#!/usr/bin/python3
"""Integration tests of the JSON streaming protocol (docs/streaming.md):
the real formation-server on port 0, real WebSocket clients (Debian's
python3-websockets) and raw sockets for what a well-behaved client never
does. Run: test_stream.py PATH/TO/formation-server"""
import asyncio
import json
import math
import os
import signal
import socket
import struct
import sys
import time
import unittest
import urllib.error
import urllib.request

import websockets

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from server_process import Server as ServerProcess  # noqa: E402

SERVER = None  # path to the binary, from argv


class Server(ServerProcess):
    """The shared helper, with the HTTP look-ups these tests make."""

    def get(self, path):
        try:
            with urllib.request.urlopen(self.base + path, timeout=60) as r:
                text = r.read().decode()
                return r.status, (json.loads(text) if "json" in r.headers.get("Content-Type", "") else text)
        except urllib.error.HTTPError as e:
            return e.code, json.loads(e.read().decode())

    def post(self, path, body):
        req = urllib.request.Request(self.base + path, data=json.dumps(body).encode(), method="POST")
        req.add_header("Content-Type", "application/json")
        with urllib.request.urlopen(req, timeout=120) as r:
            return r.status, json.loads(r.read().decode())

    def metric(self, name):
        for line in self.get("/metrics")[1].splitlines():
            if line.startswith(name + " "):
                return float(line.split()[1])
        raise KeyError(name)

    def rss_kib(self):
        with open("/proc/%d/status" % self.proc.pid) as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
        raise KeyError("VmRSS")


def hexagon_run(duration=4.0, sample_interval=0.05, **extra):
    """The paper's hexagon from a line of agents: n = 6, avoidance on."""
    body = {"transform": {"kind": "paper_hexagon"},
            "formation": {"shape": {"kind": "paper_hexagon", "side": 2}},
            "avoidance": {"detection_radius": 1, "avoidance_radius": 0.4},
            "initial": {"positions": [[1.5 * i - 3.75, -4.0] for i in range(6)]},
            "duration": duration, "sample_interval": sample_interval}
    body.update(extra)
    return body


def polygon_run(n, duration, sample_interval, seed=1):
    return {"transform": {"kind": "jacobi", "n": n},
            "formation": {"shape": {"kind": "regular_polygon", "n": n, "side": 1.5}},
            "avoidance": {"detection_radius": 1, "avoidance_radius": 0.4},
            "initial": {"random": {"seed": seed, "radius": 3 * n ** 0.5}},
            "duration": duration, "sample_interval": sample_interval}


def start(simulation, speed="max", fps=30):
    return json.dumps({"type": "start", "simulation": simulation, "speed": speed, "fps": fps})


async def read_to_end(ws, timeout=60):
    """(frames, last message, close code) of a stream read to its close."""
    frames, last = [], None
    try:
        while True:
            m = json.loads(await asyncio.wait_for(ws.recv(), timeout))
            if m["type"] == "frame":
                frames.append(m)
            else:
                last = m
    except websockets.ConnectionClosed:
        pass
    await ws.wait_closed()
    return frames, last, ws.close_code


async def read_all(ws, timeout=60):
    """(every message, close code) of a stream read to its close."""
    got = []
    try:
        while True:
            got.append(json.loads(await asyncio.wait_for(ws.recv(), timeout)))
    except websockets.ConnectionClosed:
        pass
    await ws.wait_closed()
    return got, ws.close_code


def run(coroutine):
    return asyncio.run(coroutine)


def wait_until(predicate, seconds=10.0):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.05)
    return predicate()


def raw_upgrade(port, path, rcvbuf=None):
    """A WebSocket handshake by hand: the socket, after the 101."""
    s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    if rcvbuf:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
    s.settimeout(10)
    s.connect(("127.0.0.1", port))
    s.sendall(("GET %s HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\n"
               "Connection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
               "Sec-WebSocket-Version: 13\r\n\r\n" % path).encode())
    head = b""
    while b"\r\n\r\n" not in head:
        head += s.recv(1)
    assert head.startswith(b"HTTP/1.1 101"), head
    return s


def client_frame(payload, opcode=0x1):
    """A masked client frame (RFC 6455 §5.2); mask 0 keeps it readable."""
    n = len(payload)
    if n < 126:
        head = struct.pack("!BB", 0x80 | opcode, 0x80 | n)
    elif n < 65536:
        head = struct.pack("!BBH", 0x80 | opcode, 0x80 | 126, n)
    else:
        head = struct.pack("!BBQ", 0x80 | opcode, 0x80 | 127, n)
    return head + b"\0\0\0\0" + payload


class StreamTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.server = Server(SERVER, "--max-stream-message", "65536")

    @classmethod
    def tearDownClass(cls):
        code, log = cls.server.stop()
        assert code == 0, log

    def test_frames_in_order_then_the_summary_of_a_stored_run(self):
        async def go():
            async with websockets.connect(self.server.ws + "/api/v1/stream") as ws:
                await ws.send(start(hexagon_run(duration=3, sample_interval=0.05), fps="max"))
                return await read_to_end(ws)
        frames, last, code = run(go())
        self.assertEqual(code, 1000)
        self.assertEqual(last["type"], "summary")
        self.assertEqual(len(frames), 61)  # t = 0, 0.05, …, 3 at speed and fps "max"
        self.assertEqual([f["seq"] for f in frames], list(range(61)))
        ts = [f["t"] for f in frames]
        self.assertTrue(all(a < b for a, b in zip(ts, ts[1:])))
        self.assertAlmostEqual(ts[-1], 3.0)
        for f in frames:
            self.assertEqual(len(f["z"]), 6)
            self.assertEqual(len(f["xi"]), 6)
            self.assertGreater(f["min_distance"], 0.4)  # avoidance radius
            self.assertNotIn("dropped", f)
        # stored like a POSTed run
        sid = last["simulation_id"]
        status, doc = self.server.get("/api/v1/simulations/" + sid)
        self.assertEqual(status, 200)
        self.assertEqual(doc["status"], "completed")
        self.assertEqual(doc["source"], "stream")
        self.assertEqual(doc["summary"]["final_error"], last["summary"]["final_error"])
        status, trajectory = self.server.get("/api/v1/simulations/%s/trajectory" % sid)
        self.assertEqual(trajectory["t"], ts)
        self.assertEqual(trajectory["z"][-1], frames[-1]["z"])
        self.assertEqual(trajectory["error"][-1], frames[-1]["error"])

    def test_double_integrator_frames_carry_velocities(self):
        async def go():
            async with websockets.connect(self.server.ws + "/api/v1/stream") as ws:
                await ws.send(start(hexagon_run(duration=1, sample_interval=0.25,
                                                dynamics="double", gamma=2),
                                    fps="max"))
                return await read_to_end(ws)
        frames, last, code = run(go())
        self.assertEqual((code, last["type"]), (1000, "summary"), last)
        self.assertEqual(len(frames), 5)
        for f in frames:
            self.assertEqual(len(f["velocity"]), 6)

    def test_fps_caps_frames_per_wall_second(self):
        # 200 samples a simulated second at speed 1, at most 10 frames a second
        async def go():
            async with websockets.connect(self.server.ws + "/api/v1/stream") as ws:
                await ws.send(start(hexagon_run(duration=1.5, sample_interval=0.005), speed=1,
                                    fps=10))
                begin = time.monotonic()
                frames, last, code = await read_to_end(ws)
                return frames, last, time.monotonic() - begin
        frames, last, wall = run(go())
        self.assertEqual(last["type"], "summary")
        self.assertGreaterEqual(wall, 1.4)  # paced: 1.5 simulated s at speed 1
        # 10 frames a second, the first and last always: about 16, never 301
        self.assertLessEqual(len(frames), 1 + 1.5 * 10 + 1)
        self.assertGreaterEqual(len(frames), 10)
        self.assertAlmostEqual(frames[-1]["t"], 1.5)
        gaps = [b["t"] - a["t"] for a, b in zip(frames, frames[1:-1])]
        self.assertGreaterEqual(min(gaps), 0.1 - 0.0051)  # one frame per 1/fps at speed 1

    def test_pause_stops_frames_and_resume_continues_where_it_was(self):
        async def go():
            async with websockets.connect(self.server.ws + "/api/v1/stream") as ws:
                await ws.send(start(hexagon_run(duration=4, sample_interval=0.05), speed=1))
                for _ in range(5):
                    json.loads(await ws.recv())
                await ws.send(json.dumps({"type": "pause"}))
                before = []  # frames already on their way when the pause arrived
                try:
                    while True:
                        before.append(json.loads(await asyncio.wait_for(ws.recv(), 0.3)))
                except asyncio.TimeoutError:
                    pass
                during = []
                try:
                    while True:
                        during.append(json.loads(await asyncio.wait_for(ws.recv(), 1.2)))
                except asyncio.TimeoutError:
                    pass
                await ws.send(json.dumps({"type": "resume"}))
                frames, last, code = await read_to_end(ws)
                return before, during, frames, last
        before, during, after, last = run(go())
        self.assertEqual(during, [])
        self.assertLessEqual(len(before), 2)
        self.assertEqual(last["type"], "summary")
        self.assertGreater(len(after), 10)
        # the clock was re-anchored: no jump over the paused time
        self.assertLess(after[0]["t"] - (before[-1]["t"] if before else 0.2), 0.2)

    def test_speed_changes_how_fast_simulated_time_passes(self):
        async def go():
            async with websockets.connect(self.server.ws + "/api/v1/stream") as ws:
                await ws.send(start(hexagon_run(duration=20, sample_interval=0.05), speed=1))
                async def t_gained(seconds):
                    first = json.loads(await ws.recv())
                    begin, last = time.monotonic(), first
                    while time.monotonic() - begin < seconds:
                        last = json.loads(await ws.recv())
                    return (last["t"] - first["t"]) / (time.monotonic() - begin)
                slow = await t_gained(1.0)
                await ws.send(json.dumps({"type": "speed", "speed": 4}))
                fast = await t_gained(1.0)
                await ws.send(json.dumps({"type": "stop"}))
                frames, last, code = await read_to_end(ws)
                return slow, fast, last
        slow, fast, last = run(go())
        self.assertGreater(slow, 0.6)
        self.assertLess(slow, 1.4)
        self.assertGreater(fast / slow, 2.5)
        self.assertEqual(last["summary"]["stop"], "cancelled")

    def test_retarget_jumps_the_error_then_converges_to_the_new_shape(self):
        new_shape = {"shape": {"kind": "regular_polygon", "n": 6, "side": 3}}
        async def go():
            async with websockets.connect(self.server.ws + "/api/v1/stream") as ws:
                await ws.send(start(hexagon_run(duration=28, sample_interval=0.05), speed=8))
                frames = []
                while True:
                    frames.append(json.loads(await ws.recv()))
                    if frames[-1]["t"] >= 12:
                        break
                await ws.send(json.dumps({"type": "retarget", "formation": new_shape}))
                rest, last, code = await read_to_end(ws)
                return frames, rest, last
        before, after, last = run(go())
        self.assertEqual(last["type"], "summary")
        self.assertLess(before[-1]["error"], 1e-2)  # on the hexagon by t = 12
        self.assertGreater(after[0]["t"], before[-1]["t"])
        ts = [f["t"] for f in before + after]
        self.assertTrue(all(a < b for a, b in zip(ts, ts[1:])))
        self.assertGreater(after[0]["error"], 1.0)  # the new shape is far
        self.assertLess(after[-1]["error"], 1e-3)  # and reached
        self.assertAlmostEqual(after[-1]["t"], 28.0)
        # the summary is the last segment's; the stored run keeps both
        status, doc = self.server.get("/api/v1/simulations/" + last["simulation_id"])
        self.assertEqual([s["formation"] for s in doc["segments"]][1], new_shape)
        # the switch came after the last frame before it; the first frame of
        # the new segment may be a later sample (the fps cap skips some)
        switched = doc["segments"][1]["start_time"]
        self.assertGreater(switched, before[-1]["t"])
        self.assertLessEqual(switched, after[0]["t"])

    def test_frames_carry_their_segment_and_on_request_the_desired_positions(self):
        """"desired": true puts z_d(t) in every frame; "segment" counts the
        retargets. Checked against the frame's own error, ‖z − z_d‖, which the
        server computes apart from the frame's desired positions."""
        new_shape = {"shape": {"kind": "regular_polygon", "n": 6, "side": 3}}
        def norm_of_difference(z, d):
            return math.sqrt(sum((a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2 for a, b in zip(z, d)))
        def assert_consistent(frames):
            for f in frames:
                self.assertEqual(len(f["desired"]), 6)
                self.assertAlmostEqual(norm_of_difference(f["z"], f["desired"]), f["error"],
                                       delta=1e-9 * (1 + f["error"]), msg="t = %g" % f["t"])
        async def live():
            async with websockets.connect(self.server.ws + "/api/v1/stream") as ws:
                await ws.send(json.dumps({"type": "start", "desired": True, "speed": 4, "fps": "max",
                                          "simulation": hexagon_run(duration=6, sample_interval=0.05)}))
                frames = []
                while True:
                    frames.append(json.loads(await ws.recv()))
                    if frames[-1]["t"] >= 3:
                        break
                await ws.send(json.dumps({"type": "retarget", "formation": new_shape}))
                rest, last, code = await read_to_end(ws)
                return frames + rest, last
        frames, last = run(live())
        assert_consistent(frames)
        segments = [f["segment"] for f in frames]
        self.assertEqual(sorted(set(segments)), [0, 1])
        self.assertEqual(segments, sorted(segments))
        # which shape each frame tracks: the hexagon of side 2, then side 3
        def side(points):
            return min(math.dist(a, b) for i, a in enumerate(points) for b in points[i + 1:])
        for f in frames:
            self.assertAlmostEqual(side(f["desired"]), 2.0 if f["segment"] == 0 else 3.0, places=9)
        doc = self.server.get("/api/v1/simulations/" + last["simulation_id"])[1]
        switched = doc["segments"][1]["start_time"]

        async def replay(query):
            path = "/api/v1/simulations/%s/stream%s" % (last["simulation_id"], query)
            async with websockets.connect(self.server.ws + path) as ws:
                return await read_to_end(ws)
        replayed, _, code = run(replay("?speed=max&fps=max&desired=true"))
        self.assertEqual(code, 1000)
        assert_consistent(replayed)  # the stored error, against the formation in force
        self.assertEqual([f["segment"] for f in replayed],
                         [0 if f["t"] <= switched else 1 for f in replayed])
        plain, _, _ = run(replay("?speed=max&fps=max"))
        self.assertNotIn("desired", plain[0])
        self.assertEqual(plain[-1]["segment"], 1)
        async def refused():
            try:
                await websockets.connect(self.server.ws + "/api/v1/simulations/%s/stream?desired=yes"
                                         % last["simulation_id"])
            except websockets.exceptions.InvalidStatusCode as e:
                return e.status_code
        self.assertEqual(run(refused()), 400)

    def test_retarget_with_the_wrong_size_is_an_error_and_the_run_goes_on(self):
        async def go():
            async with websockets.connect(self.server.ws + "/api/v1/stream") as ws:
                await ws.send(start(hexagon_run(duration=2, sample_interval=0.05), speed=2))
                await ws.recv()
                await ws.send(json.dumps({"type": "retarget", "formation":
                                          {"shape": {"kind": "regular_polygon", "n": 5, "side": 1}}}))
                return await read_all(ws)
        got, code = run(go())
        errors = [m["problem"] for m in got if m["type"] == "error"]
        self.assertEqual(len(errors), 1)
        self.assertEqual(errors[0]["status"], 422)
        self.assertIn("5 points", errors[0]["detail"])
        self.assertEqual(got[-1]["type"], "summary")
        self.assertEqual(got[-1]["summary"]["stop"], "completed")
        self.assertEqual(code, 1000)

    def test_stop_ends_the_run_and_it_is_stored_as_cancelled(self):
        async def go():
            async with websockets.connect(self.server.ws + "/api/v1/stream") as ws:
                await ws.send(start(hexagon_run(duration=60, sample_interval=0.05), speed=1))
                first = json.loads(await ws.recv())
                await ws.send(json.dumps({"type": "stop"}))
                frames, last, code = await read_to_end(ws, timeout=5)
                return [first] + frames, last, code
        frames, last, code = run(go())
        self.assertEqual(code, 1000)
        self.assertEqual(last["summary"]["stop"], "cancelled")
        self.assertLess(frames[-1]["t"], 5)
        doc = self.server.get("/api/v1/simulations/" + last["simulation_id"])[1]
        self.assertEqual(doc["status"], "cancelled")

    def test_replay_streams_the_stored_samples(self):
        _, doc = self.server.post("/api/v1/simulations", hexagon_run(duration=2, sample_interval=0.1))
        sid = doc["id"]
        trajectory = self.server.get("/api/v1/simulations/%s/trajectory" % sid)[1]
        async def go(query):
            async with websockets.connect("%s/api/v1/simulations/%s/stream%s" % (self.server.ws, sid, query)) as ws:
                begin = time.monotonic()
                frames, last, code = await read_to_end(ws)
                return frames, last, code, time.monotonic() - begin
        frames, last, code, _ = run(go("?speed=max&fps=max"))
        self.assertEqual(code, 1000)
        self.assertEqual([f["t"] for f in frames], trajectory["t"])
        self.assertEqual([f["z"] for f in frames], trajectory["z"])
        self.assertEqual([f["error"] for f in frames], trajectory["error"])
        self.assertEqual(last, {"type": "summary", "simulation_id": sid, "summary": doc["summary"]})
        # at speed 4, 2 simulated seconds take half a second
        frames, last, code, wall = run(go("?speed=4&fps=max"))
        self.assertEqual(len(frames), 21)
        self.assertGreater(wall, 0.4)
        self.assertLess(wall, 3.0)

    def test_replay_pacing_out_of_bounds_is_refused_before_the_upgrade(self):
        _, doc = self.server.post("/api/v1/simulations", hexagon_run(duration=1, sample_interval=0.1))
        async def refused(query):
            try:
                ws = await websockets.connect("%s/api/v1/simulations/%s/stream%s"
                                              % (self.server.ws, doc["id"], query))
            except websockets.exceptions.InvalidStatusCode as e:
                return e.status_code
            await ws.close()
            return "upgraded"
        for query in ("?speed=1e-12", "?speed=5000", "?fps=0.01", "?fps=20000", "?speed=2x"):
            with self.subTest(query=query):
                self.assertEqual(run(refused(query)), 400)

    def test_route_metrics_count_the_upgrades(self):
        _, doc = self.server.post("/api/v1/simulations", hexagon_run(duration=1, sample_interval=0.1))
        replay = "/api/v1/simulations/{id}/stream"
        def count(route, status):
            try:
                return self.server.metric('formation_http_requests_total{route="%s",status="%d"}'
                                          % (route, status))
            except KeyError:
                return 0.0
        before = (count(replay, 101), count(replay, 400), count("/api/v1/stream", 426))
        async def go():
            async with websockets.connect("%s/api/v1/simulations/%s/stream?speed=max&fps=max"
                                          % (self.server.ws, doc["id"])) as ws:
                await read_to_end(ws)
            try:
                await websockets.connect("%s/api/v1/simulations/%s/stream?speed=2x"
                                         % (self.server.ws, doc["id"]))
            except websockets.exceptions.InvalidStatusCode as e:
                self.assertEqual(e.status_code, 400)
        run(go())
        self.assertEqual(self.server.get("/api/v1/stream")[0], 426)
        after = (count(replay, 101), count(replay, 400), count("/api/v1/stream", 426))
        self.assertEqual([b + 1 for b in before], list(after))

    def test_replay_of_an_unknown_run_is_a_404_problem_then_close_1008(self):
        async def go():
            async with websockets.connect(self.server.ws + "/api/v1/simulations/si_nope/stream") as ws:
                return await read_to_end(ws)
        frames, last, code = run(go())
        self.assertEqual(last["type"], "error")
        self.assertEqual(last["problem"]["status"], 404)
        self.assertEqual(code, 1008)

    def test_a_plain_request_to_a_stream_endpoint_is_told_to_upgrade(self):
        status, problem = self.server.get("/api/v1/stream")
        self.assertEqual(status, 426)
        self.assertEqual(problem["type"], "urn:formation:problem:upgrade-required")

    def test_bad_messages_before_the_start_close_with_1008(self):
        async def first_message(text):
            async with websockets.connect(self.server.ws + "/api/v1/stream") as ws:
                await ws.send(text)
                return await read_to_end(ws)
        for text, status, pointer in [
                ("not json", 400, None),
                (json.dumps({"type": "dance"}), 422, "/type"),
                (json.dumps({"type": "pause"}), 400, None),
                (start({"transform": {"kind": "jacobi", "n": 3}}), 422, "/formation"),
                (json.dumps({"type": "start", "simulation": hexagon_run(), "fps": 0}), 422, "/fps"),
                (json.dumps({"type": "start", "simulation": hexagon_run(), "speed": 1e-12}), 422, "/speed"),
                (json.dumps({"type": "start", "simulation": hexagon_run(), "colour": 1}), 422, "/colour"),
                (start(dict(hexagon_run(), name="x")), 422, "/name"),
                ('{"type":"start","simulation":{"x":' + "[" * 30000 + "]" * 30000 + "}}", 400, None)]:
            with self.subTest(text=text[:40]):
                frames, last, code = run(first_message(text))
                self.assertEqual(frames, [])
                self.assertEqual(last["type"], "error")
                self.assertEqual(last["problem"]["status"], status)
                if pointer:
                    self.assertIn(pointer, [e["pointer"] for e in last["problem"].get("errors", [])]
                                  + [last["problem"].get("pointer")], last)
                self.assertEqual(code, 1008)

    def test_bad_messages_while_running_are_answered_and_the_run_goes_on(self):
        async def go():
            async with websockets.connect(self.server.ws + "/api/v1/stream") as ws:
                await ws.send(start(hexagon_run(duration=1.5, sample_interval=0.05), speed=2))
                for text in ["{broken", json.dumps({"type": "warp"}), start(hexagon_run()),
                             json.dumps({"type": "speed", "speed": -1})]:
                    await ws.send(text)
                return await read_all(ws)
        got, code = run(go())
        errors = [m["problem"] for m in got if m["type"] == "error"]
        self.assertEqual([e["status"] for e in errors], [400, 422, 400, 422])
        self.assertIn("already started", errors[2]["detail"])
        self.assertEqual(got[-1]["type"], "summary")
        self.assertEqual(got[-1]["summary"]["stop"], "completed")
        self.assertEqual(code, 1000)

    def test_a_message_over_the_limit_closes_with_1009(self):
        async def go():
            async with websockets.connect(self.server.ws + "/api/v1/stream", max_size=None) as ws:
                await ws.send(json.dumps({"type": "start", "pad": "x" * 70000}))
                return await read_to_end(ws)
        frames, last, code = run(go())
        self.assertEqual(code, 1009)

    def test_a_binary_message_closes_with_1003(self):
        async def go():
            async with websockets.connect(self.server.ws + "/api/v1/stream") as ws:
                await ws.send(b"\x01\x02")
                return await read_to_end(ws)
        frames, last, code = run(go())
        self.assertEqual(last["type"], "error")
        self.assertEqual(code, 1003)


class CleanupTest(unittest.TestCase):
    """Clients that go away: the stream and its run end at once."""

    def setUp(self):
        self.server = Server(SERVER, "--stream-idle-timeout", "2")

    def tearDown(self):
        code, log = self.server.stop()
        self.assertEqual(code, 0, log)

    def streams(self):
        return self.server.metric("formation_websocket_streams_open")

    def producers(self):
        return self.server.metric("formation_stream_producers_running")

    def assert_cleaned_up(self):
        # at once: well within a second, though the run had minutes to go
        self.assertTrue(wait_until(lambda: self.streams() == 0, 1), self.streams())
        self.assertTrue(wait_until(lambda: self.producers() == 0, 1), self.producers())

    def test_client_closing_mid_stream(self):
        async def go():
            async with websockets.connect(self.server.ws + "/api/v1/stream") as ws:
                await ws.send(start(hexagon_run(duration=600, sample_interval=0.05), speed=1))
                await ws.recv()
                self.assertEqual((self.streams(), self.producers()), (1, 1))
        run(go())
        self.assert_cleaned_up()

    def test_abrupt_tcp_reset(self):
        s = raw_upgrade(self.server.port, "/api/v1/stream")
        s.sendall(client_frame(start(hexagon_run(duration=600, sample_interval=0.05), speed=1).encode()))
        s.recv(1024)  # a frame is coming
        self.assertEqual((self.streams(), self.producers()), (1, 1))
        s.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
        s.close()  # RST, no close frame
        self.assert_cleaned_up()

    def test_a_silent_client_is_pinged_then_dropped(self):
        # completes the handshake, then never reads nor answers pings
        s = raw_upgrade(self.server.port, "/api/v1/stream")
        self.assertEqual(self.streams(), 1)
        begin = time.monotonic()
        self.assertTrue(wait_until(lambda: self.streams() == 0, 8))
        self.assertLess(time.monotonic() - begin, 6)  # idle timeout 2 s
        data = b""
        try:
            while True:
                chunk = s.recv(4096)
                if not chunk:
                    break
                data += chunk
        except OSError:
            pass
        s.close()
        self.assertEqual(data[0], 0x89)  # it was pinged first (opcode 9)

    def test_sigterm_ends_a_paused_stream_with_its_summary_and_1001(self):
        async def go():
            async with websockets.connect(self.server.ws + "/api/v1/stream") as ws:
                await ws.send(start(hexagon_run(duration=600, sample_interval=0.05), speed=1))
                await ws.recv()
                await ws.send(json.dumps({"type": "pause"}))
                await asyncio.sleep(0.3)
                self.server.proc.send_signal(signal.SIGTERM)
                return await read_to_end(ws, timeout=10)
        frames, last, code = run(go())
        self.assertEqual(last["type"], "summary")
        self.assertEqual(last["summary"]["stop"], "cancelled")
        self.assertEqual(code, 1001)
        self.assertEqual(self.server.proc.wait(timeout=30), 0)
        # tearDown's stop() sends no signal to a server that has exited


class SlowReaderTest(unittest.TestCase):
    """A reader that stops reading for seconds: its frames are dropped, not
    queued; the others stream on at their rate; memory stays bounded."""

    def test_slow_reader_does_not_hurt_the_others(self):
        server = Server(SERVER)
        try:
            async def normal(name, seconds):
                async with websockets.connect(server.ws + "/api/v1/stream") as ws:
                    await ws.send(start(hexagon_run(duration=600, sample_interval=1 / 30), speed=1, fps=30))
                    first = json.loads(await ws.recv())
                    begin, count, late = time.monotonic(), 0, 0
                    while time.monotonic() - begin < seconds:
                        m = json.loads(await ws.recv())
                        count += 1
                        due = begin + (m["t"] - first["t"])
                        late += time.monotonic() - due > 1 / 30 + 0.05
                    await ws.send(json.dumps({"type": "stop"}))
                    await read_to_end(ws)
                    return count / seconds, late / max(count, 1)

            async def slow(stall):
                sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
                sock.connect(("127.0.0.1", server.port))
                async with websockets.connect(server.ws + "/api/v1/stream", sock=sock, max_queue=1,
                                              read_limit=4096, max_size=None) as ws:
                    # n = 100: frames of about 10 kB, 100 a second
                    await ws.send(start(polygon_run(100, 60, 0.01), speed=1, fps=100))
                    await ws.recv()
                    rss = [server.rss_kib()]
                    for _ in range(int(stall / 0.5)):
                        await asyncio.sleep(0.5)  # not reading
                        rss.append(server.rss_kib())
                    # What the socket buffers held, then a frame that says
                    # how many were dropped meanwhile. Had the server queued
                    # every frame of the stall (about 800), they would all
                    # come first.
                    before_drop, dropped = 0, 0
                    for _ in range(2000):
                        m = json.loads(await ws.recv())
                        dropped += m.get("dropped", 0)
                        if dropped:
                            break
                        before_drop += 1
                    await ws.send(json.dumps({"type": "stop"}))
                    await read_to_end(ws)
                    return rss, before_drop, dropped

            async def go():
                slow_task = asyncio.create_task(slow(8))
                await asyncio.sleep(2)  # the slow reader's buffers are full by now
                rates = await asyncio.gather(*(normal(i, 4) for i in range(3)))
                return rates, await slow_task

            rates, (rss, before_drop, dropped) = run(go())
            for rate, late_share in rates:
                self.assertGreater(rate, 25)  # 30 frames a second each
                self.assertLess(late_share, 0.05)
            # Bounded: the kernel's buffers (a 128 KiB send buffer, a 4 KiB
            # receive buffer) hold a few dozen 8 kB frames, the server's queue
            # 8; everything else of the stall was dropped, newest kept.
            self.assertLess(before_drop, 100, (before_drop, dropped))
            self.assertGreater(dropped, 100, (before_drop, dropped))
            self.assertGreaterEqual(server.metric("formation_stream_frames_dropped_total"), dropped)
            # and the server's memory did not grow while the reader stalled
            # (compared with its first seconds: under ASan the resident size
            # moves by tens of MB either way, so only a gross growth shows)
            self.assertLess(rss[-1] - max(rss[:4]), 50 * 1024, rss)
        finally:
            code, log = server.stop()
            self.assertEqual(code, 0, log)


if __name__ == "__main__":
    SERVER = sys.argv.pop(1)
    unittest.main(verbosity=2)
