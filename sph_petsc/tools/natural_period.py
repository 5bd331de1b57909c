"""Natural period and damping ratio of a tank configuration from a free-decay run.

    python -m sph_petsc.tools.natural_period CASE.yaml [--periods 4] [--amplitude 0.005]
                                             [--out DIR] [--set key=value ...] [PETSc options]
    mpirun -n 2 python -m sph_petsc.tools.natural_period ...     (any rank count)

The case runs without tank motion, started with the velocity field of the linear first
mode of the bare tank (``initial.velocity: standing_wave``; with structures this is not
their mode, but it excites mainly the first one), for ``--periods`` linear periods.  The
first-mode period is the mean spacing of the up-crossings of the left-wall elevation
(linear interpolation between samples), the damping ratio zeta follows from the mean
logarithmic decrement delta of successive crests, zeta = delta / sqrt(4 pi^2 + delta^2).
The result is printed and written to ``DIR/natural_period.json``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys

import numpy as np


def up_crossings(t, s):
    """Times where s crosses zero upward, linearly interpolated."""
    t, s = np.asarray(t, float), np.asarray(s, float)
    k = np.nonzero((s[:-1] < 0) & (s[1:] >= 0))[0]
    return t[k] - s[k] * (t[k + 1] - t[k]) / (s[k + 1] - s[k])


def extract(t, s, skip=0.0):
    """(period, damping ratio, cycles) of a decaying oscillation s(t) about its mean.

    The mean is taken over whole cycles; ``skip`` drops the start of the record.  Needs
    at least two up-crossings; the damping ratio is NaN with fewer than two full cycles.
    """
    t, s = np.asarray(t, float), np.asarray(s, float)
    keep = t >= skip
    t, s = t[keep], s[keep]
    c = up_crossings(t, s - s.mean())
    if len(c) >= 2:                       # re-centre on whole cycles, then find the crossings again
        m = (t >= c[0]) & (t <= c[-1])
        c = up_crossings(t, s - s[m].mean())
    if len(c) < 2:
        raise ValueError("the signal has fewer than two up-crossings: no period can be measured")
    period = float(np.mean(np.diff(c)))
    crests = [s[(t >= a) & (t < b)].max() for a, b in zip(c[:-1], c[1:])]
    crests = np.array(crests) - s[(t >= c[0]) & (t <= c[-1])].mean()
    if len(crests) >= 2 and np.all(crests > 0):
        delta = float(np.mean(np.log(crests[:-1] / crests[1:])))
        zeta = delta / math.sqrt(4 * math.pi ** 2 + delta ** 2)
    else:
        zeta = float("nan")
    return period, zeta, len(c) - 1


def main(argv=None):
    argv = list(sys.argv[1:] if argv is None else argv)
    from .. import cli

    cli._one_thread_per_rank()
    ap = cli._Parser(prog="natural_period", description=__doc__.split("\n\n")[0])
    ap.add_argument("case")
    ap.add_argument("--periods", type=float, default=4.0, help="run length in linear periods (default 4)")
    ap.add_argument("--amplitude", type=float, default=0.005, help="initial mode amplitude [m] (default 0.005)")
    ap.add_argument("--out", help="output directory (default runs/<case>_decay)")
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    args, rest = ap.parse_known_args(argv)
    from ..config import ConfigError, load_case
    from ..geometry import linear_period

    try:
        base = load_case(args.case, args.overrides)
        t_lin = linear_period(base)
        case = load_case(args.case, args.overrides + [
            "motion.type=none", "initial.velocity=standing_wave", f"initial.amplitude={args.amplitude}",
            "initial.mode=1", f"time.t_end={round(args.periods * t_lin, 3)}", "time.output_interval=0",
            "output.snapshots=false"])
    except ConfigError as e:
        return cli._fail(f"natural_period: error: {e}", cli.EXIT_BAD_INPUT)
    cli._ensure_petsc4py()
    import petsc4py
    from mpi4py import MPI

    comm = MPI.COMM_WORLD
    petsc4py.init([sys.argv[0]] + rest, comm=comm)
    cli.setup_logging(comm.Get_rank(), True)
    from ..simulation import COLLECTIVE_ERRORS, Simulation

    out = args.out or os.path.join("runs", os.path.splitext(os.path.basename(args.case))[0] + "_decay")
    try:
        Simulation(case, comm, out, quiet=True).run()
    except COLLECTIVE_ERRORS as e:
        return cli._fail(f"natural_period: run stopped: {e}", cli.EXIT_RUN_FAILED)
    if comm.Get_rank() == 0:
        data = np.loadtxt(os.path.join(out, "wall_elevation.csv"), delimiter=",", skiprows=1)
        res = {"case": case.name, "linear_period_bare_tank": t_lin, "ranks": comm.Get_size()}
        for col, side in ((1, "left"), (2, "right")):
            try:
                period, zeta, cycles = extract(data[:, 0], data[:, col])
            except ValueError as e:
                return cli._fail(f"natural_period: {side} wall: {e}", cli.EXIT_RUN_FAILED)
            res[side] = {"period": period, "damping_ratio": zeta, "cycles": cycles}
        with open(os.path.join(out, "natural_period.json"), "w") as fh:
            json.dump(res, fh, indent=1)
        print(f"{case.name}: first-mode period {res['left']['period']:.4f} s (left wall), "
              f"{res['right']['period']:.4f} s (right wall); damping ratio {res['left']['damping_ratio']:.4f} / "
              f"{res['right']['damping_ratio']:.4f}; bare-tank linear theory {t_lin:.4f} s; in {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
