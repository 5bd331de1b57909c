"""The seed's 20 s sloshing case, whole, at its fixed step and with ``time.dt: auto``.

    .venv/bin/python -m bench headline [--ranks 2] [--repeat 1] [--out bench/results]

``cases/slosh.yaml`` (3162 particles, 20 s) run through the CLI, one run at a time, without
snapshots: at the seed's Δt = 1e-3 s and with the adaptive step.  For each: the wall time of
the time loop (``wall_seconds``: after start-up and the Numba warm-up), ms per step, PPE
iterations, preconditioner set-ups, and the largest wall rise.  With ``--repeat N`` the
median of N runs of each, interleaved.  Writes OUT/headline.md and .json.
"""

import argparse
import os
import tempfile

import numpy as np

from sph_petsc.runner import run_case

from bench.common import ROOT, write_results
from bench.common import median_run, phase_table

STEPS = ("1e-3", "auto")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ranks", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--t-end", type=float, default=20.0)
    ap.add_argument("--out", default=os.path.join(ROOT, "bench", "results"))
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    runs = {dt: [] for dt in STEPS}
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.repeat):
            for dt in STEPS:
                s = run_case("slosh.yaml", os.path.join(tmp, f"{dt}_{k}"),
                             [f"time.dt={dt}", f"time.t_end={args.t_end}", "output.snapshots=false"], args.ranks)
                runs[dt].append(s)
                print(dt, s["status"], f"{s['wall_seconds']:.1f} s", flush=True)
    version = runs[STEPS[0]][0].get("version", "?")
    lines = [f"sph_petsc {version}: `cases/slosh.yaml`, {args.t_end:g} s, {args.ranks} ranks, no snapshots, "
             f"median of {args.repeat} run(s) each, one run at a time.", "",
             "| time step | status | wall [s] | steps | ms/step | PPE its mean | PC set-ups | max rise L / R [cm] |",
             "|---|---|---|---|---|---|---|---|"]
    raw = {}
    for dt in STEPS:
        ok = [s for s in runs[dt] if s["status"] == "ok"]
        if not ok:
            lines.append(f"| {dt} | {runs[dt][0]['status'][:60]} | | | | | | |")
            continue
        med = median_run(ok)
        raw[dt] = {k: med.get(k) for k in ("wall_seconds", "steps", "ppe_iterations_mean", "ppe_setups",
                                           "ppe_retries", "max_wall_elevation_left", "max_wall_elevation_right",
                                           "version", "phase_seconds", "status")}
        raw[dt]["wall_seconds_all"] = [s["wall_seconds"] for s in ok]
        lines.append(f"| {dt} | ok | {med['wall_seconds']:.1f} | {med['steps']} | "
                     f"{1000 * med['wall_seconds'] / med['steps']:.2f} | {med['ppe_iterations_mean']:.1f} | "
                     f"{med.get('ppe_setups', float('nan'))} | {100 * med['max_wall_elevation_left']:.1f} / "
                     f"{100 * med['max_wall_elevation_right']:.1f} |")
    if len(raw) == 2:
        lines += ["", f"auto / fixed wall time: {raw['auto']['wall_seconds'] / raw['1e-3']['wall_seconds']:.2f}"]
    lines += ["", phase_table([(f"dt {dt}", raw.get(dt)) for dt in STEPS])]
    write_results(args.out, "headline", "\n".join(lines), raw)


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
