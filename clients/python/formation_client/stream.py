"""A synchronous stream over the server's JSON WebSocket protocol
(docs/streaming.md), built on websockets' asyncio API (10.4, the legacy
``websockets.client``; no ``websockets.sync`` there).

An asyncio loop runs in a daemon thread of its own: it reads the socket and
hands messages to the iterating thread through a queue. The hand-off is
bounded (``buffer`` messages): when the script reads slowly, the reader stops
reading the socket, so the server's own backpressure applies (frames dropped
at a finite speed, the run held back at speed "max") instead of messages piling
up here. Control calls (pause, speed, retarget...) are sent from the calling
thread through that loop, so they work while frames wait in the queue.
"""
from __future__ import annotations

import asyncio
import json
import queue
import threading

import websockets.client
import websockets.exceptions

from .errors import FormationError

# Largest message accepted from the server: a frame is a few hundred bytes an
# agent, so this is ample for --max-agents 100000.
MAX_MESSAGE = 64 * 1024 * 1024


class _End:
    """Queue marker: the connection is over (error: why, if abnormally)."""

    def __init__(self, error=None):
        self.error = error


class Stream:
    """Frames of a live run or a replay, as the server sends them.

    Iterate it (``for frame in stream``) for the ``{"type":"frame"}``
    messages: dicts with seq, t, z, xi, error, min_distance (and velocity,
    dropped). Iteration ends when the server closes the stream; ``summary``
    is then the summary message ``{"type":"summary", "simulation_id", "summary"}``
    (None if the stream ended without one), ``simulation_id`` its id.

    A ``{"type":"error"}`` message raises FormationError (``status``,
    ``problem`` from the message) from the iterator. If the run goes on (a
    bad control message, e.g. a retarget of the wrong size), iterating again
    continues where it was; if the error ended the stream (an invalid start,
    an unknown replay id, a failed run), the next iteration stops. A
    connection that breaks without a summary or error raises FormationError
    with status None.

    Use it as a context manager, or call close(): leaving early closes the
    connection and the server stops the run (stored as "cancelled").
    """

    def __init__(self, url: str, start: dict | None = None, timeout: float = 60.0,
                 buffer: int = 16, headers: dict | None = None):
        self.summary = None
        self.simulation_id = None
        self.close_code = None
        self._timeout = timeout
        self._buffer = buffer
        self._headers = headers or {}
        self._messages = queue.Queue()
        self._ended = False      # the end marker was taken from the queue
        self._closed = False     # close() was called
        self._reported = False   # an error message was raised to the caller
        self._discard = False    # closing: the reader drops what still comes
        self._loop = asyncio.new_event_loop()
        self._thread = threading.Thread(target=self._loop.run_forever,
                                        name="formation-stream", daemon=True)
        self._thread.start()
        try:
            self._ws = self._run(self._connect(url, start), timeout)
        except BaseException:
            self._stop_loop()
            raise
        self._reader = asyncio.run_coroutine_threadsafe(self._read(), self._loop)

    # -- reading ----------------------------------------------------------
    def __iter__(self):
        return self

    def __next__(self) -> dict:
        frame = self.receive()
        if frame is None:
            raise StopIteration
        return frame

    def receive(self, timeout: float | None = None) -> dict | None:
        """The next frame, or None once the stream has ended.

        Waits at most timeout seconds (None: as long as it takes) and raises
        TimeoutError if no frame came, e.g. while paused.
        """
        while not (self._ended or self._closed):
            try:
                message = self._messages.get(timeout=timeout)
            except queue.Empty:
                raise TimeoutError("no frame within %g s" % timeout) from None
            if isinstance(message, _End):
                self._ended = True
                self.close()  # the connection is over: free the thread now
                if message.error is not None and self.summary is None and not self._reported:
                    raise message.error
                return None
            self._loop.call_soon_threadsafe(self._slots.release)
            kind = message.get("type")
            if kind == "frame":
                return message
            if kind == "summary":
                self.summary = message
                self.simulation_id = message.get("simulation_id")
            elif kind == "error":
                self._reported = True
                problem = message.get("problem") or {}
                raise FormationError(problem.get("status"), problem)
        return None

    # -- control (docs/streaming.md, client -> server) --------------------
    def pause(self):
        """No frames while paused; the run waits."""
        self._send({"type": "pause"})

    def resume(self):
        self._send({"type": "resume"})

    def set_speed(self, speed):
        """Simulated seconds per wall second, a number in [0.001, 1000] or "max"."""
        self._send({"type": "speed", "speed": speed})

    def retarget(self, formation: dict):
        """Track a new formation (a POST /api/v1/formations spec with the
        stream's n) from the state reached to the original end time. Live
        streams only; a refusal comes back as an error from the iterator."""
        self._send({"type": "retarget", "formation": formation})

    def stop(self):
        """Ask the server to end the run now. Iterate on for the frames
        already sent and the summary (stop "cancelled"). A no-op once the
        stream is over."""
        if self._ended or self._closed:
            return
        try:
            self._send({"type": "stop"})
        except FormationError:
            pass  # it ended meanwhile: the summary is in the queue

    def close(self):
        """Close the connection (without reading further) and the thread.
        Done by itself when iteration reaches the end."""
        if self._closed:
            return
        self._closed = True

        def discard():
            self._discard = True
            self._slots.release()  # wake the reader if it waits for a slot
        self._loop.call_soon_threadsafe(discard)
        try:
            self._run(self._ws.close(), self._timeout)
            self._reader.result(self._timeout)
        except Exception:  # closing anyway: nothing left to report
            pass
        self.close_code = self._ws.close_code
        self._stop_loop()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    # -- the loop's side ----------------------------------------------------
    async def _connect(self, url, start):
        self._slots = asyncio.Semaphore(self._buffer)
        try:
            ws = await websockets.client.connect(url, max_size=MAX_MESSAGE, close_timeout=2,
                                                 open_timeout=self._timeout,
                                                 extra_headers=self._headers)
        except websockets.exceptions.InvalidStatusCode as refused:
            raise FormationError(refused.status_code, title="WebSocket upgrade refused",
                                 detail="%s answered %d" % (url, refused.status_code)) from None
        except (OSError, asyncio.TimeoutError, websockets.exceptions.WebSocketException) as e:
            raise FormationError.unreachable(url, str(e) or type(e).__name__) from None
        if start is not None:
            await ws.send(json.dumps(start))
        return ws

    async def _read(self):
        error = None
        try:
            async for text in self._ws:
                if self._discard:
                    continue
                await self._slots.acquire()
                if self._discard:
                    continue
                self._messages.put(json.loads(text))
        except websockets.exceptions.ConnectionClosed as closed:
            # 1008/1011 after an error message, or no close frame at all
            error = FormationError(None, title="stream closed",
                                   detail="closed with code %s %s" % (closed.code, closed.reason))
        except ValueError as bad:  # not JSON (json.JSONDecodeError is a ValueError)
            error = FormationError(None, title="malformed stream message", detail=str(bad))
            await self._ws.close()
        finally:
            self.close_code = self._ws.close_code
            self._messages.put(_End(error))

    def _send(self, message: dict):
        if self._ended or self._closed:
            raise FormationError(None, title="stream closed", detail="the stream has ended")
        try:
            self._run(self._ws.send(json.dumps(message)), self._timeout)
        except websockets.exceptions.ConnectionClosed as closed:
            raise FormationError(None, title="stream closed",
                                 detail="closed with code %s" % closed.code) from None

    def _run(self, coroutine, timeout):
        return asyncio.run_coroutine_threadsafe(coroutine, self._loop).result(timeout)

    def _stop_loop(self):
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join()
        self._loop.close()
