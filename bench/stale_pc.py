"""Preconditioner reuse against rebuilding every step, on the 3D dam break, in one run.

    .venv/bin/python -m bench stale_pc [--t-end 0.6] [--ranks 2] [--out bench/results]

``cases/dam_break_3d.yaml`` (SPHERIC Test 2 at 4 cm, dt: auto) run twice, one after the
other: with the default reuse (``solver.pc_reuse=10``, a stale preconditioner gives up at
2 n_fresh + 2 iterations and is rebuilt, ``sph_petsc/ppe.py``) and with a rebuild every step
(``solver.pc_reuse=0``).  The violent phase (the surge hitting the obstacle and the far
wall) is where a stale BoomerAMG hierarchy stops converging.  Prints wall time, PPE
iterations, set-ups, retries and the iterations wasted in stale attempts that gave up,
and writes ``OUT/stale_pc.md`` and ``OUT/stale_pc.json``.
"""

import argparse
import os
import tempfile

from sph_petsc.runner import run_case

from bench.common import ROOT, write_results



def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t-end", type=float, default=0.6)
    ap.add_argument("--ranks", type=int, default=2)
    ap.add_argument("--case", default="dam_break_3d.yaml")
    ap.add_argument("--out", default=os.path.join(ROOT, "bench", "results"))
    args = ap.parse_args()
    rows, raw = [], {}
    for reuse in (10, 0):
        with tempfile.TemporaryDirectory() as tmp:
            s = run_case(args.case, tmp, [f"time.t_end={args.t_end}", "output.snapshots=false",
                                          f"solver.pc_reuse={reuse}"], args.ranks)
        raw[reuse] = s
        rows.append(f"| {reuse} | {s['status'][:50]} | {s.get('t_final', 0):.3f} | {s['steps']} | "
                    f"{s['wall_seconds']:.1f} | {s['ppe_iterations_mean']:.1f} | {s.get('ppe_iterations_max', '-')} | "
                    f"{s.get('ppe_setups', '-')} | {s.get('ppe_retries', '-')} | {s.get('ppe_wasted_iterations', '-')} |")
    w = [raw[r]["wall_seconds"] for r in (10, 0)]
    table = "\n".join(["| pc_reuse | status | t reached [s] | steps | wall [s] | PPE its mean | max | set-ups | "
                       "retries | wasted its |", "|---|---|---|---|---|---|---|---|---|---|"] + rows +
                      ["", f"wall time with reuse / without: {w[0] / w[1]:.2f}" if w[1] else ""])
    write_results(args.out, "stale_pc", table, raw)


if __name__ == "__main__":
    main()
