#!/usr/bin/python3
"""A reference deployment on one machine, on loopback ports: PostgreSQL,
formation-server replicas that share it, and nginx in front of them.

  deploy/deployment.py start STATE_DIR [--replicas N] [--port P]
                       [--server PATH] [--database URL] [--public-name NAME]
  deploy/deployment.py stop STATE_DIR

start prints the address nginx serves and writes STATE_DIR/deployment.json
(the ports, the processes, the database); stop ends them all (SIGTERM to
the replicas, nginx's graceful quit, the cluster's fast stop), removes the
cluster and deployment.json, and leaves the replicas' and nginx's logs. Without --database, a throw-away cluster is started
(deploy/postgres_cluster.sh) and a database "formation" made in it. The
replicas run with --trusted-proxy 127.0.0.1 (nginx's X-Forwarded-For is
believed), --replica-name replica-1, replica-2, … (their /metrics label)
and, given --public-name, --allow-host NAME, which nginx also serves as
its server_name. The nginx configuration is deploy/nginx.conf.in.

Also a module: start() and stop() are what tests/integration/test_deployment.py
uses. Standard library only."""
import argparse
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.request

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
DEFAULT_SERVER = os.path.join(ROOT, "build", "release", "server", "formation-server")
MAX_BODY_BYTES = 8 << 20  # the replicas' default --max-body, nginx's limit too
_children = []  # the replicas started by this process, kept until it exits


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def nginx_binary():
    found = shutil.which("nginx")
    if found:
        return found
    if os.access("/usr/sbin/nginx", os.X_OK):
        return "/usr/sbin/nginx"
    raise RuntimeError("no nginx: install Debian's nginx-light")


def start_cluster(state):
    """A throw-away cluster and a database in it; its URL."""
    directory = os.path.join(state, "postgres")
    subprocess.run([os.path.join(HERE, "postgres_cluster.sh"), "start", directory], check=True,
                   stdout=subprocess.DEVNULL)
    with open(os.path.join(directory, "url")) as f:
        cluster = f.read().strip()
    subprocess.run(["psql", "-v", "ON_ERROR_STOP=1", "-q", cluster, "-c",
                    "CREATE DATABASE formation"], check=True, capture_output=True)
    return cluster.rsplit("/", 1)[0] + "/formation", directory


def start_replica(state, index, server, database, public_name, extra):
    """A replica on a free port, detached; (port, pid)."""
    directory = os.path.join(state, "replica-%d" % index)
    os.makedirs(directory, exist_ok=True)
    flags = ["--host", "127.0.0.1", "--port", "0", "--data-dir", directory,
             "--database", database, "--replica-name", "replica-%d" % index,
             "--trusted-proxy", "127.0.0.1", *extra]
    if public_name:
        flags += ["--allow-host", public_name]
    out_path = os.path.join(directory, "out")
    with open(out_path, "w") as out, open(os.path.join(directory, "log"), "w") as log:
        proc = subprocess.Popen([server, *flags], stdout=out, stderr=log,
                                stdin=subprocess.DEVNULL, start_new_session=True)
    _children.append(proc)
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        with open(out_path) as f:
            line = f.readline().strip()
        if line.startswith("listening on http://127.0.0.1:"):
            return int(line.rsplit(":", 1)[1]), proc.pid
        if proc.poll() is not None:
            break
        time.sleep(0.05)
    proc.kill()
    with open(os.path.join(directory, "log")) as f:
        raise RuntimeError("replica %d did not start: %s" % (index, f.read()))


def write_nginx_config(state, port, replica_ports, public_name):
    prefix = os.path.join(state, "nginx")
    os.makedirs(prefix, exist_ok=True)
    with open(os.path.join(HERE, "nginx.conf.in")) as f:
        text = f.read()
    upstreams = "\n".join("    server 127.0.0.1:%d max_fails=1 fail_timeout=5s;" % p
                          for p in replica_ports)
    fields = {"prefix": prefix, "upstream_servers": upstreams,
              "listen": "127.0.0.1:%d" % port, "server_name": public_name or "localhost",
              "max_body": str(MAX_BODY_BYTES), "max_body_bytes": str(MAX_BODY_BYTES)}
    for name, value in fields.items():
        text = text.replace("{{%s}}" % name, value)
    path = os.path.join(prefix, "nginx.conf")
    with open(path, "w") as f:
        f.write(text)
    return prefix, path


def start_nginx(state, replica_ports, port, public_name):
    """nginx on `port` (0: a free one, tried again if taken meanwhile)."""
    for _ in range(5):
        chosen = port or free_port()
        prefix, config = write_nginx_config(state, chosen, replica_ports, public_name)
        result = subprocess.run([nginx_binary(), "-p", prefix, "-c", config],
                                capture_output=True, text=True)
        if result.returncode == 0:
            return chosen, prefix, config
        if port:
            break
    raise RuntimeError("nginx did not start: " + result.stderr)


def wait_until_serving(url, timeout=30):
    deadline = time.monotonic() + timeout
    while True:
        try:
            with urllib.request.urlopen(url + "/healthz", timeout=5) as r:
                if r.status == 200:
                    return
        except OSError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.05)


def start(state, replicas=2, server=DEFAULT_SERVER, port=0, database=None, public_name=None,
          extra_flags=()):
    """Starts everything; the deployment's description (also in
    STATE/deployment.json)."""
    os.makedirs(state, exist_ok=True)
    # nginx's workers (user nobody) read and write under the prefix.
    os.chmod(state, 0o755)
    description = {"replicas": []}
    try:
        if database is None:
            database, description["postgres_dir"] = start_cluster(state)
        description["database"] = database
        for i in range(1, replicas + 1):
            replica_port, pid = start_replica(state, i, server, database, public_name,
                                              extra_flags)
            description["replicas"].append({"name": "replica-%d" % i, "port": replica_port,
                                            "pid": pid})
        nginx_port, prefix, config = start_nginx(
            state, [r["port"] for r in description["replicas"]], port, public_name)
        description["nginx"] = {"port": nginx_port, "prefix": prefix, "config": config}
        description["url"] = "http://127.0.0.1:%d" % nginx_port
    finally:
        with open(os.path.join(state, "deployment.json"), "w") as f:
            json.dump(description, f, indent=1)
    wait_until_serving(description["url"])
    return description


def wait_for_exit(pid, timeout):
    """Whether `pid` ended within timeout seconds, and its exit code when it
    was this process's child (a replica that start() started here); None
    when it was another's (a start run from the command line)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            done, status = os.waitpid(pid, os.WNOHANG)
            if done == pid:
                return True, os.waitstatus_to_exitcode(status)
        except ChildProcessError:
            try:
                os.kill(pid, 0)
            except ProcessLookupError:
                return True, None
        time.sleep(0.05)
    return False, None


def stop(state):
    """Stops what start() started: {replica name: its exit code, or None
    when unknown}; a replica still running after 30 s is killed (-9)."""
    path = os.path.join(state, "deployment.json")
    if not os.path.exists(path):
        return {}
    with open(path) as f:
        description = json.load(f)
    codes = {}
    nginx = description.get("nginx")
    if nginx:
        subprocess.run([nginx_binary(), "-p", nginx["prefix"], "-c", nginx["config"], "-s",
                        "quit"], capture_output=True)
    for r in description["replicas"]:
        try:
            os.kill(r["pid"], signal.SIGTERM)
        except ProcessLookupError:
            pass
        ended, code = wait_for_exit(r["pid"], 30)
        if not ended:
            os.kill(r["pid"], signal.SIGKILL)
            wait_for_exit(r["pid"], 5)
            code = -signal.SIGKILL
        codes[r["name"]] = code
    if description.get("postgres_dir"):
        subprocess.run([os.path.join(HERE, "postgres_cluster.sh"), "stop",
                        description["postgres_dir"]], check=False, stdout=subprocess.DEVNULL)
    os.remove(path)
    return codes


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("action", choices=["start", "stop"])
    parser.add_argument("state", help="directory for the deployment's files")
    parser.add_argument("--replicas", type=int, default=2)
    parser.add_argument("--port", type=int, default=0, help="nginx's port (0: a free one)")
    parser.add_argument("--server", default=DEFAULT_SERVER)
    parser.add_argument("--database", help="a postgresql:// URL instead of a new cluster")
    parser.add_argument("--public-name", help="the name clients use (--allow-host, server_name)")
    args = parser.parse_args()
    if args.action == "start":
        description = start(args.state, args.replicas, args.server, args.port, args.database,
                            args.public_name)
        print("serving on %s (%d replicas; %s)" % (
            description["url"], len(description["replicas"]),
            os.path.join(args.state, "deployment.json")))
    else:
        codes = stop(args.state)
        failed = {name: code for name, code in codes.items() if code not in (0, None)}
        if failed:
            print("replicas that did not exit 0: %s" % failed, file=sys.stderr)
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
