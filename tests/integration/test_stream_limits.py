#!/usr/bin/python3
"""The streams' own limits against the real formation-server
(docs/security.md, "Connections and transport limits"): the start timeout
(--stream-start-timeout) of /api/v1/stream and /foxglove, the frame windows
counted in bytes (--max-stream-frame-bytes), and /foxglove's ?start= checked
before the upgrade. Raw sockets (tests/integration/test_hostile.py's
helpers), so that close codes, reasons and timings are seen as sent.
Run: test_stream_limits.py PATH/TO/formation-server"""
import contextlib
import json
import os
import socket
import struct
import sys
import time
import unittest
import urllib.error
import urllib.parse
import urllib.request

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from server_process import Server  # noqa: E402
from test_hostile import client_frame, hexagon_run, ws_close, ws_open  # noqa: E402

SERVER = None  # path to the binary, from argv
TIMEOUT = 1.0  # --stream-start-timeout of these servers
MARGIN = 1.5   # what the close may take beyond it on a loaded machine
FOXGLOVE = [("Sec-WebSocket-Protocol", "foxglove.websocket.v1")]


class Seen:
    """What a client saw of a stream up to the server's close frame."""

    def __init__(self):
        self.messages = []   # text messages parsed as JSON; binary ones as bytes
        self.times = []      # seconds after the read began, per message
        self.code = None     # the close code; None: closed without one; "timeout"
        self.reason = ""
        self.closed_at = None


def read_stream(w, seconds, on_message=None):
    """Reads frames until the server's close frame (answered) or `seconds`.
    on_message(seen) is called after each message."""
    seen, begin = Seen(), time.monotonic()
    deadline, partial = begin + seconds, b""
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            seen.code = "timeout"
            return seen
        w.sock.settimeout(left)
        try:
            b0, b1 = w.read_exact(2)
            n = b1 & 0x7F
            if n == 126:
                n = struct.unpack("!H", w.read_exact(2))[0]
            elif n == 127:
                n = struct.unpack("!Q", w.read_exact(8))[0]
            payload = w.read_exact(n)
        except socket.timeout:
            seen.code = "timeout"
            return seen
        except (EOFError, ConnectionResetError, BrokenPipeError):
            seen.closed_at = time.monotonic() - begin
            return seen
        opcode = b0 & 0x0F
        if opcode == 0x8:
            seen.closed_at = time.monotonic() - begin
            seen.code = struct.unpack("!H", payload[:2])[0] if len(payload) >= 2 else 1005
            seen.reason = payload[2:].decode("utf-8", "replace")
            with contextlib.suppress(OSError):
                w.send(client_frame(payload[:2], opcode=0x8))
            return seen
        if opcode == 0x9:
            with contextlib.suppress(OSError):
                w.send(client_frame(payload, opcode=0xA))
            continue
        if opcode == 0xA:
            continue
        partial += payload
        if b0 & 0x80:
            try:
                seen.messages.append(json.loads(partial.decode("utf-8")))
            except ValueError:
                seen.messages.append(partial)
            seen.times.append(time.monotonic() - begin)
            partial = b""
            if on_message:
                on_message(seen)


def get(server, path):
    try:
        with urllib.request.urlopen(server.base + path, timeout=30) as r:
            return r.status, r.read().decode()
    except urllib.error.HTTPError as e:
        return e.code, e.read().decode()


def post(server, path, body):
    req = urllib.request.Request(server.base + path, data=json.dumps(body).encode(),
                                 method="POST", headers={"Content-Type": "application/json"})
    with urllib.request.urlopen(req, timeout=60) as r:
        return r.status, json.loads(r.read().decode())


def metric(server, name):
    for line in get(server, "/metrics")[1].splitlines():
        if line.startswith(name + " "):
            return float(line.split()[1])
    raise KeyError(name)


def wait_until(predicate, seconds=5.0):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.05)
    return predicate()


def start_message(simulation, speed=1, fps=10, **extra):
    return json.dumps({"type": "start", "simulation": simulation, "speed": speed,
                       "fps": fps, **extra}).encode()


SUBSCRIBE = json.dumps({"op": "subscribe",
                        "subscriptions": [{"id": 1, "channelId": 1}]}).encode()


class StartTimeoutTest(unittest.TestCase):
    """--stream-start-timeout 1 and two streams per client, so that a slot
    held too long shows as a 503."""

    @classmethod
    def setUpClass(cls):
        cls.server = Server(SERVER, "--stream-start-timeout", str(TIMEOUT),
                            "--max-streams-per-client", "2")
        _, doc = post(cls.server, "/api/v1/simulations", hexagon_run(duration=3.0))
        cls.stored = doc["id"]

    @classmethod
    def tearDownClass(cls):
        cls.server.stop()

    def tearDown(self):
        # every case leaves no stream open behind it
        self.assertTrue(wait_until(lambda: metric(self.server, "formation_websocket_streams_open") == 0),
                        "streams still open after the case")

    def open(self, target, headers=()):
        reply, w = ws_open(self.server.port, target, headers)
        self.assertEqual(reply.status, 101, (target, reply))
        return w

    def assertTimedOut(self, seen, what):
        self.assertEqual(seen.code, 1008, (seen.code, seen.messages))
        self.assertIn("within", seen.reason)
        self.assertIn(what, seen.reason)
        self.assertGreaterEqual(seen.closed_at, TIMEOUT - 0.05)
        self.assertLess(seen.closed_at, TIMEOUT + MARGIN)

    def test_a_json_stream_without_start_is_closed_with_1008_and_a_problem(self):
        w = self.open("/api/v1/stream")
        try:
            seen = read_stream(w, TIMEOUT + 5)
        finally:
            w.close()
        self.assertTimedOut(seen, "start message")
        self.assertEqual(len(seen.messages), 1, seen.messages)
        error = seen.messages[0]
        self.assertEqual(error["type"], "error")
        self.assertEqual(error["problem"]["status"], 408)
        self.assertIn("--stream-start-timeout", error["problem"]["detail"])

    def test_a_message_that_is_not_start_does_not_hold_it_open_either(self):
        w = self.open("/api/v1/stream")
        try:
            w.send(client_frame(b'{"type":"pause"}'))  # refused at once: the first must be start
            seen = read_stream(w, TIMEOUT + 5)
        finally:
            w.close()
        self.assertEqual(seen.code, 1008)
        self.assertLess(seen.closed_at, TIMEOUT)

    def test_the_slots_of_timed_out_streams_are_free_again(self):
        held = [self.open("/api/v1/stream"), self.open("/foxglove?simulation=" + self.stored, FOXGLOVE)]
        try:
            reply, w = ws_open(self.server.port, "/api/v1/stream")
            self.assertEqual(reply.status, 503, reply)  # two per client
            self.assertEqual(metric(self.server, "formation_websocket_streams_open"), 2)
            for h in held:
                self.assertEqual(read_stream(h, TIMEOUT + 5).code, 1008)
        finally:
            for h in held:
                h.close()
        self.assertTrue(wait_until(lambda: metric(self.server, "formation_websocket_streams_open") == 0))
        # and, one after the other, more streams than the per-client limit
        for _ in range(3):
            w = self.open("/api/v1/stream")
            seen = read_stream(w, TIMEOUT + 5)
            w.close()
            self.assertEqual(seen.code, 1008)

    def test_a_stream_started_in_time_runs_past_the_timeout(self):
        w = self.open("/api/v1/stream")
        try:
            time.sleep(TIMEOUT / 2)
            w.send(client_frame(start_message(hexagon_run(duration=3.0))))
            seen = read_stream(w, 30)
        finally:
            ws_close(w)
        self.assertEqual(seen.code, 1000, (seen.code, seen.reason))
        self.assertEqual(seen.messages[-1]["type"], "summary")
        frames = [m for m in seen.messages if m.get("type") == "frame"]
        self.assertGreater(len(frames), 20)
        self.assertGreater(seen.times[-1], TIMEOUT + MARGIN)  # paced at speed 1 for 3 s

    def test_a_replay_starts_by_itself_and_is_not_timed_out(self):
        w = self.open("/api/v1/simulations/%s/stream?speed=1&fps=10" % self.stored)
        try:
            seen = read_stream(w, 30)
        finally:
            ws_close(w)
        self.assertEqual(seen.code, 1000, (seen.code, seen.reason))
        self.assertEqual(seen.messages[-1]["type"], "summary")
        self.assertGreater(seen.times[-1], TIMEOUT + MARGIN)

    def test_foxglove_without_a_subscribe_is_closed_with_1008(self):
        for query in ("simulation=" + self.stored,
                      "start=" + urllib.parse.quote(json.dumps(hexagon_run()), safe="")):
            w = self.open("/foxglove?" + query, FOXGLOVE)
            try:
                seen = read_stream(w, TIMEOUT + 5)
            finally:
                w.close()
            self.assertTimedOut(seen, "subscribe")
            ops = [m.get("op") for m in seen.messages]
            self.assertEqual(ops, ["serverInfo", "advertise", "status"], seen.messages)
            self.assertEqual(seen.messages[-1]["level"], 2)
            self.assertIn("--stream-start-timeout", seen.messages[-1]["message"])

    def test_foxglove_subscribed_in_time_streams_past_the_timeout(self):
        w = self.open("/foxglove?speed=1&fps=10&simulation=" + self.stored, FOXGLOVE)
        try:
            w.send(client_frame(SUBSCRIBE))
            seen = read_stream(w, 30)
        finally:
            ws_close(w)
        self.assertEqual(seen.code, 1000, (seen.code, seen.reason))
        binary = [t for m, t in zip(seen.messages, seen.times) if isinstance(m, bytes)]
        self.assertGreater(len(binary), 20)
        self.assertGreater(binary[-1], TIMEOUT + MARGIN)


class SilentClientTest(unittest.TestCase):
    """A client that neither starts nor answers the close: Beast gives up the
    closing handshake after --read-timeout, and the slot is freed then."""

    def test_the_slot_is_freed_a_read_timeout_after_the_close(self):
        server = Server(SERVER, "--stream-start-timeout", str(TIMEOUT), "--read-timeout", "2")
        try:
            reply, w = ws_open(server.port, "/api/v1/stream")
            self.assertEqual(reply.status, 101, reply)
            begin = time.monotonic()
            try:
                self.assertTrue(wait_until(
                    lambda: metric(server, "formation_websocket_streams_open") == 0,
                    TIMEOUT + 2 + MARGIN + 1))
                freed = time.monotonic() - begin
            finally:
                w.close()
            self.assertGreater(freed, TIMEOUT + 2 - 0.5)  # it waited for the close handshake
            self.assertLess(freed, TIMEOUT + 2 + MARGIN)
        finally:
            server.stop()


class FoxgloveStartTest(unittest.TestCase):
    """?start= is checked as the run's start would check it, before the
    upgrade: a problem instead of a 101."""

    @classmethod
    def setUpClass(cls):
        cls.server = Server(SERVER)

    @classmethod
    def tearDownClass(cls):
        cls.server.stop()

    def upgrade(self, body):
        text = body if isinstance(body, str) else json.dumps(body)
        return ws_open(self.server.port, "/foxglove?speed=max&start=" + urllib.parse.quote(text, safe=""),
                       FOXGLOVE)

    def test_a_start_the_run_would_refuse_is_a_problem_before_the_upgrade(self):
        unknown = hexagon_run(colour="red")
        wrong_size = hexagon_run(formation={"shape": {"kind": "regular_polygon", "n": 5, "side": 1}})
        no_transform = hexagon_run()
        del no_transform["transform"]
        no_transform["transform_id"] = "tr_missing"
        negative = hexagon_run(duration=-1)
        not_a_number = hexagon_run(duration="long")
        too_many = hexagon_run(duration=1e9, sample_interval=1e-3)
        cases = [(unknown, 422, "/colour"), (wrong_size, 422, None),
                 (no_transform, 422, "/transform_id"), (negative, 422, None),
                 (not_a_number, 422, "/duration"), (too_many, 422, "/sample_interval"),
                 ({"formation": hexagon_run()["formation"]}, 422, None)]
        for body, status, pointer in cases:
            reply, w = self.upgrade(body)
            if w:
                w.close()
            self.assertEqual(reply.status, status, (body, reply))
            self.assertEqual(reply.header("Content-Type"), "application/problem+json")
            problem = json.loads(reply.body)
            self.assertEqual(problem["status"], status)
            if pointer:
                self.assertIn(pointer, json.dumps(problem), problem)
        self.assertEqual(metric(self.server, "formation_websocket_streams_open"), 0)
        self.assertEqual(metric(self.server, "formation_live_runs_running"), 0)
        _, listed = get(self.server, "/api/v1/simulations")
        self.assertNotIn('"id"', listed)  # nothing was stored

    def test_a_good_start_is_upgraded_and_streams(self):
        reply, w = self.upgrade(hexagon_run(duration=2.0))
        self.assertEqual(reply.status, 101, reply)
        try:
            w.send(client_frame(SUBSCRIBE))
            seen = read_stream(w, 30)
        finally:
            ws_close(w)
        self.assertEqual(seen.code, 1000, (seen.code, seen.reason, seen.messages[-3:]))
        binary = [m for m in seen.messages if isinstance(m, bytes)]
        self.assertEqual(len(binary), 21)  # every sample of 2 s at 0.1 s, at speed max
        statuses = [m for m in seen.messages if isinstance(m, dict) and m.get("op") == "status"]
        self.assertEqual([s["level"] for s in statuses], [0, 0], statuses)  # started, finished


class FrameBytesTest(unittest.TestCase):
    """--max-stream-frame-bytes at its floor, 4096: frames larger than the
    whole budget still stream, one at a time, none dropped at speed max."""

    @classmethod
    def setUpClass(cls):
        cls.server = Server(SERVER, "--max-stream-frame-bytes", "4096")

    @classmethod
    def tearDownClass(cls):
        cls.server.stop()

    def test_frames_over_the_budget_still_stream_in_order(self):
        n = 48  # 3 × 48 positions (desired too) of about 40 characters each
        run = {"transform": {"kind": "jacobi", "n": n},
               "formation": {"shape": {"kind": "regular_polygon", "n": n, "side": 1.5}},
               "initial": {"random": {"seed": 1, "radius": 3 * n ** 0.5}},
               "duration": 3.0, "sample_interval": 0.05}
        reply, w = ws_open(self.server.port, "/api/v1/stream")
        self.assertEqual(reply.status, 101, reply)
        try:
            w.send(client_frame(start_message(run, speed="max", fps="max", desired=True)))
            seen = read_stream(w, 60)
        finally:
            ws_close(w)
        self.assertEqual(seen.code, 1000, (seen.code, seen.reason, seen.messages[-1:]))
        frames = [m for m in seen.messages if m.get("type") == "frame"]
        self.assertEqual([f["seq"] for f in frames], list(range(61)))
        self.assertFalse(any("dropped" in f for f in frames))
        sizes = [len(json.dumps(f)) for f in frames]
        self.assertGreater(min(sizes), 4096)  # each frame alone exceeds the budget


if __name__ == "__main__":
    SERVER = sys.argv.pop(1)
    unittest.main(verbosity=2)
