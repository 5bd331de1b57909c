"""Benchmark: seconds per step and phase breakdown of cases/slosh.yaml on 1 and 2 ranks.

    .venv/bin/python -m bench bench_slosh [--steps 500] [--repeat 3] [--ranks 1 2]

Each configuration runs ``--repeat`` times (interleaved, so that machine noise hits all of
them alike); the table shows medians.  Timings exclude Numba warm-up (``wall_seconds`` in
summary.json); ``full 20 s`` extrapolates seconds/step to the 20 000 steps of the case.
"""

import argparse
import json
import os
import statistics
import subprocess
import tempfile

from sph_petsc.runner import mpi_env, mpirun
from bench.common import ROOT, median_shares
from sph_petsc.timing import PHASES


def run(ranks, steps, out, extra):
    cmd = mpirun(ranks, "-m", "sph_petsc", os.path.join(ROOT, "cases", "slosh.yaml"), "--out", out, "--quiet",
                 "--set", f"time.t_end={steps * 1e-3}", "--set", "output.snapshots=false") + extra
    subprocess.run(cmd, check=True, env=mpi_env(), cwd=ROOT)
    with open(os.path.join(out, "summary.json")) as fh:
        return json.load(fh)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=500)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--ranks", type=int, nargs="+", default=[1, 2])
    ap.add_argument("petsc", nargs=argparse.REMAINDER, help="PETSc options after --, e.g. -- -ksp_rtol 1e-6")
    args = ap.parse_args()
    extra = [a for a in args.petsc if a != "--"]
    results = {r: [] for r in args.ranks}
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.repeat):
            for r in args.ranks:
                results[r].append(run(r, args.steps, os.path.join(tmp, f"r{r}_{k}"), extra))
    print(f"slosh.yaml, {args.steps} steps, median of {args.repeat}, PETSc options: {' '.join(extra) or '(defaults)'}")
    head = ["ranks", "ms/step", "full 20 s [s]", "PPE its"] + [f"{p} %" for p in PHASES]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    base = None
    for r in args.ranks:
        runs = results[r]
        sps = statistics.median(s["seconds_per_step"] for s in runs)
        base = base or sps
        its = statistics.median(s["ppe_iterations_mean"] for s in runs)
        shares = list(median_shares(runs).values())
        row = [str(r), f"{1e3 * sps:.2f}", f"{2e4 * sps:.0f}", f"{its:.1f}"] + [f"{v:.0f}" for v in shares]
        print("| " + " | ".join(row) + " |")
    if len(args.ranks) > 1:
        print(f"speed-up {args.ranks[0]} -> {args.ranks[-1]} ranks: "
              f"{statistics.median(s['seconds_per_step'] for s in results[args.ranks[0]]) / statistics.median(s['seconds_per_step'] for s in results[args.ranks[-1]]):.2f}x")


if __name__ == "__main__":
    main()
