"""Shared by the examples: the client import from the checkout, command-line
options, verdicts, complex-number formatting and a little linear algebra
(standard library only) for checking what the server answers."""
import argparse
import cmath
import os
import sys

EXAMPLES = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(EXAMPLES)
sys.path.insert(0, os.path.join(REPO, "clients", "python"))

try:
    from formation_client import Client, FormationError  # noqa: F401 (re-exported)
except ImportError as exc:  # pragma: no cover - explained to the user
    sys.exit("cannot import formation_client from %s: %s"
             % (os.path.join(REPO, "clients", "python"), exc))

DEFAULT_SERVER = "http://127.0.0.1:8080"

__all__ = ["Client", "FormationError", "parser", "Verdict", "Verdicts", "finish", "run_script",
           "cx", "cvec", "cmat", "as_json", "fc", "fn", "problem_slug", "det", "matmul", "matvec",
           "identity_residual", "leading_minors", "norm", "pair_distances", "quadratic_roots",
           "save_svg"]


def parser(description):
    p = argparse.ArgumentParser(description=description)
    p.add_argument("--server", default=DEFAULT_SERVER,
                   help="base URL of formation-server (default %(default)s)")
    p.add_argument("--svg", metavar="OUT",
                   help="save the server's plot (GET /api/v1/simulations/{id}/plot.svg) here")
    return p


# --------------------------------------------------------------- verdicts

class Verdict:
    def __init__(self, name, ok, text):
        self.name, self.ok, self.text = name, bool(ok), text

    def __repr__(self):
        return "%s %s: %s" % ("PASS" if self.ok else "FAIL", self.name, self.text)


class Verdicts(list):
    """Collects the checks an example makes and prints each as it is made."""

    def check(self, name, ok, text):
        v = Verdict(name, ok, text)
        self.append(v)
        print("  verdict %s" % v)
        return v.ok

    def failed(self):
        return [v for v in self if not v.ok]


def finish(verdicts):
    """Prints the tally; returns the exit code (0 when every verdict passed)."""
    bad = verdicts.failed()
    print()
    print("%d verdicts, %d failed%s" % (len(verdicts), len(bad),
                                        "" if not bad else ": " + ", ".join(v.name for v in bad)))
    return 1 if bad else 0


# --------------------------------------------------------------- numbers

def cx(value):
    """[re, im] (or a bare number) as a Python complex."""
    if isinstance(value, (int, float)):
        return complex(value, 0.0)
    return complex(value[0], value[1])


def cvec(values):
    return [cx(v) for v in values]


def cmat(rows):
    return [cvec(r) for r in rows]


def as_json(z):
    return [z.real, z.imag]


def fc(z, digits=4):
    """A complex number, compactly: 1.2, -0.3i, 1.2-0.3i."""
    z = complex(z)
    re, im = z.real, z.imag
    tiny = 1e-12 * max(1.0, abs(z))
    if abs(im) <= tiny:
        return "%.*g" % (digits, re)
    if abs(re) <= tiny:
        return "%.*gi" % (digits, im)
    return "%.*g%+.*gi" % (digits, re, digits, im)


def fn(x, digits=3):
    if x is None:
        return "none"
    return "%.*g" % (digits, x)


def problem_slug(err):
    """The slug of a FormationError (urn:formation:problem:<slug>)."""
    p = getattr(err, "problem", None)
    if isinstance(p, dict):
        p = p.get("type", "")
    p = p or ""
    return p.rsplit(":", 1)[-1]


# --------------------------------------------------------------- linear algebra

def det(m):
    """Determinant by Gaussian elimination with partial pivoting (complex)."""
    a = [row[:] for row in m]
    n = len(a)
    result = complex(1.0)
    for k in range(n):
        p = max(range(k, n), key=lambda i: abs(a[i][k]))
        if a[p][k] == 0:
            return complex(0.0)
        if p != k:
            a[k], a[p] = a[p], a[k]
            result = -result
        result *= a[k][k]
        for i in range(k + 1, n):
            f = a[i][k] / a[k][k]
            if f != 0:
                for j in range(k, n):
                    a[i][j] -= f * a[k][j]
    return result


def matmul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(len(b))) for j in range(len(b[0]))]
            for i in range(len(a))]


def matvec(a, x):
    return [sum(aij * xj for aij, xj in zip(row, x)) for row in a]


def identity_residual(m):
    """max |m_ij − δ_ij|."""
    return max(abs(m[i][j] - (1.0 if i == j else 0.0))
               for i in range(len(m)) for j in range(len(m)))


def leading_minors(a, order=None):
    """det of the leading k×k blocks of P a Pᵀ (P the permutation `order`)."""
    n = len(a)
    order = list(range(n)) if order is None else order
    p = [[a[i][j] for j in order] for i in order]
    return [det([row[:k] for row in p[:k]]) for k in range(1, n + 1)]


def norm(v):
    return sum(abs(x) ** 2 for x in v) ** 0.5


def pair_distances(points):
    return [abs(points[i] - points[j])
            for i in range(len(points)) for j in range(i + 1, len(points))]


def quadratic_roots(b, c):
    """Roots of λ² + bλ + c (complex b, c)."""
    s = cmath.sqrt(b * b - 4 * c)
    return (-b + s) / 2, (-b - s) / 2


def save_svg(client, simulation_id, path):
    """Writes the server's plot of a run; False (and why) when it cannot."""
    try:
        svg = client.plot_svg(simulation_id)
    except FormationError as e:
        print("  (no plot: %s %s)" % (e.status, e.detail or e.title))
        return False
    data = svg if isinstance(svg, bytes) else svg.encode("utf-8")
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    with open(path, "wb") as f:
        f.write(data)
    print("  plot of %s saved to %s (%d bytes)" % (simulation_id, path, len(data)))
    return True


def run_script(main):
    """The scripts' entry point: runs main(), prints the tally, returns the
    exit code (0 all verdicts passed, 1 some failed, 2 no server)."""
    try:
        verdicts = main()
    except FormationError as e:
        if e.status is None:
            print("%s\nIs formation-server running? Start it with scripts/run.sh or "
                  "build/dev/server/formation-server --port 8080 (examples/README.md), "
                  "or pass --server URL." % e, file=sys.stderr)
            return 2
        raise
    return finish(verdicts)
