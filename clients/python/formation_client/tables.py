"""Readable renderings of the server's documents for `formation ... --table`.

Only what a person checks at a glance: ids, verdicts, eigenvalues, D and the
run summary. --json prints everything the server sent.
"""
from __future__ import annotations


def number(value) -> str:
    """A number in 6 significant digits; None (JSON null) as "-"."""
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    return "%.6g" % value


def complex_pair(value) -> str:
    """[re, im] as 1.5-0.25i (a real one without the imaginary part)."""
    if isinstance(value, (int, float)):
        return number(value)
    re, im = value
    if im == 0:
        return number(re)
    return "%s%s%si" % (number(re), "-" if im < 0 else "+", number(abs(im)))


def rows(pairs) -> str:
    """Label/value lines; a list value becomes one indented line per item."""
    pairs = [(label, value) for label, value in pairs if value is not None]
    width = max((len(label) for label, value in pairs if not isinstance(value, list)), default=0)
    lines = []
    for label, value in pairs:
        if isinstance(value, list):
            lines.append(label)
            lines.extend("  %s" % item for item in value)
        else:
            lines.append("%-*s  %s" % (width, label, value))
    return "\n".join(lines)


def indexed(values, render=complex_pair) -> list:
    return ["[%d] %s" % (i, render(v)) for i, v in enumerate(values)]


def transform(doc: dict) -> str:
    return rows([
        ("transform", "%s  (%s, n = %s)" % (doc.get("id"), doc.get("kind"), doc.get("n"))),
        ("name", doc.get("name")),
        ("condition number", number(doc.get("condition_number"))),
        ("leading minors vanish", number(doc.get("leading_minors_vanish"))),
        ("nested ordering", " ".join(str(i) for i in doc.get("nested_ordering", []))),
        ("eigenvalues", indexed(doc.get("eigenvalues", []))),
    ])


def verification(doc: dict) -> list:
    """The verdict lines shared by a stabilizer and a verification."""
    certificate = doc.get("certificate") or {}
    return [
        ("stable", number(doc.get("stable"))),
        ("min Re eigenvalue", number(doc["min_real_part"]) if "min_real_part" in doc else None),
        ("eigenvalue ratio", number(doc["eigenvalue_ratio"]) if "eigenvalue_ratio" in doc else None),
        ("min Re sigma", number(doc["sigma_min_real_part"])
         if "sigma_min_real_part" in doc else None),
        ("sigma eigenvalue ratio", number(doc["sigma_eigenvalue_ratio"])
         if "sigma_eigenvalue_ratio" in doc else None),
        ("certified", number(certificate.get("certified")) if certificate else None),
        ("gamma", number(doc["gamma"]) if "gamma" in doc else None),
        ("gamma min", number(doc["gamma_min"]) if "gamma_min" in doc else None),
        ("decay rate", number(doc["decay_rate"]) if "decay_rate" in doc else None),
        ("eigenvalues of D inv(Phi)", indexed(doc.get("eigenvalues", []))),
        ("closed-loop eigenvalues", indexed(doc.get("closed_loop_eigenvalues", []))),
    ]


def stabilizer(doc: dict) -> str:
    return rows([
        ("stabilizer", "%s  (%s, transform %s)" % (
            doc.get("id"), doc.get("dynamics"),
            doc.get("transform_id") or (doc.get("transform") or {}).get("kind"))),
        *verification(doc),
        ("pairing", " ".join(str(i) for i in doc["pairing"]) if "pairing" in doc else None),
        ("objective", doc.get("objective")),
        *quality(doc.get("quality")),
        ("D", indexed(doc.get("d", []))),
        ("D2", indexed(doc["d2"]) if "d2" in doc else None),
    ])


def quality(q) -> list:
    """The quality report's lines (docs/stabilizers.md); none without a report."""
    if not q:
        return []
    peak = q.get("transient_peak") or {}
    return [
        ("decay rate", number(q.get("decay_rate"))),
        ("certified decay rate", number(q.get("certified_decay_rate"))),
        ("transient peak", "%s .. %s at t = %s" % (
            number(peak.get("lower")), number(peak.get("upper")), number(peak.get("time")))),
        ("LQ cost / optimum", "%s / %s = %s" % (
            number(q.get("lq_cost")), number(q.get("lq_optimum")), number(q.get("lq_ratio")))),
        ("stability radius", "%s (%s of |K|)" % (
            number(q.get("stability_radius")), number(q.get("relative_stability_radius")))),
        ("delay margin", number(q["delay_margin"]) if q.get("delay_margin") is not None
         else q.get("delay_margin_reason")),
        ("sampling limit", number(q["sampling_limit"]) if q.get("sampling_limit") is not None
         else q.get("sampling_limit_reason")),
        ("gain norm", number(q.get("gain_norm"))),
        ("gain spread", number(q.get("gain_spread"))),
    ]


def verdict(doc: dict) -> str:
    return rows(verification(doc))


def summary(s: dict) -> list:
    """The summary lines of a run (GET /api/v1/simulations/{id} "summary")."""
    steps = number(s.get("steps"))
    if s.get("rejected_steps"):
        steps += " (%s rejected)" % number(s["rejected_steps"])
    min_distance = number(s.get("min_distance"))
    if s.get("min_distance") is not None and "min_distance_time" in s:
        min_distance += " (t = %s)" % number(s["min_distance_time"])
    return [
        ("stop", s.get("stop")),
        ("final error", number(s.get("final_error"))),
        ("tail error", number(s.get("tail_error"))),
        ("settling time", number(s.get("settling_time"))),
        ("min distance", min_distance),
        ("collisions", number(s.get("collisions"))),
        ("avoidance events", number(s.get("avoidance_events"))),
        ("steps", steps),
        ("wall time ms", number(s.get("wall_time_ms"))),
        ("off goal", ["agent %s: %s" % (o.get("agent"), number(o.get("distance")))
                      for o in s["off_goal"]] if s.get("off_goal") else None),
        ("warnings", list(s["warnings"]) if s.get("warnings") else None),
    ]


def simulation(doc: dict) -> str:
    head = [("simulation", doc.get("id")), ("status", doc.get("status")),
            ("progress", "%.0f%%" % (100 * doc["progress"]) if "progress" in doc else None),
            ("samples", number(doc["samples"]) if "samples" in doc else None),
            ("detail", doc.get("detail"))]
    return rows(head + summary(doc.get("summary") or {}))


def spread(d) -> str | None:
    """An aggregate's distribution as "min … p50 … max" (None for none)."""
    if not d:
        return None
    return "min %s, p5 %s, p50 %s, p95 %s, max %s" % tuple(
        number(d.get(k)) for k in ("min", "p5", "p50", "p95", "max"))


def sweep(doc: dict) -> str:
    """GET /api/v1/sweeps/{id}: progress and what the runs add up to."""
    counts = doc.get("counts") or {}
    a = doc.get("aggregate") or {}
    fraction = a.get("converged_fraction")
    return rows([
        ("sweep", doc.get("id")), ("status", doc.get("status")),
        ("progress", "%.0f%% of %s runs" % (100 * doc.get("progress", 0), number(doc.get("runs")))),
        ("runs", "%s done, %s running, %s queued, %s cancelled" % tuple(
            number(counts.get(k)) for k in ("done", "running", "queued", "cancelled"))),
        ("converged", "%s (%s)" % (number(a.get("converged")),
                                   "-" if fraction is None else "%.1f%%" % (100 * fraction))),
        ("failed", number(a.get("failed"))),
        ("with collisions", "%s runs, %s collisions" % (number(a.get("runs_with_collisions")),
                                                      number(a.get("collisions")))),
        ("min distance", spread(a.get("min_distance"))),
        ("settling time", spread(a.get("settling_time"))),
        ("unsettled", number(a.get("unsettled"))),
        ("final error", spread(a.get("final_error"))),
    ])


def stream_summary(message: dict) -> str:
    return rows([("simulation", message.get("simulation_id"))]
                + summary(message.get("summary") or {}))


FRAME_HEADER = "%10s  %12s  %12s  %s" % ("t", "error", "min distance", "dropped")


def frame(f: dict) -> str:
    return "%10s  %12s  %12s  %s" % (number(f.get("t")), number(f.get("error")),
                                     number(f.get("min_distance")), f.get("dropped", ""))
