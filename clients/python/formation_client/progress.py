"""Progress reports on stderr, so stdout stays the result a script parses.

On a terminal the line is rewritten in place (at most 10 times a second); in
a log or a pipe a full line is written at most once a second, plus the
first and the last, so a long run leaves a readable trace, not thousands of
lines.
"""
from __future__ import annotations

import sys
import time


class Progress:
    def __init__(self, out=None):
        self.out = out if out is not None else sys.stderr
        self.tty = self.out.isatty()
        self.every = 0.1 if self.tty else 1.0
        self.last_time = None
        self.pending = None  # the newest text not yet written

    def update(self, text: str):
        now = time.monotonic()
        if self.last_time is not None and now - self.last_time < self.every:
            self.pending = text
            return
        self._write(text)
        self.last_time = now

    def done(self):
        """Writes the newest text if it was held back; ends the line."""
        if self.pending is not None:
            self._write(self.pending)
        if self.tty and self.last_time is not None:
            self.out.write("\n")
        self.out.flush()

    def _write(self, text):
        self.pending = None
        self.out.write(("\r\x1b[K%s" if self.tty else "%s\n") % text)
        self.out.flush()
