"""Phase profile, parallel speed-up and peak memory: a small and a large case on 1 and 2 ranks.

    .venv/bin/python -m bench profile [--repeat 3] [--small-steps 300] [--large-steps 10]
                                      [--out bench/results] [--smoke]

Cases: ``cases/slosh.yaml`` (3162 particles) for ``--small-steps`` steps, and the 2D
standing wave at dx = 1.25 mm (153 600 fluid particles) for ``--large-steps`` steps.  Each
(case, ranks) runs ``--repeat`` times, interleaved so that machine noise hits all alike; the
table shows medians of ms/step and of each phase's share of the time-stepping wall time
(phases are PETSc log stages; max over ranks, so the shares of a 2-rank run can add to
more than 100 % less the unaccounted rest).  Speed-up is t(1 rank) / t(2 ranks) of the
median ms/step.  Memory: the peak resident set summed over ranks (``peak_memory_bytes``
of summary.json), and per particle as the slope between the two cases on the same rank
count, (peak_large - peak_small) / (N_large - N_small), which removes the fixed footprint
of Python, PETSc, hypre and the Numba kernels.  Writes ``OUT/profile.md`` and ``.json``.
"""

import statistics

from bench.study import PARTICLES, Column, Study, Variant, cell, over_repeats
from sph_petsc.core.timing import PHASES
from sph_petsc.post.analysis import median_shares


def cases(small_steps, large_steps):
    return {
        "slosh": ("slosh.yaml", [f"time.t_end={small_steps * 1e-3}", "output.snapshots=false"]),
        "wave_153k": ("standing_wave.yaml", ["particles.spacing=0.00125", f"time.t_end={large_steps * 1e-3}",
                                             "output.snapshots=false"]),
    }


def variants(a):
    todo = cases(10 if a.smoke else a.small_steps, a.large_steps)
    return [Variant(f"{name} {r} rank(s)", over, r, case=case, group=name, once=a.smoke,
                    cells={"case_name": name, "ranks": r})
            for name, (case, over) in todo.items() if not a.smoke or name == "slosh" for r in a.ranks]


def ms(s):
    return statistics.median(1e3 * r["seconds_per_step"] for r in s["_repeats"])


def peak(s):
    return statistics.median(r["peak_memory_bytes"] for r in s["_repeats"])


def memory(medians, args):
    """Per rank count, the slope of the peak memory between the small and the large case."""
    if args.smoke:
        return []
    lines = []
    for r in args.ranks:
        a, b = [m for m in medians.values() if m["_v"]["ranks"] == r][:2]
        slope = (peak(b) - peak(a)) / (b["n_fluid"] + b["n_wall"] - a["n_fluid"] - a["n_wall"])
        lines.append(f"peak memory per particle on {r} rank(s) (slope small -> large case): {slope:.0f} bytes")
    return lines


STUDY = Study(
    name="profile", doc=__doc__, case=None, variants=variants, repeats=3, lead=False, phases=False, footer=memory,
    title=lambda a, runs: "", filename=lambda a: "profile_smoke" if a.smoke else "profile",
    options=[(("--small-steps",), dict(type=int, default=300)), (("--large-steps",), dict(type=int, default=10)),
             (("--ranks",), dict(type=int, nargs="+", default=[1, 2])),
             (("--smoke",), dict(action="store_true", help="slosh only, 10 steps, once (CI)"))],
    columns=[cell("case_name", "case"), PARTICLES, cell("ranks"), Column("ms/step", ms, "{:.2f}"),
             Column("speed-up", lambda r, g, k: ms(g[0]) / ms(r), "{:.2f}", cross=True)]
    + [Column(f"{p} %", (lambda p: lambda s: median_shares(s["_repeats"])[p])(p), "{:.0f}") for p in PHASES]
    + [over_repeats("assembly / solve", lambda s: s["phase_seconds"]["ppe_assembly"] / s["phase_seconds"]["ppe_solve"]),
       Column("peak memory [MB]", lambda s: peak(s) / 2 ** 20, "{:.0f}")])
main = STUDY.main

if __name__ == "__main__":
    main()
