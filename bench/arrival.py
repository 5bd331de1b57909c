"""The late surge of SPHERIC Test 2: each candidate cause switched, one at a time.

    .venv/bin/python -m bench arrival [--spacing 0.04] [--t-end 0.5] [--ranks 2] [--out bench/results]

``cases/dam_break_3d.yaml`` to ``--t-end`` with one setting changed per variant: the wall
slip, the fluid-fluid collision guard, the wall-contact guard, the density relaxation, the
free-surface threshold, the shifting.  For each: the arrival at the wave gauges H1 and H2
(the first time the water height exceeds 1 cm) and at the P1 wall sensor (p > 500 Pa),
against the experiment's 0.194 s, 0.358 s and 0.393 s; and when the surge front, the far edge
of the furthest column of water 1 or 2 spacings deep (``sph_petsc.sph.probes.surge_front``, in
snapshots every 5 ms), passes H1: a front much earlier than the gauge's 1 cm would mean
the late arrival is the thin front's, not the flow's.  A candidate that explains the late
arrival moves it by tens of milliseconds.  Writes OUT/arrival.md and .json.
"""

import os

import numpy as np

from bench.study import STEPS, WALL, Column, Study, Variant
from sph_petsc.post.analysis import first_impact, sensor_record, snapshots, summary
from sph_petsc.io.output import read_series
from sph_petsc.core.particles import FLUID
from sph_petsc.sph.probes import surge_front

EXPERIMENT = {"H1": 0.194, "H2": 0.358, "P1": 0.393}   # bench/results/spheric_test2*.md (the data's arrivals)
CANDIDATES = [
    ("as shipped", []),
    ("free-slip walls", ["physics.wall_slip=free_slip"]),
    ("no fluid-fluid collision", ["physics.fluid_contact=0"]),
    ("no wall-contact guard", ["physics.wall_contact=0"]),
    ("no density relaxation", ["physics.density_relaxation_time=0"]),
    ("free surface at n < 0.8 n0", ["physics.free_surface_threshold=0.8"]),
    ("free surface at n < 0.95 n0", ["physics.free_surface_threshold=0.95"]),
    ("no shifting", ["physics.shifting=0"]),
    ("no viscosity", ["physics.viscosity=false"]),
    ("zero initial pressure", ["initial.pressure=zero"]),
]
X_H1 = 1.732   # H1 in the case's frame (cases/dam_break_3d.yaml)
SNAPSHOT = 0.005   # snapshot interval for the front's passage [s]


def arrivals(run_dir, args):
    header, d = read_series(os.path.join(run_dir, "probes.csv"))
    depth = 0.55
    out = {}
    for g in ("H1", "H2"):
        height = np.nan_to_num(d[:, header.index(f"eta_{g}")] + depth, nan=0.0)
        wet = np.nonzero(height > 0.01)[0]
        out[f"{g}_arrival"] = float(d[wet[0], 0]) if len(wet) else float("nan")
    rec = sensor_record(run_dir)
    out["P1_arrival"] = first_impact(rec["t"], rec["p_P1"], 500.0, 0.01)[0]
    dx = summary(run_dir)["config"]["particles"]["spacing"]
    for depth in (1, 2):   # when the surge front (a column of water this many spacings deep) passes H1
        ts, xs = [], []
        for d in snapshots(run_dir):
            ts.append(d["time"])
            xs.append(surge_front(d["position"][d["kind"] == FLUID], dx, depth))
        xs = np.nan_to_num(np.array(xs), nan=0.0)
        k = np.nonzero(xs >= X_H1)[0]
        out[f"front{depth}_arrival"] = float(np.interp(X_H1, xs[k[0] - 1:k[0] + 1], ts[k[0] - 1:k[0] + 1])) \
            if len(k) and k[0] > 0 else float("nan")
    return out


def late(name):
    return Column(f"{name} [ms late]", lambda s: 1e3 * (s[f"{name}_arrival"] - EXPERIMENT[name]), "{:+.0f}")


def front_late(depth):
    return Column(f"front {depth} dx deep at H1 [ms after the experiment's H1]",
                  lambda s: 1e3 * (s[f"front{depth}_arrival"] - EXPERIMENT["H1"]), "{:+.0f}")


STUDY = Study(
    name="arrival", doc=__doc__, case="dam_break_3d.yaml",
    options=[(("--spacing",), dict(type=float, default=0.04)), (("--t-end",), dict(type=float, default=0.5)),
             (("--ranks",), dict(type=int, default=2))],
    overrides=lambda a: [f"particles.spacing={a.spacing}", f"time.t_end={a.t_end}", f"time.output_interval={SNAPSHOT}"],
    variants=lambda a: [Variant(label, sets, a.ranks) for label, sets in CANDIDATES],
    columns=[STEPS, WALL, late("H1"), late("H2"), late("P1"), front_late(1), front_late(2)], measure=arrivals)
main = STUDY.main

if __name__ == "__main__":
    main()
