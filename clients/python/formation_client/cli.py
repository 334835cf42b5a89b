"""`formation`: the command line of formation-server (python -m formation_client).

Each subcommand builds a request body from a JSON file (or - for stdin)
and/or a few options, sends it with ``Client`` and prints the answer: JSON
(--json) or a readable table (--table); without either, a table on a
terminal and JSON otherwise, so pipes and scripts get JSON. Progress goes to
stderr. Exit codes are in EPILOG.
"""
from __future__ import annotations

import argparse
import json
import os
import sys

from . import tables
from .client import Client
from .errors import FormationError
from .progress import Progress

EXIT_OK = 0
EXIT_PROBLEM = 1         # the server answered a problem (4xx/5xx), or a run failed
EXIT_USAGE = 2           # bad arguments or an unreadable body (argparse's own code)
EXIT_UNREACHABLE = 3     # no answer: refused, timed out, connection lost
EXIT_NO_STABILIZER = 4   # stabilize: none exists, none found, or gamma too small
EXIT_INTERRUPTED = 130   # Ctrl-C (a running simulation is cancelled first)

DEFAULT_SERVER = "http://127.0.0.1:8080"

EPILOG = """\
server: --server URL, else $FORMATION_SERVER, else %s.
token: --token-file FILE, else $FORMATION_AUTH_TOKEN, else none (a server
started with --auth-token-file needs it).
output: --json or --table; by default a table when stdout is a terminal,
JSON otherwise. Progress and errors go to stderr.

exit codes:
  0    success
  1    the server answered a problem (4xx/5xx; title, detail and field
       errors on stderr), or a simulation ended failed/interrupted
  2    usage error (bad arguments, unreadable or invalid JSON body)
  3    cannot reach the server (refused, timed out, connection lost)
  4    no stabilizer: proved impossible, not found, or gamma too small
  130  interrupted (Ctrl-C; a running simulation is cancelled)
""" % DEFAULT_SERVER


class UsageError(Exception):
    """Bad input found after parsing (a body file, a --d list): exit 2."""


# -- bodies ----------------------------------------------------------------
def read_body(path) -> dict:
    """The JSON object in the file at path ("-": stdin); {} without a path."""
    if path is None:
        return {}
    try:
        if path == "-":
            text = sys.stdin.read()
        else:
            with open(path, encoding="utf-8") as f:
                text = f.read()
        body = json.loads(text)
    except OSError as e:
        raise UsageError("cannot read %s: %s" % (path, e.strerror or e)) from None
    except ValueError as e:
        raise UsageError("%s is not JSON: %s" % ("stdin" if path == "-" else path, e)) from None
    if not isinstance(body, dict):
        raise UsageError("%s: the body must be a JSON object" % path)
    return body


def number_list(text: str, what: str) -> list:
    """"1,2.5,3" or a JSON array ("[1, [0, 1]]" for complex entries)."""
    try:
        if text.lstrip().startswith("["):
            values = json.loads(text)
        else:
            values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise UsageError("%s: expected numbers like 1,2,3 or a JSON array, got %r" % (what, text)) from None
    if not isinstance(values, list) or not values:
        raise UsageError("%s: expected a non-empty list" % what)
    return values


def rate(text: str):
    """--fps/--speed: a positive number or "max"."""
    if text == "max":
        return text
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError("a positive number or max, not %r" % text) from None
    if not value > 0:
        raise argparse.ArgumentTypeError("a positive number or max, not %r" % text)
    return int(value) if value.is_integer() else value


def transform_spec(args):
    """The inline transform of --jacobi N [--masses] or --paper, or None."""
    if args.paper and args.jacobi is not None:
        raise UsageError("--paper and --jacobi exclude each other")
    if args.paper:
        return {"kind": "paper_hexagon"}
    if args.jacobi is not None:
        spec = {"kind": "jacobi", "n": args.jacobi}
        if args.masses:
            spec["masses"] = number_list(args.masses, "--masses")
        return spec
    if args.masses:
        raise UsageError("--masses needs --jacobi N")
    return None


def with_transform(body: dict, args) -> dict:
    """Sets the body's transform from --transform ID, --jacobi or --paper."""
    spec = transform_spec(args)
    if spec is not None and args.transform:
        raise UsageError("--transform ID and an inline transform exclude each other")
    if args.transform:
        body.pop("transform", None)
        body["transform_id"] = args.transform
    elif spec is not None:
        body.pop("transform_id", None)
        body["transform"] = spec
    if "transform" not in body and "transform_id" not in body:
        raise UsageError("no transform: give a body with one, --transform ID, --jacobi N or --paper")
    return body


# -- output ----------------------------------------------------------------
def emit(args, doc, table):
    if args.output == "json":
        json.dump(doc, sys.stdout, indent=2)
        sys.stdout.write("\n")
    else:
        sys.stdout.write(table(doc) + "\n")
    sys.stdout.flush()


# -- subcommands -----------------------------------------------------------
def cmd_transform(client, args):
    if args.get:
        if args.body or args.paper or args.jacobi is not None or args.masses or args.name:
            raise UsageError("--get ID takes no body nor other options")
        emit(args, client.transform(args.get), tables.transform)
        return EXIT_OK
    body = read_body(args.body)
    spec = transform_spec(args)
    if spec is not None:
        body.update(spec)
    if args.name:
        body["name"] = args.name
    if not body:
        raise UsageError("give a body, --jacobi N, --paper or --get ID")
    emit(args, client.create_transform(body), tables.transform)
    return EXIT_OK


def cmd_stabilize(client, args):
    body = with_transform(read_body(args.body), args)
    for key in ("dynamics", "gamma", "rate", "field"):
        if getattr(args, key) is not None:
            body[key] = getattr(args, key)
    if args.polish:
        body["polish"] = True
    if args.no_polish:
        body["polish"] = False
    if args.pairing is not None:
        body["pairing"] = pairing_of(args.pairing)
    if args.objective is not None:
        body["objective"] = args.objective
    if args.effort_weight is not None:
        body["effort_weight"] = args.effort_weight
    if args.spectrum is not None:
        body["spectrum"] = number_list(args.spectrum, "--spectrum")
    emit(args, client.stabilize(body), tables.stabilizer)
    return EXIT_OK


def pairing_of(text: str):
    """--pairing given|matched|3,0,1,2 (coordinate k driven by agent sigma[k])."""
    if text in ("given", "matched"):
        return text
    try:
        return [int(x) for x in text.split(",")]
    except ValueError:
        raise UsageError("--pairing is given, matched or a comma-separated permutation such as 1,2,0")


def cmd_verify(client, args):
    body = with_transform(read_body(args.body), args)
    if args.d:
        body["d"] = number_list(args.d, "--d")
    if args.d2:
        body["d2"] = number_list(args.d2, "--d2")
    for key in ("dynamics", "gamma"):
        if getattr(args, key) is not None:
            body[key] = getattr(args, key)
    if args.pairing is not None:
        if args.pairing == "matched":
            raise UsageError("verify takes --pairing given or a permutation: the caller's D "
                             "was made for one")
        body["pairing"] = pairing_of(args.pairing)
    if "d" not in body:
        raise UsageError("no D: give a body with \"d\" or --d")
    emit(args, client.verify(body), tables.verdict)
    return EXIT_OK


def follow(what, cancelled, wait, cancel):
    """The finished document of a running job, from wait(report) with its
    progress on stderr as `what`; None when Ctrl-C cancelled it (cancel() is
    called, and "cancelled <cancelled>" said)."""
    progress = Progress()

    def report(fraction):
        progress.update("%s: %3.0f%%" % (what, 100 * fraction))
    try:
        doc = wait(report)
    except KeyboardInterrupt:
        progress.done()
        cancel()
        print("formation: cancelled %s" % cancelled, file=sys.stderr)
        return None
    progress.done()
    return doc


def cmd_simulate(client, args):
    body = read_body(args.body)
    doc = client.simulate(body, wait=False)
    if doc.get("status") == "running" and not args.no_wait:
        run_id = doc["id"]
        doc = follow("simulation %s" % run_id, run_id,
                     lambda report: client.wait_for(run_id, args.poll_interval, report, first=doc),
                     lambda: client.cancel(run_id))
        if doc is None:
            return EXIT_INTERRUPTED
    emit(args, doc, tables.simulation)
    if doc.get("status") in ("failed", "interrupted"):
        print("formation: simulation %s %s: %s" % (doc.get("id"), doc["status"], doc.get("detail", "")),
              file=sys.stderr)
        return EXIT_PROBLEM
    return EXIT_OK


def cmd_sweep(client, args):
    if (args.get or args.cancel) and args.body:
        raise UsageError("--get and --cancel take no body")
    if args.cancel:
        doc = client.cancel_sweep(args.cancel)
        emit(args, doc or {"id": args.cancel, "status": "deleted"}, tables.sweep)
        return EXIT_OK
    doc = client.sweep(args.get) if args.get else client.start_sweep(read_body(args.body))
    sweep_id = doc["id"]
    if doc.get("status") == "running" and not args.no_wait:
        doc = follow("sweep %s" % sweep_id, "sweep %s" % sweep_id,
                     lambda report: client.wait_for_sweep(sweep_id, args.poll_interval, report),
                     lambda: client.cancel_sweep(sweep_id))
        if doc is None:
            return EXIT_INTERRUPTED
    if args.csv:
        with open(args.csv, "w") as f:
            f.write(client.sweep_runs_csv(sweep_id))
    emit(args, doc, tables.sweep)
    return EXIT_OK


def cmd_stream(client, args):
    if args.replay:
        if args.body:
            raise UsageError("--replay ID takes no body")
        stream = client.replay(args.replay, fps=args.fps, speed=args.speed)
    else:
        if not args.body:
            raise UsageError("give a simulation body (a file or -), or --replay ID")
        stream = client.stream(read_body(args.body), fps=args.fps, speed=args.speed)
    progress = Progress()
    count, stopping = 0, False
    with stream:
        if args.frames and args.output == "table":
            print(tables.FRAME_HEADER, flush=True)
        while True:
            try:
                frame = stream.receive()
            except KeyboardInterrupt:
                if stopping:
                    raise  # the second Ctrl-C: leave now (the with closes)
                stopping = True  # the first: stop the run, read its summary
                stream.stop()
                continue
            if frame is None:
                break
            count += 1
            if args.frames:
                if args.output == "json":
                    print(json.dumps(frame, separators=(",", ":")), flush=True)
                else:
                    print(tables.frame(frame), flush=True)
            progress.update("frames %d  t = %s  error %s" % (count, tables.number(frame.get("t")),
                                                             tables.number(frame.get("error"))))
    progress.done()
    if stream.summary is None:
        raise FormationError(None, title="stream closed",
                             detail="closed with code %s before its summary" % stream.close_code)
    if args.output == "json":
        if args.frames:
            print(json.dumps(stream.summary, separators=(",", ":")))
        else:
            json.dump(stream.summary, sys.stdout, indent=2)
            sys.stdout.write("\n")
    else:
        print(tables.stream_summary(stream.summary))
    return EXIT_OK


def cmd_plot(client, args):
    svg = client.plot_svg(args.id)
    if args.output_file == "-":
        sys.stdout.write(svg)
    else:
        try:
            with open(args.output_file, "w", encoding="utf-8") as f:
                f.write(svg)
        except OSError as e:
            raise UsageError("cannot write %s: %s" % (args.output_file, e.strerror or e)) from None
        print("wrote %s (%d bytes)" % (args.output_file, len(svg.encode())), file=sys.stderr)
    return EXIT_OK


def read_token(path):
    """The bearer token from the file (white space at its ends removed), or
    from $FORMATION_AUTH_TOKEN, or None."""
    if path is None:
        return os.environ.get("FORMATION_AUTH_TOKEN") or None
    try:
        with open(path, encoding="utf-8") as f:
            return f.read().strip() or None
    except OSError as e:
        raise UsageError("cannot read %s: %s" % (path, e.strerror or e)) from None


# -- the parser ------------------------------------------------------------
def common_options(parser, suppress):
    """--server, --timeout, --json/--table. Accepted before and after the
    subcommand; after it they are SUPPRESSed unless given, so the
    subparser does not overwrite what was given before it."""
    default = (lambda value: argparse.SUPPRESS) if suppress else (lambda value: value)
    parser.add_argument("--server", metavar="URL",
                        default=default(os.environ.get("FORMATION_SERVER", DEFAULT_SERVER)),
                        help="base URL of formation-server (default: $FORMATION_SERVER or %s)"
                        % DEFAULT_SERVER)
    parser.add_argument("--token-file", metavar="FILE", default=default(None),
                        help="file holding the server's bearer token "
                             "(default: $FORMATION_AUTH_TOKEN, else none)")
    parser.add_argument("--timeout", type=float, metavar="S", default=default(60.0),
                        help="seconds per HTTP request (default 60)")
    out = parser.add_mutually_exclusive_group()
    out.add_argument("--json", dest="output", action="store_const", const="json",
                     default=default(None), help="print JSON (the default when stdout is not a terminal)")
    out.add_argument("--table", dest="output", action="store_const", const="table",
                     default=default(None), help="print a readable table (the default on a terminal)")


def transform_options(parser, by_id=True):
    if by_id:
        parser.add_argument("--transform", metavar="ID", help="a stored transform, by id")
    parser.add_argument("--jacobi", type=int, metavar="N", help="an inline Jacobi transform of N agents")
    parser.add_argument("--masses", metavar="M,M,...", help="masses of --jacobi (default all 1)")
    parser.add_argument("--paper", action="store_true", help="the paper's hexagon transform")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="formation", description="Client of formation-server: transforms, stabilizers, "
        "simulations, streams and plots.", epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    common_options(parser, suppress=False)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    def command(name, func, help, body_help=None):
        p = sub.add_parser(name, help=help, description=help, epilog=EPILOG,
                           formatter_class=argparse.RawDescriptionHelpFormatter)
        common_options(p, suppress=True)
        if body_help:
            p.add_argument("body", nargs="?", metavar="BODY", help=body_help)
        p.set_defaults(func=func, parser=p)
        return p

    p = command("transform", cmd_transform, "create a transform (POST /api/v1/transforms) or show one",
                "JSON file of a TransformSpec, or - for stdin; options below are merged into it")
    transform_options(p, by_id=False)
    p.add_argument("--name", help="a name for the new transform")
    p.add_argument("--get", metavar="ID", help="show the stored transform ID instead")

    p = command("stabilize", cmd_stabilize, "compute a stabilizing D (POST /api/v1/stabilizers)",
                "JSON file of a StabilizerRequest, or -; options below are merged into it")
    transform_options(p)
    p.add_argument("--dynamics", choices=("single", "double"))
    p.add_argument("--gamma", type=float, help="double integrator: D2 = gamma D1")
    p.add_argument("--rate", type=float, help="scale D so that min Re eigenvalue = rate")
    p.add_argument("--field", choices=("real", "complex"), help="entries of D")
    polish = p.add_mutually_exclusive_group()
    polish.add_argument("--polish", action="store_true",
                        help="polish the eigenvalue ratio rho (the default is unpolished)")
    polish.add_argument("--no-polish", action="store_true", help="do not polish (the default)")
    p.add_argument("--pairing", metavar="P",
                   help="matched (chosen by the server: the default), given (coordinate k by "
                        "agent k) or a permutation sigma such as 1,2,0 (coordinate k by agent "
                        "sigma[k])")
    p.add_argument("--objective", choices=("margin", "lq", "transient", "assign"),
                   help="what the design optimises (docs/stabilizers.md)")
    p.add_argument("--effort-weight", type=float, dest="effort_weight",
                   help="r of the LQ cost (default 1)")
    p.add_argument("--spectrum", metavar="LIST",
                   help="with --objective assign: the eigenvalues wanted, 1,2,3 or a JSON array")

    p = command("verify", cmd_verify, "verify a D (POST /api/v1/stabilizers/verify)",
                "JSON file of a VerifyRequest, or -; options below are merged into it")
    transform_options(p)
    p.add_argument("--d", metavar="LIST", help="the diagonal of D: 1,2,3 or a JSON array ([re, im] entries)")
    p.add_argument("--d2", metavar="LIST", help="double integrator: the diagonal of D2")
    p.add_argument("--dynamics", choices=("single", "double"))
    p.add_argument("--gamma", type=float, help="double integrator: D2 = gamma D")
    p.add_argument("--pairing", metavar="P",
                   help="the pairing D was made for: given (the default) or a permutation "
                        "sigma such as 1,2,0 (coordinate k by agent sigma[k])")

    p = command("simulate", cmd_simulate, "run a simulation (POST /api/v1/simulations)",
                "JSON file of a SimulationRequest, or -")
    p.add_argument("--no-wait", action="store_true",
                   help="print the 202 document of a long run instead of waiting for it")
    p.add_argument("--poll-interval", type=float, default=0.2, metavar="S",
                   help="seconds between polls of a long run (default 0.2)")

    p = command("sweep", cmd_sweep,
                "run a sweep (POST /api/v1/sweeps): a simulation over a grid of values or "
                "over seeded random initial positions, and what its runs add up to",
                "JSON file of a SweepRequest, or -")
    p.add_argument("--get", metavar="ID", help="follow or show the sweep ID instead")
    p.add_argument("--cancel", metavar="ID",
                   help="cancel the sweep ID (runs to go), or delete it (finished)")
    p.add_argument("--no-wait", action="store_true",
                   help="print the 202 document (or the sweep as it is) instead of waiting")
    p.add_argument("--poll-interval", type=float, default=0.5, metavar="S",
                   help="seconds between polls (default 0.5)")
    p.add_argument("--csv", metavar="FILE", help="also save every run's figures as CSV")

    p = command("stream", cmd_stream, "stream a live run (/api/v1/stream) or replay a stored one",
                "JSON file of a SimulationRequest, or - (a live run)")
    p.add_argument("--replay", metavar="ID", help="replay the stored simulation ID")
    p.add_argument("--fps", type=rate, default=30, help="frames per wall second, or max (default 30)")
    p.add_argument("--speed", type=rate, default=1,
                   help="simulated seconds per wall second, or max (default 1)")
    p.add_argument("--frames", action="store_true",
                   help="print every frame on stdout (JSON: one line each, then the summary line)")

    p = command("plot", cmd_plot, "save the SVG plot of a simulation (GET .../plot.svg)")
    p.add_argument("id", metavar="ID", help="a simulation id")
    p.add_argument("-o", "--output", dest="output_file", default="-", metavar="FILE",
                   help="where to write the SVG (default -: stdout)")
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.output is None:
        args.output = "table" if sys.stdout.isatty() else "json"
    try:
        token = read_token(args.token_file)
    except UsageError as e:
        parser.error(str(e))
    client = Client(args.server, timeout=args.timeout, token=token)
    try:
        return args.func(client, args)
    except UsageError as e:
        args.parser.error(str(e))  # exits 2 with the subcommand's usage
    except FormationError as e:
        print("formation: %s" % e, file=sys.stderr)
        if e.status is None:
            return EXIT_UNREACHABLE
        return EXIT_NO_STABILIZER if e.no_stabilizer else EXIT_PROBLEM
    except KeyboardInterrupt:
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        # the reader went away (| head): not an error of ours; keep Python
        # from complaining again when it flushes stdout at exit
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
