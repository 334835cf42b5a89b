#!/usr/bin/python3
"""Hostile requests against the real formation-server (docs/security.md):
malformed and ambiguous HTTP, hostile Host and Origin headers, methods and
media types, invalid UTF-8, hostile JSON, missing and wrong tokens, WebSocket
protocol abuse and exhausted limits. Every case asserts the exact status (an
RFC 9457 problem) or close code, and then that the process is alive and
answers GET /healthz within a second. Raw sockets throughout, for bytes
http.client would never send; Debian's python3-websockets for a few
well-behaved clients. Run: test_hostile.py PATH/TO/formation-server"""
import asyncio
import base64
import contextlib
import http.client
import json
import os
import shutil
import socket
import struct
import sys
import tempfile
import threading
import time
import unittest
import urllib.parse

import websockets

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from server_process import Server as ServerProcess  # noqa: E402

SERVER = None  # path to the binary, from argv
TOKEN = "0123456789abcdef-test-token"
CASES = 0  # cases run, printed at the end
DEATHS = []  # cases after which the server was found dead or silent


class Server(ServerProcess):
    """The shared helper, reading the server's log as bytes: a byte that is
    not UTF-8 becomes a lone surrogate (surrogateescape) instead of ending
    the reader, whose pipe, left unread, would then block the server."""

    def _read_log(self):
        for line in self.proc.stderr.buffer:
            self.log_lines.append(line.decode("utf-8", "surrogateescape"))


def as_bytes(x):
    return x if isinstance(x, bytes) else x.encode("latin-1")


# ---------------------------------------------------------------- raw HTTP

class Reply:
    """One HTTP response as read off the wire."""

    def __init__(self, status=None, reason="", headers=(), body=b"", raw=b"", error=None):
        self.status, self.reason, self.headers, self.body = status, reason, list(headers), body
        self.raw, self.error = raw, error
        self.closed = None  # after the response: did the server close?
        self.extra = b""  # bytes the server sent after the response

    def header(self, name):
        for k, v in self.headers:
            if k.lower() == name.lower():
                return v
        return None

    def __repr__(self):
        if self.status is None:
            return "<no response (%s): %r>" % (self.error, self.raw[:300])
        return "<%s %s %r %r>" % (self.status, self.reason, self.headers, self.body[:400])


class Wire:
    """A client socket with a read buffer; every operation has a timeout."""

    def __init__(self, port, timeout=3.0, rcvbuf=None):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        if rcvbuf:
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
        self.sock.settimeout(timeout)
        self.sock.connect(("127.0.0.1", port))
        self.port = port
        self.buf = b""
        self.timeout = timeout

    def send(self, data):
        data = data.replace(b"$PORT", b"%d" % self.port).replace(b"$OTHER", b"%d" % (self.port ^ 1))
        self.sock.sendall(data)

    def _fill(self):
        chunk = self.sock.recv(65536)
        if not chunk:
            raise EOFError("connection closed")
        self.buf += chunk

    def read_until(self, marker):
        while marker not in self.buf:
            self._fill()
        head, _, self.buf = self.buf.partition(marker)
        return head + marker

    def read_exact(self, n):
        while len(self.buf) < n:
            self._fill()
        out, self.buf = self.buf[:n], self.buf[n:]
        return out

    def read_to_eof(self):
        try:
            while True:
                self._fill()
        except (EOFError, ConnectionResetError):
            pass
        out, self.buf = self.buf, b""
        return out

    def response(self, head=False):
        """Reads one response (skipping 100 Continue); never raises."""
        start = self.buf
        try:
            while True:
                lines = self.read_until(b"\r\n\r\n").decode("latin-1").split("\r\n")
                parts = lines[0].split(" ", 2)
                status = int(parts[1])
                headers = [tuple(x.strip() for x in line.split(":", 1)) for line in lines[1:] if ":" in line]
                if status != 100:
                    break
            reply = Reply(status, parts[2] if len(parts) > 2 else "", headers)
            if head or status in (101, 204, 304):
                return reply
            length = reply.header("Content-Length")
            if length is not None:
                reply.body = self.read_exact(int(length))
            elif (reply.header("Transfer-Encoding") or "").lower() == "chunked":
                body = b""
                while True:
                    size = int(self.read_until(b"\r\n").split(b";")[0], 16)
                    body += self.read_exact(size + 2)[:size]
                    if size == 0:
                        break
                reply.body = body
            else:
                reply.body = self.read_to_eof()
            return reply
        except (OSError, EOFError, ValueError, IndexError) as e:
            return Reply(raw=start + self.buf, error=repr(e))

    def closed_after(self, seconds=1.0):
        """(closed, extra bytes): whether the server closes within seconds."""
        self.sock.settimeout(seconds)
        extra = self.buf
        try:
            while True:
                chunk = self.sock.recv(65536)
                if not chunk:
                    return True, extra
                extra += chunk
        except socket.timeout:
            return False, extra
        except ConnectionResetError:
            return True, extra
        finally:
            self.sock.settimeout(self.timeout)

    def close(self):
        with contextlib.suppress(OSError):
            self.sock.close()


def exchange(port, data, head=False, check_close=False, timeout=3.0):
    """Sends bytes as they are and reads one response."""
    try:
        w = Wire(port, timeout)
    except OSError as e:
        return Reply(error=repr(e))
    try:
        with contextlib.suppress(OSError):  # a server that answers early may stop reading
            w.send(data)
        reply = w.response(head)
        if check_close and reply.status is not None:
            reply.closed, reply.extra = w.closed_after(1.5)
        return reply
    except OSError as e:
        return Reply(error=repr(e))
    finally:
        w.close()


def build(method, target, headers=(), body=None, version="1.1", host="default"):
    """A request as bytes: Host 127.0.0.1:$PORT unless host is given (None:
    none). $PORT (and $OTHER, another port) are replaced as it is sent."""
    lines = [as_bytes(method) + b" " + as_bytes(target) + b" HTTP/" + as_bytes(version)]
    if host == "default":
        lines.append(b"Host: 127.0.0.1:$PORT")
    elif host is not None:
        lines.append(b"Host: " + as_bytes(host))
    for k, v in (headers.items() if isinstance(headers, dict) else headers):
        lines.append(as_bytes(k) + b": " + as_bytes(v))
    if body is not None:
        body = as_bytes(body)
        if not any(as_bytes(k).lower() in (b"content-length", b"transfer-encoding")
                   for k, _ in (headers.items() if isinstance(headers, dict) else headers)):
            lines.append(b"Content-Length: %d" % len(body))
    return b"\r\n".join(lines) + b"\r\n\r\n" + (body or b"")


def pointers(problem):
    out = [e.get("pointer") for e in problem.get("errors", []) if isinstance(e, dict)]
    if "pointer" in problem:
        out.append(problem["pointer"])
    return out


# ---------------------------------------------------------------- WebSocket

WS_KEY = "dGhlIHNhbXBsZSBub25jZQ=="


def ws_request(target, headers=(), host="default"):
    return build("GET", target, [("Upgrade", "websocket"), ("Connection", "Upgrade"),
                                        ("Sec-WebSocket-Key", WS_KEY), ("Sec-WebSocket-Version", "13"),
                                        *(headers.items() if isinstance(headers, dict) else headers)],
                 host=host)


def ws_open(port, target, headers=(), host="default", rcvbuf=None, timeout=5.0):
    """(reply, wire): wire is the open socket after a 101, else None."""
    w = Wire(port, timeout, rcvbuf)
    w.send(ws_request(target, headers, host))
    reply = w.response()
    if reply.status != 101:
        w.close()
        return reply, None
    return reply, w


def client_frame(payload, opcode=0x1, fin=True, masked=True, rsv=0, length=None):
    """A client frame (RFC 6455 §5.2); mask 0 keeps the payload readable.
    length overrides the declared payload length."""
    n = len(payload) if length is None else length
    first = (0x80 if fin else 0) | (rsv << 4) | opcode
    mask_bit = 0x80 if masked else 0
    if n < 126:
        head = struct.pack("!BB", first, mask_bit | n)
    elif n < 65536:
        head = struct.pack("!BBH", first, mask_bit | 126, n)
    else:
        head = struct.pack("!BBQ", first, mask_bit | 127, n)
    return head + (b"\0\0\0\0" if masked else b"") + payload


def ws_read(w, seconds=8.0, keep=True):
    """(messages, close code) to the server's close frame. Text messages are
    parsed as JSON (raw bytes kept when they are not). The code is None when
    the connection ended without a close frame, "timeout" when nothing ended
    it within seconds."""
    deadline = time.monotonic() + seconds
    messages, partial = [], b""
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            return messages, "timeout"
        w.sock.settimeout(left)
        try:
            b0, b1 = w.read_exact(2)
            n = b1 & 0x7F
            if n == 126:
                n = struct.unpack("!H", w.read_exact(2))[0]
            elif n == 127:
                n = struct.unpack("!Q", w.read_exact(8))[0]
            mask = w.read_exact(4) if b1 & 0x80 else None
            payload = w.read_exact(n)
        except socket.timeout:
            return messages, "timeout"
        except (EOFError, ConnectionResetError, BrokenPipeError):
            return messages, None
        if mask:
            payload = bytes(c ^ mask[i % 4] for i, c in enumerate(payload))
        opcode = b0 & 0x0F
        if opcode == 0x8:
            code = struct.unpack("!H", payload[:2])[0] if len(payload) >= 2 else 1005
            with contextlib.suppress(OSError):
                w.send(client_frame(payload[:2], opcode=0x8))
            return messages, code
        if opcode == 0x9:
            with contextlib.suppress(OSError):
                w.send(client_frame(payload, opcode=0xA))
            continue
        if opcode == 0xA:
            continue
        partial += payload
        if b0 & 0x80:
            if keep:
                try:
                    messages.append(json.loads(partial.decode("utf-8")))
                except ValueError:
                    messages.append(partial)
            else:
                messages.append(None)
            partial = b""


def ws_close(w):
    with contextlib.suppress(OSError):
        w.send(client_frame(struct.pack("!H", 1000), opcode=0x8))
    w.close()


def hexagon_run(duration=2.0, sample_interval=0.1, **extra):
    body = {"transform": {"kind": "paper_hexagon"},
            "formation": {"shape": {"kind": "paper_hexagon", "side": 2}},
            "avoidance": {"detection_radius": 1, "avoidance_radius": 0.4},
            "initial": {"positions": [[1.5 * i - 3.75, -4.0] for i in range(6)]},
            "duration": duration, "sample_interval": sample_interval}
    body.update(extra)
    return body


def jdump(x):
    return json.dumps(x).encode()


def nested(depth, leaf=b"0", kind="array"):
    if kind == "array":
        return b"[" * depth + leaf + b"]" * depth
    return b'{"a":' * depth + leaf + b"}" * depth


# ---------------------------------------------------------------- the base

class Hostile(unittest.TestCase):
    """A server per class; every case inside case() is counted, and after it
    the server must be alive and answer /healthz within a second (a dead
    server is restarted so the cases after it still mean something)."""
    FLAGS = ()
    TOKEN = None
    server = None

    @classmethod
    def setUpClass(cls):
        cls.start()

    @classmethod
    def start(cls):
        cls.server = Server(SERVER, *cls.FLAGS, token=cls.TOKEN)
        cls.port = cls.server.port
        cls.fixtures()

    @classmethod
    def fixtures(cls):
        pass

    @classmethod
    def tearDownClass(cls):
        if cls.server:
            cls.server.stop()

    def auth(self):
        return self.server.auth()

    def liveness(self):
        """None, or what is wrong (the server is restarted if it is)."""
        if not self.server.running():
            problem = "the server died (exit %s)" % self.server.proc.poll()
        else:
            begin = time.monotonic()
            try:
                conn = http.client.HTTPConnection("127.0.0.1", self.port, timeout=1.0)
                conn.request("GET", "/healthz")
                r = conn.getresponse()
                r.read()
                conn.close()
                elapsed = time.monotonic() - begin
                if r.status == 200 and elapsed < 1.0:
                    return None
                problem = "GET /healthz: %d after %.2f s" % (r.status, elapsed)
            except (OSError, http.client.HTTPException) as e:
                problem = "GET /healthz failed: %r" % e
        type(self).server.stop()
        type(self).start()
        return problem

    @contextlib.contextmanager
    def case(self, name):
        global CASES
        CASES += 1
        with self.subTest(case=name):
            try:
                yield
            finally:
                trouble = self.liveness()
                if trouble:
                    DEATHS.append("%s: %s" % (name, trouble))
            if trouble:
                self.fail("after the case: " + trouble)

    # -- assertions

    def assertProblem(self, reply, status):
        """The exact status and an RFC 9457 body; returns the problem."""
        self.assertEqual(reply.status, status, reply)
        media = (reply.header("Content-Type") or "").split(";")[0].strip().lower()
        self.assertEqual(media, "application/problem+json", reply)
        problem = json.loads(reply.body.decode("utf-8"))  # strict: valid UTF-8 or a failure
        self.assertProblemObject(problem, status)
        return problem

    def assertProblemObject(self, problem, status):
        self.assertIsInstance(problem, dict, problem)
        self.assertIsInstance(problem.get("type"), str, problem)
        self.assertTrue(problem["type"].startswith("urn:formation:problem:"), problem)
        self.assertIsInstance(problem.get("title"), str, problem)
        self.assertTrue(problem["title"], problem)
        self.assertEqual(problem.get("status"), status, problem)
        self.assertIsInstance(problem.get("detail"), str, problem)

    def assertWsError(self, message, status):
        self.assertIsInstance(message, dict, message)
        self.assertEqual(message.get("type"), "error", message)
        self.assertProblemObject(message.get("problem"), status)
        return message["problem"]

    def send(self, data, **kw):
        return exchange(self.port, data, **kw)

    def call(self, method, target, headers=(), body=None, **kw):
        headers = list(headers.items() if isinstance(headers, dict) else headers)
        headers += list(self.auth().items())
        return self.send(build(method, target, headers, body), **kw)

    def post_json(self, path, body, content_type="application/json", timeout=3.0):
        return self.call("POST", path, {"Content-Type": content_type}, as_bytes(body), timeout=timeout)


def run_table(test, table, check):
    for row in table:
        with test.case(row[0]):
            check(*row[1:])


# ---------------------------------------------------------------- framing

class FramingTest(Hostile):
    """RFC 9112 §6: transfer codings, lengths, and bytes that are not HTTP."""
    FLAGS = ("--max-body", "65536", "--max-header", "4096")

    def raw_table(self, table):
        def check(data, status, must_close=False):
            reply = self.send(data, check_close=must_close)
            self.assertProblem(reply, status)
            if must_close:
                self.assertTrue(reply.closed, "the connection stayed open")
                self.assertEqual(reply.extra, b"", "a second response followed")
        run_table(self, table, check)

    def test_transfer_encoding(self):
        post = b"POST /api/v1/transforms HTTP/1.1\r\nHost: 127.0.0.1:$PORT\r\nContent-Type: application/json\r\n"
        get = b"GET /healthz HTTP/1.1\r\nHost: 127.0.0.1:$PORT\r\n"
        chunked_body = b"\r\n5\r\n{\"a\":\r\n0\r\n\r\n"
        self.raw_table([
            ("TE gzip on a GET", get + b"Transfer-Encoding: gzip\r\n\r\n", 400, True),
            ("TE identity", get + b"Transfer-Encoding: identity\r\n\r\n", 400, True),
            ("TE chunked then gzip (final not chunked)",
             post + b"Transfer-Encoding: chunked, gzip\r\n" + chunked_body, 400, True),
            ("TE chunked and gzip on two lines (final not chunked)",
             post + b"Transfer-Encoding: chunked\r\nTransfer-Encoding: gzip\r\n" + chunked_body, 400, True),
            ("TE xchunked (not a coding we know)", post + b"Transfer-Encoding: xchunked\r\n" + chunked_body,
             400, True),
            ("TE empty value", get + b"Transfer-Encoding: \r\n\r\n", 400, True),
            ("TE of commas only", get + b"Transfer-Encoding: , ,\r\n\r\n", 400, True),
            ("TE chunked, chunked", post + b"Transfer-Encoding: chunked, chunked\r\n" + chunked_body, 400),
            ("TE chunked on two lines",
             post + b"Transfer-Encoding: chunked\r\nTransfer-Encoding: chunked\r\n" + chunked_body, 400),
            ("TE chunked on HTTP/1.0",
             post.replace(b"HTTP/1.1", b"HTTP/1.0") + b"Transfer-Encoding: chunked\r\n" + chunked_body, 400, True),
            ("TE gzip on an HTTP/1.0 GET",
             get.replace(b"HTTP/1.1", b"HTTP/1.0") + b"Transfer-Encoding: gzip\r\n\r\n", 400, True),
            ("TE gzip, chunked", post + b"Transfer-Encoding: gzip, chunked\r\n" + chunked_body, 501),
            ("TE deflate, chunked", post + b"Transfer-Encoding: deflate, chunked\r\n" + chunked_body, 501),
            ("TE gzip and chunked on two lines",
             post + b"Transfer-Encoding: gzip\r\nTransfer-Encoding: chunked\r\n" + chunked_body, 501),
            ("TE in upper case: GZIP, Chunked",
             post + b"Transfer-Encoding: GZIP, Chunked\r\n" + chunked_body, 501),
        ])

    def test_smuggled_request_after_a_non_chunked_coding_is_not_run(self):
        # Were the body ignored, "GET /api/v1/transforms" would be answered as
        # a second request (the desync behind a proxy).
        smuggled = b"GET /api/v1/nothing-smuggled HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n"
        data = b"GET /healthz HTTP/1.1\r\nHost: 127.0.0.1:$PORT\r\nTransfer-Encoding: gzip\r\n\r\n" + smuggled
        with self.case("smuggled request in the body of a TE gzip GET"):
            reply = self.send(data, check_close=True)
            self.assertProblem(reply, 400)
            self.assertTrue(reply.closed)
            self.assertNotIn(b"HTTP/1.1", reply.extra)
        data = (b"POST /healthz HTTP/1.1\r\nHost: 127.0.0.1:$PORT\r\nContent-Length: %d\r\n"
                b"Transfer-Encoding: chunked\r\n\r\n0\r\n\r\n" % (len(smuggled) + 5) + smuggled)
        with self.case("smuggled request behind Content-Length and Transfer-Encoding"):
            reply = self.send(data, check_close=True)
            self.assertProblem(reply, 400)
            self.assertNotIn(b"HTTP/1.1", reply.extra)

    def test_content_length(self):
        post = b"POST /api/v1/transforms HTTP/1.1\r\nHost: 127.0.0.1:$PORT\r\nContent-Type: application/json\r\n"
        self.raw_table([
            ("Content-Length and Transfer-Encoding",
             post + b"Content-Length: 5\r\nTransfer-Encoding: chunked\r\n\r\n0\r\n\r\n", 400),
            ("Transfer-Encoding then Content-Length",
             post + b"Transfer-Encoding: chunked\r\nContent-Length: 5\r\n\r\n0\r\n\r\n", 400),
            ("two different Content-Lengths", post + b"Content-Length: 2\r\nContent-Length: 3\r\n\r\n{}x", 400),
            ("a Content-Length list 2, 3", post + b"Content-Length: 2, 3\r\n\r\n{}x", 400),
            ("negative Content-Length", post + b"Content-Length: -1\r\n\r\n{}", 400),
            ("Content-Length not a number", post + b"Content-Length: abc\r\n\r\n{}", 400),
            ("Content-Length overflowing 64 bits",
             post + b"Content-Length: 99999999999999999999999\r\n\r\n{}", 400),
            ("Content-Length with a plus sign", post + b"Content-Length: +2\r\n\r\n{}", 400),
            ("Content-Length in hex", post + b"Content-Length: 0x2\r\n\r\n{}", 400),
            ("POST without a length", post + b"\r\n", 411),
            ("Content-Length over --max-body", post + b"Content-Length: 1000000\r\n\r\n{", 413),
            ("Expect 100-continue over --max-body",
             post + b"Content-Length: 1000000\r\nExpect: 100-continue\r\n\r\n", 413),
        ])

    def test_chunked_bodies(self):
        post = (b"POST /api/v1/transforms HTTP/1.1\r\nHost: 127.0.0.1:$PORT\r\nContent-Type: application/json\r\n"
                b"Transfer-Encoding: chunked\r\n\r\n")
        many = b"".join(b"1000\r\n" + b" " * 4096 + b"\r\n" for _ in range(20)) + b"0\r\n\r\n"
        self.raw_table([
            ("chunk size not hex", post + b"zz\r\n{}\r\n0\r\n\r\n", 400),
            ("chunk size overflowing 64 bits", post + b"fffffffffffffffffffff\r\n{}\r\n0\r\n\r\n", 400),
            ("chunk data longer than its size", post + b"2\r\n{}xxxx\r\n0\r\n\r\n", 400),
            ("chunked body over --max-body", post + many, 413),
        ])

    def test_header_limits_and_garbage(self):
        get = b"GET /healthz HTTP/1.1\r\nHost: 127.0.0.1:$PORT\r\n"
        self.raw_table([
            ("one header field over --max-header",
             get + b"X-Pad: " + b"y" * 8000 + b"\r\n\r\n", 431),
            ("many small fields over --max-header",
             get + b"".join(b"X-%d: y\r\n" % i for i in range(1000)) + b"\r\n", 431),
            ("a request target over --max-header",
             b"GET /" + b"a" * 6000 + b" HTTP/1.1\r\nHost: 127.0.0.1:$PORT\r\n\r\n", 431),
            ("bare LF line endings", b"GET /healthz HTTP/1.1\nHost: 127.0.0.1:$PORT\n\n", 400),
            ("a space inside a field name", get + b"Bad Name: x\r\n\r\n", 400),
            ("a field line without a colon", get + b"nocolon\r\n\r\n", 400),
            ("a NUL in a field value", get + b"X-A: a\x00b\r\n\r\n", 400),
            ("a request line without a version", b"GET /healthz\r\nHost: 127.0.0.1:$PORT\r\n\r\n", 400),
            ("a version that is not HTTP/1.x", b"GET /healthz HTTP/1.x\r\nHost: 127.0.0.1:$PORT\r\n\r\n", 400),
            ("two spaces in the request line", b"GET  /healthz HTTP/1.1\r\nHost: 127.0.0.1:$PORT\r\n\r\n", 400),
            ("not HTTP at all", b"NOT HTTP AT ALL\r\n\r\n", 400),
            ("binary garbage", bytes(range(256)) + b"\r\n\r\n", 400),
        ])


# ---------------------------------------------------------------- Host

class HostTest(Hostile):
    """RFC 9112 §3.2, then the allow-list (--allow-host: loopback names and
    the bound address by default); refusals here come before routing."""

    def test_host_framing(self):
        def check(data, status):
            reply = self.send(data)
            if status == 200:
                self.assertEqual(reply.status, 200, reply)
            else:
                self.assertProblem(reply, status)
        run_table(self, [
            ("two Host fields", build("GET", "/healthz", [("Host", "127.0.0.1:$PORT")]), 400),
            ("two identical Host fields",
             b"GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\nHost: 127.0.0.1\r\n\r\n", 400),
            ("two Host fields on HTTP/1.0", build("GET", "/healthz", [("Host", "localhost")], version="1.0"), 400),
            ("no Host on HTTP/1.1", build("GET", "/healthz", host=None), 400),
            ("no Host on HTTP/1.0 is fine", build("GET", "/healthz", host=None, version="1.0"), 200),
            ("a Host with a space", build("GET", "/healthz", host="a b"), 400),
            ("a Host with a port that is not a number", build("GET", "/healthz", host="127.0.0.1:abc"), 400),
            ("a Host with an unclosed IPv6 literal", build("GET", "/healthz", host="[::1"), 400),
            ("a Host with a seven-digit port", build("GET", "/healthz", host="127.0.0.1:1234567"), 400),
            ("a Host that is only a port", build("GET", "/healthz", host=":80"), 400),
            ("a Host with a path", build("GET", "/healthz", host="127.0.0.1/api"), 400),
            ("a Host with user info", build("GET", "/healthz", host="user@127.0.0.1"), 400),
            ("a Host of invalid UTF-8", build("GET", "/healthz", host=b"\xff\xfe"), 400),
            ("an absolute-form target names the host (Host: evil.example)",
             build("GET", "http://127.0.0.1:$PORT/healthz", host="evil.example"), 200),
            ("an absolute-form target naming another host",
             build("GET", "http://evil.example/healthz"), 421),
            ("an absolute-form target with a malformed authority",
             build("GET", "http://[zz/healthz"), 400),
            ("an ftp:// target", build("GET", "ftp://127.0.0.1/healthz"), 400),
            ("a target without its leading slash", build("GET", "healthz"), 400),
        ], check)

    def test_allow_list(self):
        def check(method, target, host, status, body=None):
            headers = [("Content-Type", "application/json")] if body else []
            reply = self.send(build(method, target, headers, body, host=host))
            if status == 200:
                self.assertEqual(reply.status, 200, reply)
            else:
                self.assertProblem(reply, status)
        run_table(self, [
            ("Host evil.example (DNS rebinding)", "GET", "/api/v1/transforms", "evil.example", 421),
            ("Host evil.example with the server's port", "GET", "/api/v1/transforms", "evil.example:$PORT", 421),
            ("Host 127.0.0.1.evil.example", "GET", "/healthz", "127.0.0.1.evil.example", 421),
            ("Host localhost.evil.example", "GET", "/healthz", "localhost.evil.example:$PORT", 421),
            ("Host 127.0.0.2", "GET", "/healthz", "127.0.0.2:$PORT", 421),
            ("Host 2130706433 (127.0.0.1 as one number)", "GET", "/healthz", "2130706433", 421),
            ("Host 0x7f000001", "GET", "/healthz", "0x7f000001", 421),
            ("POST from a rebound page", "POST", "/api/v1/transforms", "evil.example:$PORT", 421,
             jdump({"kind": "jacobi", "n": 3})),
            ("Host LOCALHOST (names are case-insensitive)", "GET", "/healthz", "LOCALHOST:$PORT", 200),
            ("Host [::1]", "GET", "/healthz", "[::1]:$PORT", 200),
        ], check)

    def test_websocket_upgrades_check_the_host_too(self):
        for name, host, origin in [
                ("WebSocket upgrade with Host evil.example", "evil.example:$PORT", None),
                ("WebSocket from a rebound page (Origin = Host = evil)", "evil.example:$PORT",
                 "http://evil.example:$PORT")]:
            with self.case(name):
                headers = [("Origin", origin)] if origin else []
                reply, w = ws_open(self.port, "/api/v1/stream", headers, host=host)
                if w:
                    ws_close(w)
                self.assertProblem(reply, 421)


# ---------------------------------------------------------------- methods

class MethodsTest(Hostile):
    """501 for methods implemented nowhere; 405 with Allow for a known path's
    other methods."""

    def test_not_implemented(self):
        def check(data):
            self.assertProblem(self.send(data), 501)
        run_table(self, [
            ("TRACE /healthz", build("TRACE", "/healthz")),
            ("TRACE /api/v1/transforms", build("TRACE", "/api/v1/transforms")),
            ("CONNECT to the server itself", build("CONNECT", "127.0.0.1:$PORT")),
            ("PATCH /api/v1/transforms", build("PATCH", "/api/v1/transforms",
                                               {"Content-Type": "application/json"}, b"{}")),
            ("PUT /api/v1/transforms/tr_x", build("PUT", "/api/v1/transforms/tr_x",
                                                  {"Content-Type": "application/json"}, b"{}")),
            ("BREW /coffee", build("BREW", "/coffee")),
            ("lower-case get (methods are case-sensitive)", build("get", "/healthz")),
            ("PROPFIND /", build("PROPFIND", "/")),
            ("M-SEARCH *", build("M-SEARCH", "*")),
            ("an unknown method on an unknown path", build("FROB", "/api/v1/nothing")),
        ], check)

    def test_invalid_method_token(self):
        with self.case("a method with a character outside tchar"):
            self.assertProblem(self.send(build("G@T", "/healthz")), 400)

    def test_method_not_allowed(self):
        def check(method, target, allowed):
            body = b"{not json" if method == "POST" else None
            headers = {"Content-Type": "application/json"} if body else {}
            reply = self.send(build(method, target, headers, body))
            self.assertProblem(reply, 405)
            allow = {m.strip() for m in (reply.header("Allow") or "").split(",") if m.strip()}
            self.assertTrue(set(allowed) <= allow, (allowed, reply.header("Allow")))
            self.assertNotIn(method, allow)
        run_table(self, [
            ("DELETE /api/v1/transforms", "DELETE", "/api/v1/transforms", ["GET", "POST"]),
            ("POST /healthz (the invalid body is never parsed)", "POST", "/healthz", ["GET"]),
            ("POST /readyz", "POST", "/readyz", ["GET"]),
            ("DELETE /metrics", "DELETE", "/metrics", ["GET"]),
            ("POST /api/v1/openapi.json", "POST", "/api/v1/openapi.json", ["GET"]),
            ("POST /api/v1/transforms/{id}", "POST", "/api/v1/transforms/tr_x", ["GET", "DELETE"]),
            ("DELETE /api/v1/formations/{id}", "DELETE", "/api/v1/formations/fo_x", ["GET"]),
            ("DELETE /api/v1/stabilizers/{id}", "DELETE", "/api/v1/stabilizers/st_x", ["GET"]),
            ("GET /api/v1/potential", "GET", "/api/v1/potential", ["POST"]),
            ("POST /api/v1/simulations/{id}/trajectory", "POST", "/api/v1/simulations/si_x/trajectory", ["GET"]),
            ("DELETE /api/v1/simulations/{id}/plot.svg", "DELETE", "/api/v1/simulations/si_x/plot.svg", ["GET"]),
        ], check)


# ---------------------------------------------------------------- media types

class MediaTest(Hostile):
    """application/json matched case-insensitively, parameters allowed;
    anything else is 415."""

    def test_media_types(self):
        body = jdump({"kind": "jacobi", "n": 3})
        def check(content_type, status):
            headers = [("Content-Type", content_type)] if content_type is not None else []
            reply = self.call("POST", "/api/v1/transforms", headers, body)
            if status == 201:
                self.assertEqual(reply.status, 201, reply)
            else:
                self.assertProblem(reply, status)
        run_table(self, [
            ("APPLICATION/JSON", "APPLICATION/JSON", 201),
            ("application/json ;charset=utf-8", "application/json ;charset=utf-8", 201),
            ('Application/Json; charset="UTF-8"', 'Application/Json; charset="UTF-8"', 201),
            ("text/plain", "text/plain", 415),
            ("application/xml", "application/xml", 415),
            ("application/jsonp (a prefix match would take it)", "application/jsonp", 415),
            ("application/json-patch+json", "application/json-patch+json", 415),
            ("text/json", "text/json", 415),
            ("application/x-www-form-urlencoded (a browser form)", "application/x-www-form-urlencoded", 415),
            ("multipart/form-data", "multipart/form-data; boundary=x", 415),
            ("a bare json", "json", 415),
            ("application/ without a subtype", "application/", 415),
            ("*/*", "*/*", 415),
            ("no Content-Type at all", None, 415),
            ("application/json followed by invalid UTF-8", b"application/json\xff", 415),
            ("a Content-Type of invalid UTF-8", b"\xc3\x28/json", 415),
        ], check)


# ---------------------------------------------------------------- UTF-8

class Utf8Test(Hostile):
    """Invalid UTF-8 wherever a problem may echo the client's text: the
    answer is a valid JSON problem and the server lives."""

    @classmethod
    def fixtures(cls):
        reply = exchange(cls.port, build("POST", "/api/v1/simulations",
                                         {"Content-Type": "application/json"}, jdump(hexagon_run())))
        cls.sid = json.loads(reply.body)["id"] if reply.status == 201 else "si_missing"

    def test_invalid_utf8_in_the_target(self):
        def check(method, target, status):
            self.assertProblem(self.call(method, target), status)
        run_table(self, [
            ("limit=%ff", "GET", "/api/v1/transforms?limit=%ff", 400),
            ("limit= a raw 0xff byte", "GET", b"/api/v1/transforms?limit=\xff", 400),
            ("limit=%c3%28 (invalid two-byte sequence)", "GET", "/api/v1/transforms?limit=%c3%28", 400),
            ("a transform id %ff", "GET", "/api/v1/transforms/tr_%ff", 404),
            ("a transform id of raw bytes 0xff 0xfe", "GET", b"/api/v1/transforms/\xff\xfe", 404),
            ("an unknown path ending in %c3%28", "GET", "/api/v1/nothing%c3%28", 404),
            ("a simulation id of a UTF-16 surrogate (%ed%a0%80)", "GET", "/api/v1/simulations/%ed%a0%80", 404),
            ("a simulation id of an overlong slash (%c0%af)", "GET", "/api/v1/simulations/%c0%af", 404),
            ("a formation id of a five-byte sequence", "GET", "/api/v1/formations/%f8%88%80%80%80", 404),
            ("a stabilizer id of NUL and ESC", "GET", "/api/v1/stabilizers/%00%1b[31m", 404),
            ("DELETE of a simulation id %ff", "DELETE", "/api/v1/simulations/%ff", 404),
            ("the trajectory of a simulation id %fe", "GET", "/api/v1/simulations/%fe/trajectory", 404),
            ("a static path %ff", "GET", "/%ff", 404),
        ], check)

    def test_invalid_utf8_in_a_query_of_a_stored_run(self):
        with self.case("trajectory ?format=%ff"):
            self.assertProblem(self.call("GET", "/api/v1/simulations/%s/trajectory?format=%%ff" % self.sid), 400)

    def test_invalid_utf8_in_bodies(self):
        def check(path, body, status):
            self.assertProblem(self.post_json(path, body), status)
        run_table(self, [
            ("a raw 0xff inside a JSON string", "/api/v1/transforms", b'{"kind":"jacobi\xff","n":3}', 400),
            ("an overlong encoding inside a JSON string", "/api/v1/transforms", b'{"kind":"\xc0\xaf"}', 400),
            ("a lone high surrogate escape", "/api/v1/transforms", b'{"kind":"\\ud800"}', 400),
            ("a lone low surrogate escape in a name", "/api/v1/transforms",
             b'{"kind":"jacobi","n":3,"name":"\\udc00"}', 400),
            ("a raw 0xff as a key", "/api/v1/formations", b'{"\xff":1}', 400),
            ("NUL and ESC in an echoed id (valid JSON)", "/api/v1/stabilizers",
             b'{"transform_id":"tr_\\u0000\\u001b[31m"}', 422),
        ], check)

    def test_invalid_utf8_in_websocket_queries(self):
        def check(target, status):
            reply, w = ws_open(self.port, target)
            if w:
                ws_close(w)
            self.assertProblem(reply, status)
        run_table(self, [
            ("replay ?speed=%ff", "/api/v1/simulations/%s/stream?speed=%%ff" % self.sid, 400),
            ("replay ?fps=%c3%28", "/api/v1/simulations/%s/stream?fps=%%c3%%28" % self.sid, 400),
            ("foxglove ?start=%ff", "/foxglove?start=%ff", 400),
            ("foxglove replay ?speed=%fe", "/foxglove?simulation=%s&speed=%%fe" % self.sid, 400),
        ], check)
        with self.case("replay of a simulation id %ff (error message, then 1008)"):
            reply, w = ws_open(self.port, "/api/v1/simulations/%ff/stream")
            self.assertEqual(reply.status, 101, reply)
            messages, code = ws_read(w)
            w.close()
            self.assertWsError(messages[-1], 404)
            self.assertEqual(code, 1008)

    def test_invalid_utf8_reaches_the_access_log_only_as_utf8(self):
        with self.case("raw 0xff 0xfe in a target, then the access log line"):
            marker = "hostile-log-%d" % time.monotonic_ns()
            self.assertProblem(self.call("GET", b"/api/v1/transforms/" + marker.encode() + b"\xff\xfe"), 404)
            deadline = time.monotonic() + 5  # the log is flushed every second
            lines = []
            while not lines and time.monotonic() < deadline:
                time.sleep(0.1)
                lines = [line for line in self.server.log().splitlines() if marker in line]
            self.assertTrue(lines, "no access log line for the request")
            # bytes that are not UTF-8 were read as lone surrogates
            self.assertFalse([c for c in lines[0] if 0xDC80 <= ord(c) <= 0xDCFF], ascii(lines[0]))

    def test_invalid_utf8_in_an_origin(self):
        with self.case("an Origin of invalid UTF-8"):
            reply, w = ws_open(self.port, "/api/v1/stream", [("Origin", b"http://\xff\xfe.example")])
            if w:
                ws_close(w)
            self.assertProblem(reply, 403)


# ---------------------------------------------------------------- JSON

class JsonTest(Hostile):
    """Depth (--max-json-depth, 64 by default), unknown fields, integers,
    matrices (--max-agents, 1000 by default), JSON that is not JSON."""

    def test_depth(self):
        base = b'{"kind":"jacobi","n":3,"extra":'
        sum_depth = 50000
        scale = b'{"kind":"sum","terms":[' * sum_depth + b"1" + b"]}" * sum_depth
        # A server without a depth limit may recurse for many seconds before
        # its stack overflows: the long wait keeps that crash in its own case.
        def check(path, body, status):
            self.assertProblem(self.post_json(path, body, timeout=60), status)
        run_table(self, [
            ("100 nested arrays in an unknown field", "/api/v1/transforms", base + nested(100) + b"}", 400),
            ("2,000 nested arrays in an unknown field", "/api/v1/transforms",
             base + nested(2000) + b"}", 400),
            ("100,000 nested arrays in an unknown field", "/api/v1/transforms", base + nested(100000) + b"}", 400),
            ("100,000 nested objects in an unknown field", "/api/v1/transforms",
             base + nested(100000, kind="object") + b"}", 400),
            ("100,000 nested arrays as the whole body", "/api/v1/transforms", nested(100000), 400),
            ("100,000 opening brackets, never closed", "/api/v1/transforms", b"[" * 100000, 400),
            ("a sum time function nested 50,000 deep", "/api/v1/formations",
             b'{"shape":{"kind":"paper_hexagon","side":2},"scale":' + scale + b"}", 400),
            ("a sum time function nested 100 deep", "/api/v1/formations",
             b'{"shape":{"kind":"paper_hexagon","side":2},"scale":' + b'{"kind":"sum","terms":[' * 100 + b"1"
             + b"]}" * 100 + b"}", 400),
            ("100,000 nested arrays in a matrix", "/api/v1/transforms",
             b'{"kind":"matrix","matrix":' + nested(100000) + b"}", 400),
            ("100,000 nested arrays as a simulation's initial positions", "/api/v1/simulations",
             b'{"transform":{"kind":"paper_hexagon"},"formation":{"shape":{"kind":"paper_hexagon","side":2}},'
             b'"initial":{"positions":' + nested(100000) + b'},"duration":2,"sample_interval":0.1}', 400),
        ], check)
        with self.case("40 nested arrays in an unknown field: under the limit, so a 422"):
            problem = self.assertProblem(self.post_json("/api/v1/transforms", base + nested(40) + b"}"), 422)
            self.assertEqual(pointers(problem), ["/extra"])

    def test_unknown_fields(self):
        sim = hexagon_run()
        def with_extra(body, path, key, value=1):
            body = json.loads(json.dumps(body))
            target = body
            for k in path:
                target = target[k]
            target[key] = value
            return body
        potential = {"transform": {"kind": "paper_hexagon"},
                     "positions": [[1.5 * i - 3.75, -4.0] for i in range(6)],
                     "avoidance": {"detection_radius": 2, "avoidance_radius": 0.4}}
        table = [
            ("an unknown top-level field", "/api/v1/transforms", {"kind": "jacobi", "n": 3, "colour": "red"},
             ["/colour"]),
            ("two unknown fields", "/api/v1/transforms", {"kind": "jacobi", "n": 3, "a": 1, "b": [2]},
             ["/a", "/b"]),
            ("an unknown field named with a slash", "/api/v1/transforms", {"kind": "jacobi", "n": 3, "a/b": 1},
             ["/a~1b"]),
            ("an unknown field named with a tilde", "/api/v1/transforms", {"kind": "jacobi", "n": 3, "m~n": 1},
             ["/m~0n"]),
            ("an unknown field with an empty name", "/api/v1/transforms", {"kind": "jacobi", "n": 3, "": 1},
             ["/"]),
            ("an unknown field named in Unicode", "/api/v1/transforms", {"kind": "jacobi", "n": 3, "größe": 1},
             ["/größe"]),
            ("a 200 KB unknown field", "/api/v1/transforms",
             {"kind": "jacobi", "n": 3, "pad": "x" * 200000}, ["/pad"]),
            ("an unknown field in a formation's shape", "/api/v1/formations",
             {"shape": {"kind": "paper_hexagon", "side": 2, "sides": 7}}, ["/shape/sides"]),
            ("an unknown field in a time function", "/api/v1/formations",
             {"shape": {"kind": "paper_hexagon", "side": 2}, "rotation": {"kind": "constant", "value": 1, "x": 1}},
             ["/rotation/x"]),
            ("an unknown field in a simulation's inline transform", "/api/v1/simulations",
             with_extra(sim, ["transform"], "hidden"), ["/transform/hidden"]),
            ("an unknown field in a simulation's avoidance", "/api/v1/simulations",
             with_extra(sim, ["avoidance"], "radius"), ["/avoidance/radius"]),
            ("an unknown field in a simulation's initial state", "/api/v1/simulations",
             with_extra(sim, ["initial"], "velocity"), ["/initial/velocity"]),
            ("an unknown field at a simulation's top", "/api/v1/simulations", with_extra(sim, [], "note"),
             ["/note"]),
            ("an unknown field in a stabilizer request", "/api/v1/stabilizers",
             {"transform": {"kind": "paper_hexagon"}, "rate": 1, "turbo": True}, ["/turbo"]),
            ("an unknown field in a verify request", "/api/v1/stabilizers/verify",
             {"transform": {"kind": "paper_hexagon"}, "d": [1] * 6, "strict": True}, ["/strict"]),
            ("an unknown field in a potential request", "/api/v1/potential",
             with_extra(potential, ["avoidance"], "margin"), ["/avoidance/margin"]),
            ("200 unknown fields: one pointer each", "/api/v1/transforms",
             dict({"kind": "jacobi", "n": 3}, **{"u%d" % i: i for i in range(200)}),
             ["/u%d" % i for i in range(200)]),
        ]
        def check(path, body, expected):
            problem = self.assertProblem(self.post_json(path, jdump(body)), 422)
            self.assertEqual(sorted(p for p in pointers(problem) if p is not None), sorted(expected), problem)
        run_table(self, table, check)

    def test_integers(self):
        sim = hexagon_run(initial={"random": {"seed": 1, "radius": 5}})
        def seed(value):
            body = json.loads(json.dumps(sim))
            body["initial"]["random"]["seed"] = value
            return body
        def check(path, body, pointer):
            raw = body if isinstance(body, bytes) else jdump(body)
            problem = self.assertProblem(self.post_json(path, raw), 422)
            self.assertIn(pointer, pointers(problem), problem)
        run_table(self, [
            ('"n": 6.7', "/api/v1/transforms", {"kind": "jacobi", "n": 6.7}, "/n"),
            ('"n": true', "/api/v1/transforms", {"kind": "jacobi", "n": True}, "/n"),
            ('"n": 3e9', "/api/v1/transforms", b'{"kind":"jacobi","n":3e9}', "/n"),
            ('"n": 3000000000', "/api/v1/transforms", {"kind": "jacobi", "n": 3000000000}, "/n"),
            ('"n": 9007199254740993', "/api/v1/transforms", {"kind": "jacobi", "n": 9007199254740993}, "/n"),
            ('"n": -18446744073709551617', "/api/v1/transforms",
             b'{"kind":"jacobi","n":-18446744073709551617}', "/n"),
            ('"n": "6"', "/api/v1/transforms", {"kind": "jacobi", "n": "6"}, "/n"),
            ('"n": null', "/api/v1/transforms", {"kind": "jacobi", "n": None}, "/n"),
            ('an order entry 1.5', "/api/v1/transforms", {"kind": "jacobi", "n": 3, "order": [0, 1.5, 2]},
             "/order/1"),
            ('a polygon "n": 6.5', "/api/v1/formations", {"shape": {"kind": "regular_polygon", "n": 6.5}},
             "/shape/n"),
            ('a polygon "n": 1e9', "/api/v1/formations", {"shape": {"kind": "regular_polygon", "n": 1000000000}},
             "/shape/n"),
            ('a seed 1.5', "/api/v1/simulations", seed(1.5), "/initial/random/seed"),
            ('a seed -1', "/api/v1/simulations", seed(-1), "/initial/random/seed"),
            ('a seed false', "/api/v1/simulations", seed(False), "/initial/random/seed"),
        ], check)

    def test_matrices(self):
        first_row = b"[" + b",".join([b"1"] * 1000) + b"]"
        ragged_flood = b'{"kind":"matrix","matrix":[' + first_row + b",[]" * 2000000 + b"]}"
        def check(body, pointer_prefix):
            raw = body if isinstance(body, bytes) else jdump(body)
            rss_before = self.rss_kib()
            problem = self.assertProblem(self.post_json("/api/v1/transforms", raw, timeout=30), 422)
            self.assertTrue(any(p and p.startswith(pointer_prefix) for p in pointers(problem)), problem)
            # no allocation of rows × (widest row): 2 M × 1000 complex numbers
            # would be 32 GB; the parsed document itself is some 100 MB
            self.assertLess(self.rss_kib() - rss_before, 400 * 1024)
        run_table(self, [
            ("a ragged matrix", {"kind": "matrix", "matrix": [[1, 0], [0]]}, "/matrix"),
            ("a matrix of empty rows", {"kind": "matrix", "matrix": [[], []]}, "/matrix"),
            ("an empty matrix", {"kind": "matrix", "matrix": []}, "/matrix"),
            ("a matrix that is not square", {"kind": "matrix", "matrix": [[1, 0, 0], [0, 1, 0]]}, "/matrix"),
            ("a matrix entry of three numbers", {"kind": "matrix", "matrix": [[[1, 0, 5], 0], [0, 1]]},
             "/matrix/0/0"),
            ("a matrix entry that is a string", {"kind": "matrix", "matrix": [[1, "x"], [0, 1]]}, "/matrix/0/1"),
            ("a matrix entry null", {"kind": "matrix", "matrix": [[1, 0], [None, 1]]}, "/matrix/1/0"),
            ("a matrix row that is a number", {"kind": "matrix", "matrix": [1, 2]}, "/matrix"),
            ("1001 rows (over --max-agents)", {"kind": "matrix", "matrix": [[1]] * 1001}, "/matrix"),
            ("a first row 1001 wide (over --max-agents)", {"kind": "matrix", "matrix": [[1] * 1001, [1]]},
             "/matrix"),
            ("a 1000-wide first row, then 2,000,000 empty rows", ragged_flood, "/matrix"),
        ], check)

    def rss_kib(self):
        with open("/proc/%d/status" % self.server.proc.pid) as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
        raise KeyError("VmRSS")

    def test_not_json(self):
        def check(body):
            self.assertProblem(self.post_json("/api/v1/transforms", body), 400)
        run_table(self, [(name, body) for name, body in [
            ("truncated JSON", b'{"kind":'),
            ("trailing garbage", b'{"kind":"jacobi","n":3} x'),
            ("a trailing comma", b'{"kind":"jacobi","n":3,}'),
            ("single quotes", b"{'kind':'jacobi'}"),
            ("NaN", b'{"kind":"jacobi","n":NaN}'),
            ("Infinity", b'{"kind":"jacobi","n":Infinity}'),
            ("a comment", b'{"kind":"jacobi", /* n */ "n":3}'),
            ("an empty body", b""),
            ("a number too large for a double", b'{"kind":"jacobi","n":1e400}'),
            ("an array body", b"[]"),
            ("a string body", b'"jacobi"'),
            ("a number body", b"42"),
            ("null", b"null"),
            ("true", b"true"),
            ("two JSON documents", b"{}{}"),
        ]], check)


# ---------------------------------------------------------------- auth

class AuthTest(Hostile):
    """--auth-token-file: every request but /healthz and the viewer's files
    needs Authorization: Bearer; upgrades may carry ?token= instead; the
    token never reaches the access log."""
    TOKEN = TOKEN

    @classmethod
    def setUpClass(cls):
        cls.web = tempfile.mkdtemp(prefix="formation-hostile-web-")
        with open(os.path.join(cls.web, "index.html"), "w") as f:
            f.write("<!doctype html><title>viewer</title>")
        cls.FLAGS = ("--web-root", cls.web)
        super().setUpClass()

    @classmethod
    def fixtures(cls):
        reply = exchange(cls.port, build("POST", "/api/v1/simulations",
                                         {"Content-Type": "application/json", **cls.server.auth()},
                                         jdump(hexagon_run())))
        cls.sid = json.loads(reply.body)["id"] if reply.status == 201 else "si_missing"

    @classmethod
    def tearDownClass(cls):
        super().tearDownClass()
        shutil.rmtree(cls.web, ignore_errors=True)

    def test_http(self):
        right = "Bearer " + TOKEN
        def check(method, target, authorization, status, body=None):
            headers = [("Authorization", authorization)] if authorization is not None else []
            if body is not None:
                headers.append(("Content-Type", "application/json"))
            reply = self.send(build(method, target, headers, body))
            if status == 200:
                self.assertEqual(reply.status, 200, reply)
                return
            self.assertProblem(reply, status)
            if status == 401:
                self.assertTrue((reply.header("WWW-Authenticate") or "").startswith("Bearer"), reply)
        run_table(self, [
            ("no Authorization on a listing", "GET", "/api/v1/transforms", None, 401),
            ("a wrong token", "GET", "/api/v1/transforms", "Bearer wrong-token-wrong-token", 401),
            ("the token with its last character changed", "GET", "/api/v1/transforms", right[:-1] + "X", 401),
            ("a prefix of the token", "GET", "/api/v1/transforms", right[:-4], 401),
            ("the token with a suffix", "GET", "/api/v1/transforms", right + "x", 401),
            ("the token as Basic credentials", "GET", "/api/v1/transforms",
             "Basic " + base64.b64encode(("user:" + TOKEN).encode()).decode(), 401),
            ("Bearer and nothing", "GET", "/api/v1/transforms", "Bearer", 401),
            ("the token under another scheme", "GET", "/api/v1/transforms", "Token " + TOKEN, 401),
            ("the bare token without a scheme", "GET", "/api/v1/transforms", TOKEN, 401),
            ("a token of invalid UTF-8", "GET", "/api/v1/transforms", b"Bearer \xff\xfe", 401),
            ("?token= on a plain request", "GET", "/api/v1/transforms?token=" + TOKEN, None, 401),
            ("the right token", "GET", "/api/v1/transforms", right, 200),
            ("the right token, scheme in lower case", "GET", "/api/v1/transforms", "bearer " + TOKEN, 200),
            ("GET /healthz needs none", "GET", "/healthz", None, 200),
            ("GET / (the viewer) needs none", "GET", "/", None, 200),
            ("GET /index.html needs none", "GET", "/index.html", None, 200),
            ("GET /metrics needs it", "GET", "/metrics", None, 401),
            ("GET /readyz needs it", "GET", "/readyz", None, 401),
            ("GET /api/v1/openapi.json needs it", "GET", "/api/v1/openapi.json", None, 401),
            ("a stored run needs it", "GET", "/api/v1/simulations/" + self.sid, None, 401),
            ("DELETE of a stored run needs it", "DELETE", "/api/v1/simulations/" + self.sid, None, 401),
            ("an unknown /api/ path: 401 before 404", "GET", "/api/v1/nothing", None, 401),
            ("a plain GET of /api/v1/stream: 401 before 426", "GET", "/api/v1/stream", None, 401),
            ("POST without a token", "POST", "/api/v1/transforms", None, 401, jdump({"kind": "jacobi", "n": 3})),
            ("/healthz/../api/v1/transforms is a file path, not the API", "GET",
             "/healthz/../api/v1/transforms", None, 404),
            ("//api/v1/transforms is a file path, not the API", "GET", "//api/v1/transforms", None, 404),
        ], check)

    def test_order_of_checks(self):
        def check(data, status):
            self.assertProblem(self.send(data), status)
        run_table(self, [
            ("a body over --max-body without a token: 401, the body unread",
             build("POST", "/api/v1/transforms", [("Content-Type", "application/json"),
                                                      ("Content-Length", "1000000000")], b"{"), 401),
            ("a POST without a length and without a token: 401 before 411",
             build("POST", "/api/v1/transforms", [("Content-Type", "application/json")]), 401),
            ("an unknown method without a token: 501 before 401", build("BREW", "/api/v1/transforms"), 501),
            ("Host evil.example without a token: 421 before 401",
             build("GET", "/api/v1/transforms", host="evil.example"), 421),
            ("TE gzip without a token: 400 before 401",
             build("GET", "/api/v1/transforms", [("Transfer-Encoding", "gzip")]), 400),
        ], check)

    def test_websocket(self):
        replay = "/api/v1/simulations/%s/stream?speed=max" % self.sid
        def check(target, headers, status):
            reply, w = ws_open(self.port, target, headers)
            if w:
                ws_close(w)
            if status == 101:
                self.assertEqual(reply.status, 101, reply)
            else:
                self.assertProblem(reply, status)
        run_table(self, [
            ("an upgrade without a token", "/api/v1/stream", [], 401),
            ("an upgrade with ?token=wrong", "/api/v1/stream?token=wrong-token-wrong-token", [], 401),
            ("an upgrade with an empty ?token=", "/api/v1/stream?token=", [], 401),
            ("an upgrade with the header", "/api/v1/stream", [("Authorization", "Bearer " + TOKEN)], 101),
            ("an upgrade with ?token=", "/api/v1/stream?token=" + TOKEN, [], 101),
            ("a replay without a token", replay, [], 401),
            ("a replay with ?token=", replay + "&token=" + TOKEN, [], 101),
            ("foxglove without a token", "/foxglove?simulation=" + self.sid, [], 401),
            ("a wrong header does not fall back on a right ?token=", "/api/v1/stream?token=" + TOKEN,
             [("Authorization", "Bearer wrong-token-wrong-token")], 401),
            ("an evil Origin without a token: 401 before 403", "/api/v1/stream",
             [("Origin", "http://evil.example")], 401),
            ("an evil Origin with the token: 403", "/api/v1/stream?token=" + TOKEN,
             [("Origin", "http://evil.example")], 403),
        ], check)

    def test_the_token_never_reaches_the_log(self):
        with self.case("the access log shows token=REDACTED, never the token"):
            reply, w = ws_open(self.port, "/api/v1/stream?token=" + TOKEN)
            self.assertEqual(reply.status, 101, reply)
            ws_close(w)
            deadline = time.monotonic() + 5  # the log is flushed every second
            while "token=REDACTED" not in self.server.log() and time.monotonic() < deadline:
                time.sleep(0.1)
            log = self.server.log()
            self.assertIn("token=REDACTED", log)
            self.assertNotIn(TOKEN, log)

    def test_well_behaved_clients(self):
        async def stream(**kw):
            async with websockets.connect(self.server.ws + "/api/v1/stream", open_timeout=5, **kw) as ws:
                await ws.send(json.dumps({"type": "start", "speed": "max", "fps": "max",
                                          "simulation": hexagon_run(duration=0.5)}))
                last = None
                async for text in ws:
                    last = json.loads(text)
                return last, ws.close_code
        for name, kw in [("a websockets client with the header",
                          {"extra_headers": {"Authorization": "Bearer " + TOKEN}}),
                         ("a websockets client refused without it", {})]:
            with self.case(name):
                if kw:
                    last, code = asyncio.run(asyncio.wait_for(stream(**kw), 20))
                    self.assertEqual((last["type"], code), ("summary", 1000), last)
                else:
                    with self.assertRaises(websockets.exceptions.InvalidStatusCode) as refused:
                        asyncio.run(asyncio.wait_for(stream(), 20))
                    self.assertEqual(refused.exception.status_code, 401)


# ---------------------------------------------------------------- Origin

class OriginTest(Hostile):
    """WebSocket Origin: same origin only by default (--allow-origin); CORS
    off unless configured."""

    @classmethod
    def fixtures(cls):
        reply = exchange(cls.port, build("POST", "/api/v1/simulations",
                                         {"Content-Type": "application/json"}, jdump(hexagon_run())))
        cls.sid = json.loads(reply.body)["id"] if reply.status == 201 else "si_missing"

    def test_upgrades(self):
        def check(target, origin, status):
            headers = [("Origin", origin)] if origin is not None else []
            reply, w = ws_open(self.port, target, headers)
            if w:
                ws_close(w)
            if status == 101:
                self.assertEqual(reply.status, 101, reply)
            else:
                self.assertProblem(reply, status)
        replay = "/api/v1/simulations/%s/stream?speed=max" % self.sid
        run_table(self, [
            ("Origin http://evil.example", "/api/v1/stream", "http://evil.example", 403),
            ("Origin null (a sandboxed page)", "/api/v1/stream", "null", 403),
            ("Origin file://", "/api/v1/stream", "file://", 403),
            ("Origin http://EVIL.EXAMPLE", "/api/v1/stream", "http://EVIL.EXAMPLE", 403),
            ("Origin localhost for Host 127.0.0.1 (another origin)", "/api/v1/stream",
             "http://localhost:$PORT", 403),
            ("Origin on another port", "/api/v1/stream", "http://127.0.0.1:$OTHER", 403),
            ("Origin 127.0.0.1.evil.example", "/api/v1/stream", "http://127.0.0.1.evil.example:$PORT", 403),
            ("Origin with user info before evil.example", "/api/v1/stream",
             "http://127.0.0.1:$PORT@evil.example", 403),
            ("an evil Origin on a replay", replay, "http://evil.example", 403),
            ("an evil Origin on foxglove", "/foxglove?simulation=" + self.sid, "http://evil.example", 403),
            ("same origin", "/api/v1/stream", "http://127.0.0.1:$PORT", 101),
            ("no Origin (not a browser)", "/api/v1/stream", None, 101),
        ], check)

    def test_plain_requests_get_no_cors(self):
        for name, target in [("an evil Origin on GET /healthz", "/healthz"),
                             ("an evil Origin on GET /api/v1/transforms", "/api/v1/transforms")]:
            with self.case(name):
                reply = self.call("GET", target, {"Origin": "http://evil.example"})
                self.assertEqual(reply.status, 200, reply)
                self.assertIsNone(reply.header("Access-Control-Allow-Origin"), reply)

    def test_a_websockets_client_from_another_origin(self):
        async def go():
            async with websockets.connect(self.server.ws + "/api/v1/stream", origin="http://evil.example",
                                          open_timeout=5):
                pass
        with self.case("a websockets client with origin=http://evil.example"):
            with self.assertRaises(websockets.exceptions.InvalidStatusCode) as refused:
                asyncio.run(asyncio.wait_for(go(), 10))
            self.assertEqual(refused.exception.status_code, 403)


# ---------------------------------------------------------------- streams

def start_message(simulation=None, **extra):
    body = {"type": "start", "simulation": simulation if simulation is not None else hexagon_run()}
    body.update(extra)
    return json.dumps(body).encode()


class StreamsTest(Hostile):
    """The JSON stream protocol against a hostile client (docs/streaming.md)."""
    FLAGS = ("--max-stream-message", "8192")

    @classmethod
    def fixtures(cls):
        reply = exchange(cls.port, build("POST", "/api/v1/simulations",
                                         {"Content-Type": "application/json"}, jdump(hexagon_run())))
        cls.sid = json.loads(reply.body)["id"] if reply.status == 201 else "si_missing"

    def live(self):
        reply, w = ws_open(self.port, "/api/v1/stream")
        self.assertEqual(reply.status, 101, reply)
        return w

    def test_first_messages(self):
        def check(payload, status, pointer=None):
            w = self.live()
            try:
                w.send(client_frame(payload))
                messages, code = ws_read(w)
            finally:
                w.close()
            self.assertTrue(messages, "no error message")
            frames = [m for m in messages if isinstance(m, dict) and m.get("type") == "frame"]
            self.assertEqual(len(frames), 0, "the run started: %d frames" % len(frames))
            problem = self.assertWsError(messages[-1], status)
            if pointer:
                self.assertTrue(any(p and p.endswith(pointer) for p in pointers(problem)), problem)
            self.assertEqual(code, 1008)
        run_table(self, [
            ("malformed JSON", b"not json", 400),
            ("an unknown message type", jdump({"type": "dance"}), 422, "/type"),
            ("pause before start", jdump({"type": "pause"}), 400),
            ("a message that is an array", b"[]", 400),
            ("a message that is null", b"null", 400),
            ("a message without a type", jdump({"simulation": hexagon_run()}), 422, "/type"),
            ("start without a simulation", jdump({"type": "start"}), 422, "/simulation"),
            ("start with a simulation that is an array", start_message([]), 422),
            ("start with an unknown field", start_message(colour="red"), 422, "/colour"),
            ("start with an unknown field inside the simulation", start_message(hexagon_run(colour="red")),
             422, "/colour"),
            ("start with a lone surrogate escape", b'{"type":"start","simulation":"\\ud800"}', 400),
            ("start nested 2,000 deep", b'{"type":"start","simulation":' + nested(2000) + b"}", 400),
            ("start with n = 10^9 agents", start_message({"transform": {"kind": "jacobi", "n": 1000000000}}), 422),
            ("start at speed 1e-12", start_message(speed=1e-12), 422, "/speed"),
            ("start at speed 0", start_message(speed=0), 422, "/speed"),
            ("start at speed -1", start_message(speed=-1), 422, "/speed"),
            ('start at speed "fast"', start_message(speed="fast"), 422, "/speed"),
            ("start at fps 0", start_message(fps=0), 422, "/fps"),
            ("start at fps 1e9", start_message(fps=1e9), 422, "/fps"),
            ("start at fps -30", start_message(fps=-30), 422, "/fps"),
            ('start with desired "yes"', start_message(desired="yes"), 422, "/desired"),
        ], check)

    def test_frames_that_break_the_protocol(self):
        def check(data, expected):
            w = self.live()
            try:
                w.send(data)
                messages, code = ws_read(w)
            finally:
                w.close()
            self.assertEqual(code, expected, messages)
            for m in messages:
                if isinstance(m, dict) and m.get("type") == "error":
                    self.assertWsError(m, m["problem"].get("status"))
        run_table(self, [
            ("a binary message", client_frame(b"\x01\x02", opcode=0x2), 1003),
            ("a message over --max-stream-message", client_frame(start_message(pad="x" * 10000)), 1009),
            ("a frame declaring 2^62 bytes", client_frame(b"", length=1 << 62), 1009),
            ("a fragmented message over the limit",
             client_frame(b"x" * 5000, fin=False) + client_frame(b"x" * 5000, opcode=0x0), 1009),
            ("a text message of invalid UTF-8", client_frame(b'{"type":"\xff"}'), 1007),
            ("an unmasked client frame", client_frame(start_message(), masked=False), 1002),
            ("a reserved opcode 0x3", client_frame(b"x", opcode=0x3), 1002),
            ("RSV1 set without an extension", client_frame(start_message(), rsv=4), 1002),
            ("a fragmented ping", client_frame(b"x", opcode=0x9, fin=False), 1002),
            ("a ping over 125 bytes", client_frame(b"x" * 126, opcode=0x9), 1002),
            ("a continuation frame with nothing to continue", client_frame(b"x", opcode=0x0), 1002),
            ("a close frame with code 999", client_frame(struct.pack("!H", 999), opcode=0x8), 1002),
        ], check)

    def test_replay_queries(self):
        base = "/api/v1/simulations/%s/stream" % self.sid
        def check(query, status):
            reply, w = ws_open(self.port, base + query)
            if w:
                ws_close(w)
            self.assertProblem(reply, status)
        run_table(self, [
            ("replay ?speed=1e-12", "?speed=1e-12", 400),
            ("replay ?speed=0", "?speed=0", 400),
            ("replay ?speed=-1", "?speed=-1", 400),
            ("replay ?speed=fast", "?speed=fast", 400),
            ("replay ?speed= (empty)", "?speed=", 400),
            ("replay ?speed=nan", "?speed=nan", 400),
            ("replay ?speed=inf", "?speed=inf", 400),
            ("replay ?fps=0", "?fps=0", 400),
            ("replay ?fps=1e9", "?fps=1e9", 400),
            ("replay ?fps=-1", "?fps=-1", 400),
            ("replay ?fps=abc", "?fps=abc", 400),
            ("replay ?desired=yes", "?desired=yes", 400),
            ("replay ?speed=2x (a number, then more)", "?speed=2x", 400),
            ("replay ?fps=30abc", "?fps=30abc", 400),
            ("replay ?speed=0x10", "?speed=0x10", 400),
        ], check)

    def test_foxglove_queries(self):
        # (a live run's body is checked when the run starts, after the first
        # subscription: its errors are Foxglove status messages)
        def check(query, status):
            reply, w = ws_open(self.port, "/foxglove" + query,
                               [("Sec-WebSocket-Protocol", "foxglove.websocket.v1")])
            if w:
                ws_close(w)
            self.assertProblem(reply, status)
        run_table(self, [
            ("foxglove without a query", "", 400),
            ("foxglove ?simulation= (empty)", "?simulation=", 400),
            ("foxglove ?start=not json", "?start=not%20json", 400),
            ("foxglove ?start=[]", "?start=%5B%5D", 400),
            ("foxglove ?start= nested 2,000 deep", "?start=" + "%5B" * 2000 + "%5D" * 2000, 400),
            ("foxglove replay at speed 1e-12", "?simulation=%s&speed=1e-12" % self.sid, 400),
            ("foxglove replay at fps 0", "?simulation=%s&fps=0" % self.sid, 400),
            ("foxglove replay at speed 2x", "?simulation=%s&speed=2x" % self.sid, 400),
        ], check)

    def test_unknown_replays(self):
        for name, sid in [("replay of an unknown id", "si_nope"),
                          ("replay of an id with a quote and NUL", "si_%22%00"),
                          ("replay of a 3,000-byte id", "si_" + "x" * 3000)]:
            with self.case(name):
                reply, w = ws_open(self.port, "/api/v1/simulations/%s/stream" % sid)
                self.assertEqual(reply.status, 101, reply)
                messages, code = ws_read(w)
                w.close()
                self.assertTrue(messages)
                self.assertWsError(messages[-1], 404)
                self.assertEqual(code, 1008)

    def test_a_client_that_floods_bad_messages_and_never_reads(self):
        with self.case("40,000 bad messages, never reading (closed 1008 or dropped)"):
            rss_before = self.rss_kib()
            reply, w = ws_open(self.port, "/api/v1/stream", rcvbuf=4096, timeout=10)
            self.assertEqual(reply.status, 101, reply)
            try:
                w.send(client_frame(start_message(hexagon_run(duration=600, sample_interval=0.5), speed=1, fps=1)))
                flood = client_frame(jdump({"type": "warp", "pad": "y" * 64})) * 40000
                sent = 0
                with contextlib.suppress(OSError):
                    for k in range(0, len(flood), 65536):
                        w.send(flood[k:k + 65536])
                        sent = k
                time.sleep(2)  # not reading meanwhile
                grown = self.rss_kib() - rss_before
                messages, code = ws_read(w, seconds=20, keep=False)
            finally:
                w.close()
            self.assertIn(code, (1008, None), "still open after %d messages read" % len(messages))
            self.assertLess(grown, 200 * 1024, "RSS grew by %d KiB (%d bytes sent)" % (grown, sent))

    def rss_kib(self):
        with open("/proc/%d/status" % self.server.proc.pid) as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
        raise KeyError("VmRSS")


# ---------------------------------------------------------------- resources

class ResourcesTest(Hostile):
    """Listing parameters, unknown ids, stored runs queried wrongly."""

    @classmethod
    def fixtures(cls):
        reply = exchange(cls.port, build("POST", "/api/v1/simulations",
                                         {"Content-Type": "application/json"}, jdump(hexagon_run())))
        cls.sid = json.loads(reply.body)["id"] if reply.status == 201 else "si_missing"

    def test_listing_limits(self):
        def check(value):
            self.assertProblem(self.call("GET", "/api/v1/transforms?limit=" + value), 400)
        run_table(self, [("limit=" + v, v) for v in [
            "0", "-1", "abc", "1e9", "%ff", "", "2.5", "99999999999999999999", "0x10", "1000000", "5%00"]], check)

    def test_unknown_ids(self):
        def check(method, target):
            self.assertProblem(self.call(method, target), 404)
        run_table(self, [
            ("an unknown transform", "GET", "/api/v1/transforms/tr_nope"),
            ("an unknown stabilizer", "GET", "/api/v1/stabilizers/st_nope"),
            ("an unknown formation", "GET", "/api/v1/formations/fo_nope"),
            ("an unknown simulation", "GET", "/api/v1/simulations/si_nope"),
            ("the trajectory of an unknown simulation", "GET", "/api/v1/simulations/si_nope/trajectory"),
            ("the plot of an unknown simulation", "GET", "/api/v1/simulations/si_nope/plot.svg"),
            ("DELETE of an unknown simulation", "DELETE", "/api/v1/simulations/si_nope"),
            ("DELETE of an unknown transform", "DELETE", "/api/v1/transforms/tr_nope"),
            ("an id of SQL", "GET", "/api/v1/transforms/x%27%20OR%20%271%27=%271"),
            ("an id with an encoded slash", "GET", "/api/v1/transforms/..%2f..%2fformation.sqlite"),
            ("an id of a bare percent sign", "GET", "/api/v1/transforms/%"),
            ("an id with a bad percent escape", "GET", "/api/v1/transforms/%zz"),
            ("an id of a right-to-left override", "GET", "/api/v1/formations/%e2%80%ae"),
            ("an id of 8,000 bytes", "GET", "/api/v1/simulations/" + "x" * 8000),
            ("an unknown version of the API", "GET", "/api/v2/transforms"),
            ("an unknown route", "GET", "/api/v1/nothing"),
        ], check)

    def test_stored_run_queried_wrongly(self):
        def check(target, status):
            self.assertProblem(self.call("GET", target), status)
        run_table(self, [
            ("trajectory ?format=xml", "/api/v1/simulations/%s/trajectory?format=xml" % self.sid, 400),
            ("trajectory ?format= (empty)", "/api/v1/simulations/%s/trajectory?format=" % self.sid, 400),
        ], check)
        with self.case("a stabilizer of an unknown transform_id names the field"):
            problem = self.assertProblem(self.post_json("/api/v1/stabilizers", jdump({"transform_id": "tr_nope"})),
                                         422)
            self.assertIn("/transform_id", pointers(problem))


class LimitsTest(Hostile):
    """One worker and no queue: a second computation is a 503 with
    Retry-After while reads still answer; stream and connection limits."""
    FLAGS = ("--threads", "1", "--compute-queue", "0", "--max-streams-per-client", "2",
             "--max-connections", "16", "--sync-budget-ms", "60000")

    def slow_body(self):
        n = 300
        return jdump({"transform": {"kind": "jacobi", "n": n, "order": [n - 1] + list(range(n - 1))}})

    def test_compute_queue_full(self):
        results = {}
        def slow():
            w = Wire(self.port, timeout=120)
            try:
                w.send(build("POST", "/api/v1/stabilizers",
                             {"Content-Type": "application/json"}, self.slow_body()))
                results["slow"] = w.response()
            finally:
                w.close()
        worker = threading.Thread(target=slow)
        worker.start()
        try:
            time.sleep(0.3)  # the slow request holds the only worker
            with self.case("a computation while the only worker is busy and the queue is 0"):
                reply = self.post_json("/api/v1/stabilizers", jdump({"transform": {"kind": "paper_hexagon"}}))
                self.assertProblem(reply, 503)
                self.assertTrue((reply.header("Retry-After") or "").isdigit(), reply)
            with self.case("/readyz says saturated meanwhile"):
                self.assertProblem(self.call("GET", "/readyz"), 503)
            with self.case("reads answer quickly meanwhile"):
                begin = time.monotonic()
                reply = self.call("GET", "/api/v1/transforms")
                self.assertEqual(reply.status, 200, reply)
                self.assertLess(time.monotonic() - begin, 1.0)
        finally:
            worker.join(120)
        self.assertIn(results.get("slow").status if results.get("slow") else None, (201, 422), results)

    def test_streams_per_client(self):
        with self.case("a third stream from one client with --max-streams-per-client 2"):
            held = []
            try:
                for _ in range(2):
                    reply, w = ws_open(self.port, "/api/v1/stream")
                    self.assertEqual(reply.status, 101, reply)
                    held.append(w)
                reply, w = ws_open(self.port, "/api/v1/stream")
                if w:
                    held.append(w)
                self.assertProblem(reply, 503)
            finally:
                for w in held:
                    ws_close(w)
            time.sleep(0.3)  # the slots are given back as the streams close

    def test_connections(self):
        with self.case("a connection over --max-connections 16"):
            held = []
            time.sleep(1)  # the connections of the cases before are seen closed
            try:
                for _ in range(16):
                    held.append(Wire(self.port, timeout=3))
                time.sleep(0.2)
                w = Wire(self.port, timeout=3)
                held.append(w)
                self.assertProblem(w.response(), 503)
            finally:
                for w in held:
                    w.close()
            time.sleep(0.3)


def tearDownModule():
    print("\nhostile: %d cases" % CASES, file=sys.stderr)
    for line in DEATHS:
        print("hostile: server unwell after: " + line, file=sys.stderr)


if __name__ == "__main__":
    SERVER = sys.argv.pop(1)
    unittest.main(verbosity=2)
