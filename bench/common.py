"""What the benchmarks share: the median of repeated runs and the phase table of a run.

A run is read through its ``summary.json`` (:func:`accuracy.run_case` returns it); the
phases are the PETSc log stages of :mod:`sph_petsc.timing` (max over ranks), shown in
milliseconds per step, with the time of the loop outside the phases as "rest".
"""

import statistics

from sph_petsc.timing import PHASES


def median_run(summaries):
    """The summary with the median wall time among those whose status is ok, or None."""
    ok = sorted((s for s in summaries if s.get("status") == "ok"), key=lambda s: s["wall_seconds"])
    return ok[len(ok) // 2] if ok else None


def phase_row(summary):
    """ms per step of each phase and of the rest of the time loop."""
    steps = max(summary.get("steps", 0), 1)
    ph = summary.get("phase_seconds", {})
    row = {k: 1e3 * ph.get(k, 0.0) / steps for k in PHASES}
    row["rest"] = 1e3 * summary["wall_seconds"] / steps - sum(row.values())
    return row


def phase_table(runs):
    """Markdown table of the phases of ``runs``, a list of (label, summary)."""
    head = "| run | steps | ms/step | " + " | ".join(PHASES) + " | rest |"
    lines = ["Phases in ms per step (max over ranks):", "", head, "|" + "---|" * (len(PHASES) + 4)]
    for label, s in runs:
        if s is None or s.get("status") != "ok":
            lines.append(f"| {label} | {'' if s is None else s.get('status', '')[:40]} |" + " |" * (len(PHASES) + 2))
            continue
        row = phase_row(s)
        lines.append(f"| {label} | {s['steps']} | {1e3 * s['wall_seconds'] / max(s['steps'], 1):.2f} | "
                     + " | ".join(f"{row[k]:.2f}" for k in PHASES) + f" | {row['rest']:.2f} |")
    return "\n".join(lines)


def median_shares(summaries, phases=PHASES):
    """The median over ``summaries`` of each phase's share of the time loop, in per cent."""
    return {p: statistics.median(100 * s["phase_seconds"][p] / s["wall_seconds"] for s in summaries) for p in phases}
