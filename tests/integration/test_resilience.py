#!/usr/bin/env python3
"""The server under pressure it must survive: out of file descriptors,
more connections than allowed, a saturated compute queue, too many streams
from one client, a stream client that never reads, and stored documents it
cannot read at start-up, SIGTERM (runs stopped by it are stored interrupted)
and kill -9 (no acknowledged write lost). Run: test_resilience.py PATH/TO/formation-server"""
import http.client
import json
import os
import select
import shutil
import signal
import socket
import sqlite3
import sys
import tempfile
import threading
import time
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from server_process import Server  # noqa: E402

SERVER = None  # path to the binary, from argv


def get(port, path, headers=None, timeout=10):
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=timeout)
    try:
        conn.request("GET", path, headers=headers or {})
        r = conn.getresponse()
        return r.status, dict(r.getheaders()), r.read().decode()
    finally:
        conn.close()


def post(port, path, body, timeout=60):
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=timeout)
    try:
        conn.request("POST", path, json.dumps(body), {"Content-Type": "application/json"})
        r = conn.getresponse()
        return r.status, dict(r.getheaders()), r.read().decode()
    finally:
        conn.close()


def answers_quickly(test, port):
    start = time.monotonic()
    status, _, _ = get(port, "/healthz", timeout=5)
    test.assertEqual(status, 200)
    test.assertLess(time.monotonic() - start, 1.0)


def slow_run(duration=300):
    """A simulation of 40 agents with avoidance that computes for about a
    second per 300 s of duration (Release), with 1,000 samples at most: the
    given pairing's stiff loop (the default matched one runs ten times
    faster)."""
    n = 40
    return {"transform": {"kind": "jacobi", "n": n}, "pairing": "given",
            "formation": {"shape": {"kind": "regular_polygon", "n": n, "side": 1.0}},
            "avoidance": {"detection_radius": 1, "avoidance_radius": 0.4},
            "initial": {"random": {"seed": 3, "radius": 10}},
            "duration": duration, "sample_interval": max(1, duration / 1000)}


def upgrade(port, path="/api/v1/stream", extra="", receive_buffer=None):
    """A raw WebSocket upgrade; returns the socket and the response head.
    receive_buffer, when given, is set before connecting (so that the
    window the connection advertises is that small)."""
    s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    if receive_buffer is not None:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, receive_buffer)
    s.settimeout(10)
    s.connect(("127.0.0.1", port))
    s.sendall(("GET %s HTTP/1.1\r\nHost: 127.0.0.1:%d\r\nUpgrade: websocket\r\n"
               "Connection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
               "Sec-WebSocket-Version: 13\r\n%s\r\n" % (path, port, extra)).encode())
    head = b""
    while b"\r\n\r\n" not in head:
        chunk = s.recv(4096)
        if not chunk:
            break
        head += chunk
    return s, head.decode(errors="replace")


def masked_text(payload):
    """A client's WebSocket text frame (masked with a zero key)."""
    data = payload.encode()
    n = len(data)
    if n < 126:
        head = bytes([0x81, 0x80 | n])
    elif n < 65536:
        head = bytes([0x81, 0x80 | 126]) + n.to_bytes(2, "big")
    else:
        head = bytes([0x81, 0x80 | 127]) + n.to_bytes(8, "big")
    return head + b"\0\0\0\0" + data


class FileDescriptors(unittest.TestCase):
    def test_listener_recovers_after_running_out_of_descriptors(self):
        with Server(SERVER, wrapper=["prlimit", "--nofile=48:48"]) as server:
            held = []
            try:
                for _ in range(80):  # more than the process may open
                    held.append(socket.create_connection(("127.0.0.1", server.port), timeout=5))
                time.sleep(0.5)
            finally:
                for s in held:
                    s.close()
            # the descriptors come back as the server sees the closes; the
            # listener must then accept again, within its back-off (<= 1 s)
            deadline = time.monotonic() + 10
            status = None
            while time.monotonic() < deadline:
                try:
                    status, _, _ = get(server.port, "/healthz", timeout=2)
                    if status == 200:
                        break
                except OSError:
                    time.sleep(0.2)
            self.assertEqual(status, 200, server.log()[-2000:])
            self.assertIn("accept failed", server.log())
            answers_quickly(self, server.port)


class Connections(unittest.TestCase):
    def test_connections_over_the_limit_get_503_and_close(self):
        with Server(SERVER, "--max-connections", "4") as server:
            idle = [socket.create_connection(("127.0.0.1", server.port), timeout=5)
                    for _ in range(4)]
            try:
                time.sleep(0.3)
                with socket.create_connection(("127.0.0.1", server.port), timeout=5) as s:
                    data = b""
                    while True:  # written unread, then closed
                        chunk = s.recv(4096)
                        if not chunk:
                            break
                        data += chunk
                head, body = data.decode().split("\r\n\r\n", 1)
                self.assertTrue(head.startswith("HTTP/1.1 503"), head)
                self.assertIn("Retry-After: 1", head)
                self.assertIn("application/problem+json", head)
                self.assertEqual(json.loads(body)["status"], 503)
            finally:
                for s in idle:
                    s.close()
            time.sleep(0.3)
            answers_quickly(self, server.port)


    def test_slow_headers_do_not_hold_up_other_clients(self):
        # 300 connections that send their header a byte at a time (slowloris),
        # then give up; --idle-timeout 3 s bounds how long each may take
        with Server(SERVER, "--idle-timeout", "3") as server:
            slow = [socket.create_connection(("127.0.0.1", server.port), timeout=5)
                    for _ in range(300)]
            try:
                latencies = []
                for k, piece in enumerate(b"GET /healthz HTTP/1.1\r\nHost: 1"):
                    for s in slow:
                        try:
                            s.send(bytes([piece]))
                        except OSError:
                            pass
                    if k % 4 == 0:
                        started = time.monotonic()
                        status, _, _ = get(server.port, "/healthz", timeout=5)
                        latencies.append(time.monotonic() - started)
                        self.assertEqual(status, 200)
                    time.sleep(0.05)
                latencies.sort()
                self.assertLess(latencies[-1], 1.0, latencies)
                # past the idle timeout the server has closed every one
                time.sleep(3.5)
                closed = 0
                for s in slow:
                    s.settimeout(2)
                    try:
                        closed += s.recv(4096) == b""
                    except OSError:
                        closed += 1
                self.assertEqual(closed, len(slow))
            finally:
                for s in slow:
                    s.close()
            answers_quickly(self, server.port)


class ComputeQueue(unittest.TestCase):
    def test_full_queue_is_503_and_reads_do_not_wait(self):
        with Server(SERVER, "--threads", "1", "--compute-queue", "0",
                    "--sync-budget-ms", "4000") as server:
            results = {}

            def occupy():
                results["first"] = post(server.port, "/api/v1/simulations", slow_run())

            worker = threading.Thread(target=occupy)
            worker.start()
            time.sleep(0.5)  # the first computation holds the only worker
            status, headers, body = post(server.port, "/api/v1/stabilizers",
                                         {"transform": {"kind": "jacobi", "n": 4}})
            self.assertEqual(status, 503, body)
            self.assertEqual(headers.get("Retry-After"), "1")
            self.assertEqual(json.loads(body)["type"], "urn:formation:problem:busy")
            status, _, body = get(server.port, "/readyz")
            self.assertEqual(status, 503, body)
            self.assertIn("compute queue is full", json.loads(body)["detail"])
            # reads run on their own threads, not behind the computation
            start = time.monotonic()
            status, _, _ = get(server.port, "/api/v1/transforms")
            self.assertEqual(status, 200)
            self.assertLess(time.monotonic() - start, 1.0)
            worker.join()
            self.assertIn(results["first"][0], (201, 202))
            status, _, body = get(server.port, "/readyz")
            self.assertEqual((status, json.loads(body)), (200, {"status": "ready"}))


class Streams(unittest.TestCase):
    def test_streams_per_client_are_limited(self):
        with Server(SERVER, "--max-streams-per-client", "2") as server:
            first, head1 = upgrade(server.port)
            second, head2 = upgrade(server.port)
            try:
                self.assertTrue(head1.startswith("HTTP/1.1 101"), head1)
                self.assertTrue(head2.startswith("HTTP/1.1 101"), head2)
                third, head3 = upgrade(server.port)
                third.close()
                self.assertTrue(head3.startswith("HTTP/1.1 503"), head3)
                self.assertIn("Retry-After: 1", head3)
            finally:
                first.close()
                second.close()
            time.sleep(0.5)  # the slots come back with the closes
            again, head = upgrade(server.port)
            again.close()
            self.assertTrue(head.startswith("HTTP/1.1 101"), head)

    def test_a_client_that_sends_but_never_reads_is_cut_off(self):
        # --max-stream-replies 64 KiB: a few hundred unread errors
        with Server(SERVER, "--max-stream-replies", "65536") as server:
            s, head = upgrade(server.port, receive_buffer=4096)
            self.assertTrue(head.startswith("HTTP/1.1 101"), head)
            # a paced run goes on while every bad control message is answered
            # with an error that this client never reads
            s.sendall(masked_text(json.dumps({"type": "start", "speed": 1, "fps": 5,
                                              "simulation": slow_run(600)})))
            bad = masked_text('{"type": "speed", "speed": "%s"}' % ("x" * 300))
            rss_before = rss_kib(server)

            def send_many():  # 20,000 unread errors: ~8 MB, far over every buffer
                try:
                    for _ in range(20000):
                        s.sendall(bad)
                except OSError:
                    pass  # cut off while sending

            sender = threading.Thread(target=send_many, daemon=True)
            sender.start()
            # never reading: the server must drop the connection (a reset)
            watch = select.poll()
            watch.register(s, select.POLLERR | select.POLLHUP)
            events = watch.poll(30000)
            cut = any(e & (select.POLLERR | select.POLLHUP) for _, e in events)
            s.close()
            sender.join(timeout=5)
            self.assertTrue(cut, "the server kept a client that never reads")
            # the errors it could not send were dropped, not kept
            self.assertLess(rss_kib(server) - rss_before, 50 * 1024)
            answers_quickly(self, server.port)


def rss_kib(server):
    with open("/proc/%d/status" % server.proc.pid) as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return 0


class Proxies(unittest.TestCase):
    def test_forwarded_for_is_believed_only_from_a_trusted_proxy(self):
        with Server(SERVER, "--trusted-proxy", "127.0.0.1") as server:
            get(server.port, "/healthz?via=proxy", {"X-Forwarded-For": "198.51.100.1, 203.0.113.7"})
            time.sleep(1.5)  # the access log is flushed every second
            self.assertIn("203.0.113.7 GET /healthz?via=proxy 200", server.log())
        with Server(SERVER) as server:
            get(server.port, "/healthz?via=direct", {"X-Forwarded-For": "203.0.113.7"})
            time.sleep(1.5)
            self.assertIn("127.0.0.1 GET /healthz?via=direct 200", server.log())

    def test_cors_only_for_allowed_origins(self):
        with Server(SERVER, "--allow-origin", "http://viewer.example") as server:
            conn = http.client.HTTPConnection("127.0.0.1", server.port, timeout=10)
            conn.request("OPTIONS", "/api/v1/transforms", headers={
                "Origin": "http://viewer.example", "Access-Control-Request-Method": "POST"})
            r = conn.getresponse()
            r.read()
            conn.close()
            self.assertEqual(r.status, 204)
            self.assertEqual(r.getheader("Access-Control-Allow-Origin"), "http://viewer.example")
            self.assertIn("POST", r.getheader("Access-Control-Allow-Methods"))
            self.assertIn("Authorization", r.getheader("Access-Control-Allow-Headers"))
            _, headers, _ = get(server.port, "/api/v1/transforms", {"Origin": "http://viewer.example"})
            self.assertEqual(headers.get("Access-Control-Allow-Origin"), "http://viewer.example")
            _, headers, _ = get(server.port, "/api/v1/transforms", {"Origin": "http://evil.example"})
            self.assertNotIn("Access-Control-Allow-Origin", headers)
        with Server(SERVER) as server:  # not configured: no CORS, no OPTIONS
            _, headers, _ = get(server.port, "/api/v1/transforms", {"Origin": "http://viewer.example"})
            self.assertNotIn("Access-Control-Allow-Origin", headers)
            conn = http.client.HTTPConnection("127.0.0.1", server.port, timeout=10)
            conn.request("OPTIONS", "/api/v1/transforms", headers={"Origin": "http://viewer.example"})
            r = conn.getresponse()
            r.read()
            conn.close()
            self.assertEqual(r.status, 501)


class Disconnects(unittest.TestCase):
    def test_a_client_that_leaves_cancels_its_synchronous_run(self):
        with Server(SERVER, "--sync-budget-ms", "60000", "--max-compute-seconds", "600",
                    "--threads", "1", "--compute-queue", "0") as server:
            s = socket.create_connection(("127.0.0.1", server.port), timeout=10)
            body = json.dumps(slow_run(100000)).encode()
            s.sendall(b"POST /api/v1/simulations HTTP/1.1\r\nHost: 127.0.0.1\r\n"
                      b"Content-Type: application/json\r\nContent-Length: %d\r\n\r\n" % len(body)
                      + body)
            time.sleep(1.0)
            s.close()  # gone while it computes
            # the only worker is free again soon: a new computation is admitted
            deadline = time.monotonic() + 10
            status = 503
            while time.monotonic() < deadline and status == 503:
                status, _, body = post(server.port, "/api/v1/stabilizers",
                                       {"transform": {"kind": "jacobi", "n": 4}})
                if status == 503:
                    time.sleep(0.2)
            self.assertEqual(status, 201, body)
            time.sleep(1.5)
            self.assertRegex(server.log(), r"POST /api/v1/simulations 499")


class Stopping(unittest.TestCase):
    def test_sigterm_under_load_exits_within_the_grace_and_five_seconds(self):
        data = tempfile.mkdtemp(prefix="formation-stop-")
        try:
            server = Server(SERVER, "--shutdown-grace", "2", "--sync-budget-ms", "60000",
                            "--max-compute-seconds", "600", data_dir=data)
            answers = []

            def computing():  # a synchronous run far longer than the grace
                try:
                    answers.append(post(server.port, "/api/v1/simulations", slow_run(100000)))
                except OSError as e:
                    answers.append(e)

            threads = [threading.Thread(target=computing) for _ in range(2)]
            for t in threads:
                t.start()
            time.sleep(1.0)
            started = time.monotonic()
            code, log = server.stop()
            elapsed = time.monotonic() - started
            for t in threads:
                t.join(timeout=30)
            self.assertEqual(code, 0, log[-3000:])
            self.assertLess(elapsed, 2 + 5, log[-3000:])
            self.assertGreater(elapsed, 1.5, "the grace was not given")
            self.assertIn("the grace period is over", log)
            # no run is left "running" in the store: the stopping server
            # stored what it stopped
            db = sqlite3.connect(os.path.join(data, "formation.sqlite"))
            statuses = [r[0] for r in db.execute(
                "SELECT json_extract(body, '$.status') FROM resources WHERE kind = 'simulations'")]
            db.close()
            self.assertTrue(statuses, log[-2000:])
            # the synchronous runs the shutdown stopped, as such
            self.assertEqual(set(statuses), {"interrupted"}, log[-2000:])
        finally:
            shutil.rmtree(data, ignore_errors=True)


    def test_runs_stopped_by_the_shutdown_are_stored_interrupted_not_cancelled(self):
        data = tempfile.mkdtemp(prefix="formation-stop-")
        try:
            server = Server(SERVER, "--shutdown-grace", "1", "--sync-budget-ms", "0",
                            "--max-compute-seconds", "600", data_dir=data)
            ids = []
            for _ in range(2):  # both computing far longer than the grace
                status, _, body = post(server.port, "/api/v1/simulations", slow_run(100000))
                self.assertEqual(status, 202, body)
                ids.append(json.loads(body)["id"])
            cancelled, interrupted = ids
            # both integrate (progress > 0) before the one is cancelled by its client
            deadline = time.monotonic() + 30
            while time.monotonic() < deadline and not all(
                    json.loads(get(server.port, "/api/v1/simulations/" + i)[2])["progress"] > 0
                    for i in ids):
                time.sleep(0.1)
            conn = http.client.HTTPConnection("127.0.0.1", server.port, timeout=30)
            conn.request("DELETE", "/api/v1/simulations/" + cancelled)
            r = conn.getresponse()
            self.assertEqual((r.status, json.loads(r.read())["status"]), (200, "cancelled"))
            conn.close()
            # and a live stream, paced at real time: the stop ends it at once
            live, head = upgrade(server.port)
            self.assertTrue(head.startswith("HTTP/1.1 101"), head)
            live.sendall(masked_text(json.dumps({"type": "start", "speed": 1, "fps": 5,
                                                 "simulation": slow_run(600)})))
            time.sleep(1.0)
            code, log = server.stop()
            live.close()
            self.assertEqual(code, 0, log[-3000:])
            self.assertIn("the grace period is over", log)
            # stored so by the stopping server, not by the next start
            db = sqlite3.connect(os.path.join(data, "formation.sqlite"))
            stored = dict(db.execute(
                "SELECT id, json_extract(body, '$.status') FROM resources "
                "WHERE kind = 'simulations'").fetchall())
            streamed = [r[0] for r in db.execute(
                "SELECT id FROM resources WHERE kind = 'simulations' "
                "AND json_extract(body, '$.source') = 'stream'")]
            db.close()
            self.assertEqual(len(streamed), 1, stored)
            self.assertEqual(stored, {cancelled: "cancelled", interrupted: "interrupted",
                                      streamed[0]: "interrupted"})
            with Server(SERVER, data_dir=data) as again:
                docs = {i: json.loads(get(again.port, "/api/v1/simulations/" + i)[2]) for i in ids}
                self.assertEqual(docs[cancelled]["status"], "cancelled")
                doc = docs[interrupted]
                self.assertEqual(doc["status"], "interrupted", doc)
                self.assertIn("server stopped", doc["detail"])
                # stored by the stopping server itself, with what it computed
                # (start-up's marking of a run left "running" has neither)
                self.assertGreater(doc["progress"], 0)
                self.assertEqual(get(again.port, "/api/v1/simulations/%s/trajectory"
                                     % interrupted)[0], 200)
        finally:
            shutil.rmtree(data, ignore_errors=True)


class KillNine(unittest.TestCase):
    """kill -9 while writers create documents: every write acknowledged with
    201 is there after a restart, byte for byte, and the SQLite file passes
    its integrity check."""

    def test_a_run_killed_midway_keeps_the_trajectory_it_had_stored(self):
        data = tempfile.mkdtemp(prefix="formation-kill-run-")
        try:
            server = Server(SERVER, "--sync-budget-ms", "0", data_dir=data)
            status, headers, body = post(server.port, "/api/v1/simulations", {
                "transform": {"kind": "paper_hexagon"},
                "formation": {"shape": {"kind": "paper_hexagon", "side": 2}},
                "initial": {"positions": [[1.5 * i - 3.0, -4.0] for i in range(6)]},
                "duration": 100000, "sample_interval": 1})  # 2,730 samples a chunk
            self.assertEqual(status, 202, body)
            run_id = json.loads(body)["id"]
            db = sqlite3.connect("file:%s?mode=ro" % os.path.join(data, "formation.sqlite"),
                                 uri=True, timeout=10)
            deadline = time.monotonic() + 60
            chunks = 0
            while chunks < 2 and time.monotonic() < deadline:
                chunks = db.execute("SELECT count(*) FROM trajectory_chunks WHERE id = ?",
                                    (run_id,)).fetchone()[0]
                time.sleep(0.05)
            db.close()
            self.assertGreaterEqual(chunks, 2, "no chunks stored while the run went")
            server.stop(signal.SIGKILL)
            with Server(SERVER, data_dir=data) as again:
                status, _, body = get(again.port, "/api/v1/simulations/" + run_id)
                self.assertEqual(status, 200, body)
                self.assertEqual(json.loads(body)["status"], "interrupted")
                status, _, body = get(again.port, "/api/v1/simulations/%s/trajectory" % run_id)
                self.assertEqual(status, 200, body[:300])
                t = json.loads(body)["t"]
                self.assertGreaterEqual(len(t), 2 * 2730)
                self.assertEqual(t, [float(k) for k in range(len(t))])
        finally:
            shutil.rmtree(data, ignore_errors=True)

    def test_acknowledged_writes_survive_sigkill(self):
        data = tempfile.mkdtemp(prefix="formation-kill-")
        try:
            server = Server(SERVER, data_dir=data)
            acknowledged = {}  # id -> the document the 201 carried
            lock = threading.Lock()
            stop = threading.Event()

            def writer(k):
                side = 1.0 + k
                while not stop.is_set():
                    side += 0.001
                    try:
                        status, _, body = post(server.port, "/api/v1/formations",
                                               {"shape": {"kind": "regular_polygon", "n": 5,
                                                          "side": side}}, timeout=5)
                    except (OSError, http.client.HTTPException):
                        continue  # the server is gone: this write was not acknowledged
                    if status == 201:
                        doc = json.loads(body)
                        with lock:
                            acknowledged[doc["id"]] = doc

            writers = [threading.Thread(target=writer, args=(k,)) for k in range(6)]
            for t in writers:
                t.start()
            time.sleep(2.5)
            code, _ = server.stop(signal.SIGKILL)  # mid-stream: the writers go on
            time.sleep(0.3)
            stop.set()
            for t in writers:
                t.join(timeout=30)
            self.assertEqual(code, -signal.SIGKILL)
            self.assertGreater(len(acknowledged), 50)
            db = sqlite3.connect(os.path.join(data, "formation.sqlite"))
            self.assertEqual(db.execute("PRAGMA integrity_check").fetchall(), [("ok",)])
            db.close()
            with Server(SERVER, data_dir=data) as again:
                lost = []
                for i, doc in acknowledged.items():
                    status, _, body = get(again.port, "/api/v1/formations/" + i)
                    if status != 200 or json.loads(body) != doc:
                        lost.append((i, status))
                self.assertEqual(lost, [], "%d of %d acknowledged writes" % (len(lost),
                                                                           len(acknowledged)))
                # and the store still takes writes
                status, _, body = post(again.port, "/api/v1/formations",
                                       {"shape": {"kind": "paper_hexagon", "side": 2}})
                self.assertEqual(status, 201, body)
        finally:
            shutil.rmtree(data, ignore_errors=True)


def header_only_answer(port, length):
    """The answer to a POST header announcing `length` bytes, none sent."""
    with socket.create_connection(("127.0.0.1", port), timeout=10) as s:
        s.sendall(b"POST /api/v1/formations HTTP/1.1\r\nHost: 127.0.0.1\r\n"
                  b"Content-Type: application/json\r\nContent-Length: %d\r\n\r\n" % length)
        s.settimeout(1.0)
        answer = b""
        try:
            while b"}" not in answer:
                chunk = s.recv(65536)
                if not chunk:
                    break
                answer += chunk
        except socket.timeout:
            pass  # held: the server waits for the body
        return answer.decode(errors="replace")


class Buffered(unittest.TestCase):
    """--max-buffered-bytes: request bodies (from their Content-Length) and
    large responses held by all connections at once."""

    def test_bodies_held_across_connections_count_against_one_limit(self):
        with Server(SERVER, "--max-buffered-bytes", str(1 << 20)) as server:
            # one connection announces 700 kB and sends nothing of it yet
            stalled = socket.create_connection(("127.0.0.1", server.port), timeout=10)
            stalled.sendall(b"POST /api/v1/formations HTTP/1.1\r\nHost: 127.0.0.1\r\n"
                            b"Content-Type: application/json\r\n"
                            b"Content-Length: 700000\r\n\r\n")
            # a second 700 kB body would pass 1 MiB: 503 on its header alone
            # (once the server has read the first one's header)
            deadline = time.monotonic() + 10
            while True:
                answer = header_only_answer(server.port, 700000)
                if answer.startswith("HTTP/1.1 503") or time.monotonic() > deadline:
                    break
                time.sleep(0.1)
            self.assertTrue(answer.startswith("HTTP/1.1 503"), answer)
            self.assertIn("Retry-After: 1", answer)
            self.assertIn("--max-buffered-bytes", answer)
            big = {"points": [[0.5, 0.25]] * 60000}
            small = {"points": [[0.5, 0.25], [1.5, 0.25]]}
            self.assertEqual(post(server.port, "/api/v1/formations", small)[0], 201)
            stalled.close()  # its hold goes with it
            deadline = time.monotonic() + 10
            while True:
                status, _, body = post(server.port, "/api/v1/formations", big)
                if status != 503 or time.monotonic() > deadline:
                    break
                time.sleep(0.1)
            # read whole and judged: too many points, not too many bytes
            self.assertEqual(status, 422, body[:300])
            self.assertIn("/points", body)
            answers_quickly(self, server.port)

    def test_a_response_that_would_pass_it_is_a_503(self):
        with Server(SERVER, "--max-buffered-bytes", str(1 << 20)) as server:
            # the Jacobi transform of n = 200: matrix and inverse, over 1 MiB
            status, headers, body = post(server.port, "/api/v1/transforms",
                                         {"kind": "jacobi", "n": 200})
            self.assertEqual(status, 503, body[:300])
            self.assertIn("--max-buffered-bytes", json.loads(body)["detail"])
            # it was stored, and the answer says where
            self.assertTrue(headers["Location"].startswith("/api/v1/transforms/tr_"), headers)
            status, _, listed = get(server.port, "/api/v1/transforms")
            self.assertEqual([t["id"] for t in json.loads(listed)["items"]],
                             [headers["Location"].rsplit("/", 1)[1]])
            status, _, body = post(server.port, "/api/v1/transforms", {"kind": "jacobi", "n": 20})
            self.assertEqual(status, 201, body[:300])
            # a trajectory sent in pieces holds its largest piece (4 MiB)
            status, headers, body = post(server.port, "/api/v1/simulations", {
                "transform": {"kind": "paper_hexagon"},
                "formation": {"shape": {"kind": "paper_hexagon", "side": 2}},
                "initial": {"positions": [[1.5 * i - 3.0, -4.0] for i in range(6)]},
                "duration": 2, "sample_interval": 0.5})
            self.assertEqual(status, 201, body)
            status, _, body = get(server.port, headers["Location"] + "/trajectory")
            self.assertEqual(status, 503, body)
            answers_quickly(self, server.port)


class StoredDocuments(unittest.TestCase):
    def test_start_up_survives_documents_it_cannot_read(self):
        data = tempfile.mkdtemp(prefix="formation-restart-")
        try:
            with Server(SERVER, data_dir=data) as server:
                status, _, body = post(server.port, "/api/v1/transforms", {"kind": "jacobi", "n": 3})
                self.assertEqual(status, 201, body)
                good = json.loads(body)["id"]
            db = sqlite3.connect(os.path.join(data, "formation.sqlite"))
            deep = "[" * 5000 + "]" * 5000
            rows = [("simulations", "si_broken0000000001", "not json at all", "running"),
                    ("simulations", "si_broken0000000002",
                     '{"status": "running", "deep": %s}' % deep, "running"),
                    ("simulations", "si_broken0000000003", '{"status": 7}', "running"),
                    ("transforms", "tr_broken0000000004", "{", None)]
            db.executemany("INSERT INTO resources(kind, id, body, status) VALUES(?, ?, ?, ?)", rows)
            db.commit()
            db.close()
            with Server(SERVER, data_dir=data) as server:
                answers_quickly(self, server.port)
                status, _, body = get(server.port, "/api/v1/transforms/" + good)
                self.assertEqual(status, 200, body)
                status, _, body = get(server.port, "/api/v1/transforms")
                self.assertEqual(status, 200, body)
                self.assertEqual([t["id"] for t in json.loads(body)["items"]], [good])
                status, headers, body = get(server.port, "/api/v1/simulations/si_broken0000000001")
                self.assertEqual(status, 500, body)
                self.assertEqual(headers["Content-Type"], "application/problem+json")
                code, log = server.stop()
                self.assertEqual(code, 0, log)
                self.assertIn("si_broken0000000001 cannot be read", log)
            # and a third start, after the unreadable ones were passed over once
            with Server(SERVER, data_dir=data) as server:
                answers_quickly(self, server.port)
        finally:
            shutil.rmtree(data, ignore_errors=True)


if __name__ == "__main__":
    SERVER = sys.argv.pop(1)
    unittest.main(verbosity=2)
