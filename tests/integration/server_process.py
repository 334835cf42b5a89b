"""formation-server as a child process for the integration tests: started on
port 0 with its own temporary data directory, its port read from the first
line it prints, stopped with a signal. Standard library only."""
import os
import shutil
import signal
import subprocess
import tempfile
import threading


class Server:
    """Start: Server(path_to_binary, *extra_flags, token=None). Stop: stop() → (code, log).

    With a token the server requires it (--auth-token-file in the data
    directory); auth() gives the header that carries it. `wrapper` runs the
    server under another command (e.g. ["prlimit", "--nofile=64"])."""

    def __init__(self, binary, *flags, data_dir=None, token=None, wrapper=()):
        self.owns_data = data_dir is None
        self.data = data_dir if data_dir is not None else tempfile.mkdtemp(prefix="formation-it-")
        self.token = token
        token_flags = []
        if token is not None:
            token_file = os.path.join(self.data, "token")
            with open(token_file, "w") as f:
                f.write(token + "\n")
            os.chmod(token_file, 0o600)
            token_flags = ["--auth-token-file", token_file]
        self.proc = subprocess.Popen(
            [*wrapper, binary, "--port", "0", "--data-dir", self.data, *token_flags, *flags],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, errors="replace")
        line = self.proc.stdout.readline().strip()
        if not line.startswith("listening on http://127.0.0.1:"):
            self.proc.kill()
            log = self.proc.stderr.read()
            self.proc.wait()
            self._release()
            raise RuntimeError("unexpected first line %r: %s" % (line, log))
        self.port = int(line.rsplit(":", 1)[1])
        # The access log (a line per request) is read as it comes: a pipe
        # left unread fills at 64 KB and then blocks the server.
        self.log_lines = []
        self.log_reader = threading.Thread(target=self._read_log, daemon=True)
        self.log_reader.start()
        self.base = "http://127.0.0.1:%d" % self.port
        self.ws = "ws://127.0.0.1:%d" % self.port

    def auth(self):
        """The Authorization header for this server ({} without a token)."""
        return {"Authorization": "Bearer " + self.token} if self.token else {}

    def _read_log(self):
        for line in self.proc.stderr:
            self.log_lines.append(line)

    def log(self):
        """What the server wrote to stderr so far."""
        return "".join(self.log_lines)

    def running(self):
        return self.proc.poll() is None

    def stop(self, sig=signal.SIGTERM):
        """Sends sig and waits; returns the exit code and the server's log."""
        if self.running():
            self.proc.send_signal(sig)
        return self.wait()

    def wait(self):
        try:
            code = self.proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            raise
        self.log_reader.join(timeout=10)
        log = self.log()
        self._release()
        return code, log

    def _release(self):
        """The pipes closed and, when it made one, the data directory removed."""
        self.proc.stdout.close()
        self.proc.stderr.close()
        if self.owns_data:
            shutil.rmtree(self.data, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if self.running():
            self.stop()
        return False
