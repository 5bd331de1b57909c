"""The validations against theory, as numbers: still water and the first sloshing mode.

    python -m sph_petsc.tools.validate [--out DIR]         (any rank count, under mpirun)

Runs, in this order, and prints one table row each (number, limit, pass/fail):

* ``cases/hydrostatic.yaml`` for 1 s: :func:`hydrostatic_error`, the RMS of
  p - rho g (h - z) over the fluid below the surface layer, / rho g h (limit 2 %: the
  O(dx) offset rho g dx / 2 of p = 0 at the centres of the surface particles is 1.7 % at
  1 cm), and the largest speed (limit 1 % of sqrt(g h));
* ``cases/standing_wave.yaml`` for its first period: :func:`first_period`, from the
  crossings of the antisymmetric part of the wall elevations, against linear theory
  T_1 = 2 pi / sqrt(g k tanh(k h)), k = pi / L (limit 2 %).

``tests/test_physics.py`` asserts the same limits with the same functions.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile

import numpy as np

from ..post.analysis import first_period, hydrostatic_error, snapshots, wall_elevation


def main(argv=None):
    from ..run import runner

    ap = argparse.ArgumentParser(prog="validate", description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", help="keep the runs here (default: a temporary directory)")
    args, rest = ap.parse_known_args(argv)
    comm = runner.start(rest)
    from .. import version
    from ..config.case import load_case
    from ..physics.geometry import linear_period

    cases = runner.CASES
    tmp = tempfile.mkdtemp() if comm.Get_rank() == 0 and not args.out else None
    root = args.out or comm.bcast(tmp)
    rows = []

    case = load_case(os.path.join(cases, "hydrostatic.yaml"), ["time.output_interval=1.0", "time.t_end=1.0"])
    out = os.path.join(root, "hydrostatic")
    runner.run(case, out, comm)
    comm.Barrier()
    if comm.Get_rank() == 0:
        d = snapshots(out)[-1]
        f, dx = case.fluid, case.particles.spacing
        rms, speed, _ = hydrostatic_error(d, case.fill.depth, dx, f.density, f.gravity)
        rows.append(("hydrostatic 2D, 1 s: pressure RMS / rho g h", f"{100 * rms:.2f} %", "2 %", rms <= 0.02))
        limit = 0.01 * np.sqrt(f.gravity * case.fill.depth)
        rows.append(("hydrostatic 2D, 1 s: largest speed", f"{speed:.1e} m/s", f"{limit:.3f} m/s", speed < limit))

    case = load_case(os.path.join(cases, "standing_wave.yaml"), ["time.t_end=1.25", "output.snapshots=false"])
    out = os.path.join(root, "standing_wave")
    runner.run(case, out, comm)
    comm.Barrier()
    if comm.Get_rank() == 0:
        t1 = linear_period(case)
        t, left, right = wall_elevation(out)
        half, full, sym = first_period(t, left, right)
        for name, v in (("from the first half period", half), ("from the first period", full)):
            err = v / t1 - 1
            rows.append((f"standing wave, first mode {name} (theory {t1:.4f} s)", f"{v:.4f} s ({100 * err:+.2f} %)",
                         "2 %", abs(err) < 0.02))
        rows.append(("standing wave: symmetric / antisymmetric part", f"{sym:.2f}", "0.25", sym < 0.25))
        print(f"sph_petsc {version()} on {comm.Get_size()} rank(s)\n")
        print("| check | measured | limit | |\n|---|---|---|---|")
        for name, value, limit, ok in rows:
            print(f"| {name} | {value} | {limit} | {'pass' if ok else 'FAIL'} |")
    ok = comm.bcast(all(r[3] for r in rows) if comm.Get_rank() == 0 else None)
    if tmp:
        import shutil

        shutil.rmtree(tmp, ignore_errors=True)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
