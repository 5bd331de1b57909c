"""The seed's slosh at its fixed step against ``time.dt: auto``, as ensembles.

    .venv/bin/python -m bench slosh_dt [--ranks 1] [--jobs 1] [--t-end 20] [--out bench/results]

``cases/slosh.yaml`` (the seed's tank, 3162 particles, 20 s) with ``time.dt`` = 1e-3 s (the
seed's) and ``auto`` (``sph_petsc.timestep.stable_dt``), each as an ensemble of three members
that differ only in the PPE tolerance (``solver.rtol`` = 1e-7, 1e-8, 1e-9): a perturbation far
below the discretisation error, so the spread of the members measures how far a single run's
wall rise can be trusted.  For each run: the largest rise at the left and right walls over the
whole run and over 10-20 s (the steady forced response), the steps, the mean step and the wall
time.  For each ensemble: mean and spread (max - min) of every number.

With ``--jobs 2`` two runs go at once (one per core); their wall times are then comparable with
each other but not with runs made alone.  Writes OUT/slosh_dt.md and .json.
"""

import argparse
import os
import tempfile
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from sph_petsc.runner import run_case

from bench.common import ROOT, write_results
from sph_petsc.analysis import ensemble
from sph_petsc.plot import load_run

STEPS = ("1e-3", "auto")
RTOLS = ("1e-7", "1e-8", "1e-9")


def rise(out, t_from):
    """Largest left and right wall elevations at t >= t_from, from wall_elevation.csv."""
    d = load_run(out)[1]
    k = d[:, 0] >= t_from - 1e-9
    return float(np.nanmax(d[k, 1])), float(np.nanmax(d[k, 2]))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ranks", type=int, default=1)
    ap.add_argument("--jobs", type=int, default=1, help="runs at once")
    ap.add_argument("--t-end", type=float, default=20.0)
    ap.add_argument("--out", default=os.path.join(ROOT, "bench", "results"))
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    t_from = min(10.0, args.t_end / 2)
    runs = [(dt, rtol) for dt in STEPS for rtol in RTOLS]

    with tempfile.TemporaryDirectory() as tmp:
        def one(member):
            dt, rtol = member
            out = os.path.join(tmp, f"dt{dt}_rtol{rtol}")
            s = run_case("slosh.yaml", out, [f"time.dt={dt}", f"solver.rtol={rtol}", f"time.t_end={args.t_end}",
                                             "output.snapshots=false"], args.ranks)
            r = {"dt": dt, "rtol": rtol, "status": s["status"], "steps": s["steps"], "wall_seconds": s["wall_seconds"],
                 "dt_mean": s.get("dt_mean", float("nan")), "dt_min": s.get("dt_min", float("nan")),
                 "dt_max": s.get("dt_max", float("nan"))}
            if s["status"] == "ok":
                r["rise_left"], r["rise_right"] = rise(out, 0.0)
                r["rise_left_late"], r["rise_right_late"] = rise(out, t_from)
            print(r, flush=True)
            return r

        with ThreadPoolExecutor(args.jobs) as pool:
            res = list(pool.map(one, runs))

    keys = ("rise_left", "rise_right", "rise_left_late", "rise_right_late", "steps", "dt_mean", "wall_seconds")
    lines = [f"`cases/slosh.yaml` to {args.t_end:g} s on {args.ranks} rank(s), {args.jobs} run(s) at once; "
             f"members differ in solver.rtol ({', '.join(RTOLS)}); 'late' = {t_from:g}-{args.t_end:g} s.", "",
             "| dt | rtol | status | max rise L [m] | max rise R [m] | late L [m] | late R [m] | steps | mean dt [s] "
             "| wall [s] |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in res:
        lines.append(f"| {r['dt']} | {r['rtol']} | {r['status'][:40]} | " + " | ".join(
            f"{r.get(k, float('nan')):.4f}" for k in keys[:4]) +
            f" | {r['steps']} | {r['dt_mean']:.2e} | {r['wall_seconds']:.0f} |")
    lines += ["", "| dt | " + " | ".join(f"{k}: mean, spread" for k in keys) + " |",
              "|---|" + "---|" * len(keys)]
    summary = {}
    for dt in STEPS:
        ok = [r for r in res if r["dt"] == dt and r["status"] == "ok"]
        stats = {k: ensemble([r[k] for r in ok]) for k in keys} if ok else {}
        summary[dt] = {k: (stats[k]["mean"], stats[k]["spread"]) if ok else (float("nan"), float("nan"))
                       for k in keys}
        lines.append(f"| {dt} ({len(ok)} ok) | " + " | ".join(
            f"{m:.4g} ± {sp / 2:.2g}" for m, sp in summary[dt].values()) + " |")
    lines += ["", "(mean ± half the spread; the spread is max - min over the members.)"]
    write_results(args.out, "slosh_dt", "\n".join(lines), {"runs": res, "ensembles": summary})


if __name__ == "__main__":
    main()
