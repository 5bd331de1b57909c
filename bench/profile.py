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

import argparse
import os
import statistics
import sys
import tempfile

from sph_petsc.run.runner import run_case

from bench.common import ROOT, write_results
from sph_petsc.post.analysis import median_shares
from sph_petsc.core.timing import PHASES


def cases(small_steps, large_steps):
    return {
        "slosh": ("slosh.yaml", [f"time.t_end={small_steps * 1e-3}", "output.snapshots=false"]),
        "wave_153k": ("standing_wave.yaml", ["particles.spacing=0.00125", f"time.t_end={large_steps * 1e-3}",
                                             "output.snapshots=false"]),
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--small-steps", type=int, default=300)
    ap.add_argument("--large-steps", type=int, default=10)
    ap.add_argument("--ranks", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--out", default=os.path.join(ROOT, "bench", "results"))
    ap.add_argument("--smoke", action="store_true", help="slosh only, 10 steps, once (CI)")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    todo = cases(10 if args.smoke else args.small_steps, args.large_steps)
    if args.smoke:
        todo = {"slosh": todo["slosh"]}
        args.repeat = 1
    runs = {(c, r): [] for c in todo for r in args.ranks}
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.repeat):
            for cname, (case, over) in todo.items():
                for r in args.ranks:
                    s = run_case(case, os.path.join(tmp, f"{cname}_{r}_{k}"), over, r)
                    if s.get("status") != "ok":
                        sys.exit(f"profile: {cname} on {r} rank(s) failed: {s.get('status')}")
                    runs[(cname, r)].append(s)
                    print(f"{cname} {r} rank(s): {1e3 * s['seconds_per_step']:.2f} ms/step", flush=True)
    head = ["case", "particles", "ranks", "ms/step", "speed-up"] + [f"{p} %" for p in PHASES] + \
           ["assembly / solve", "peak memory [MB]"]
    rows = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    raw = []
    for cname in todo:
        base = None
        for r in args.ranks:
            ss = runs[(cname, r)]
            ms = statistics.median(1e3 * s["seconds_per_step"] for s in ss)
            base = base or ms
            shares = list(median_shares(ss).values())
            ratio = statistics.median(s["phase_seconds"]["ppe_assembly"] / s["phase_seconds"]["ppe_solve"] for s in ss)
            peak = statistics.median(s["peak_memory_bytes"] for s in ss)
            n = ss[0]["n_fluid"] + ss[0]["n_wall"]
            raw.append({"case": cname, "particles": n, "ranks": r, "ms_per_step": ms, "speedup": base / ms,
                        "shares": dict(zip(PHASES, shares)), "assembly_over_solve": ratio, "peak_bytes": peak})
            rows.append(f"| {cname} | {n} | {r} | {ms:.2f} | {base / ms:.2f} | "
                        + " | ".join(f"{v:.0f}" for v in shares) + f" | {ratio:.2f} | {peak / 2 ** 20:.0f} |")
    table = "\n".join(rows)
    if len(todo) > 1:
        lines = []
        for r in args.ranks:
            a, b = [x for x in raw if x["ranks"] == r][:2]
            slope = (b["peak_bytes"] - a["peak_bytes"]) / (b["particles"] - a["particles"])
            lines.append(f"peak memory per particle on {r} rank(s) (slope small -> large case): {slope:.0f} bytes")
            raw.append({"ranks": r, "bytes_per_particle": slope})
        table += "\n\n" + "\n".join(lines)
    write_results(args.out, "profile_smoke" if args.smoke else "profile", table, raw)


if __name__ == "__main__":
    main()
