"""Accuracy ladder: error against resolution and wall time, on 2 MPI ranks.

    .venv/bin/python -m bench accuracy [--ranks 2] [--out bench/results] [--only NAME ...] [--smoke]

For each case with a reference, a ladder of 4 resolutions (``--smoke``: the 2 coarsest,
short runs, for CI):

* ``hydrostatic``: still water 0.3 m deep in a 0.2 m wide tank, 0.5 s; error = RMS of
  p - rho g (h - z) over the fluid below the surface layer, / rho g h;
* ``standing_wave``: the seed's tank (L = 0.8 m, h = 0.3 m), first mode, 1 cm, free decay
  for 5 linear periods; errors = |T - T_1| / T_1 (T_1 = 1.1133 s, linear theory) from a
  damped-sinusoid fit of left - right wall elevation, and the excess damping ratio
  zeta - zeta_lam, zeta_lam = 4.1e-4 (the laminar decay of about 5 % in 20 periods that
  DESIGN.md quotes for this tank);
* ``dam_break``: ``cases/dam_break_2d.yaml`` (a = 0.1 m, height 2a); error = RMS of
  Z_sim - Z_exp (Z = x_front / a) over the Martin & Moyce (1952) points,
  ``bench/data/dambreak2d_martin_moyce1952_front.csv`` (a copy of the project's
  ``shared/data`` file), no time shift; the front is the far edge of the furthest column of
  water at least 2 dx deep (``sph_petsc.sph.probes.surge_front``), with the adaptive step.  A second error, ``front_rms_gate_shift``,
  delays the simulation by T = 0.175, the gate-removal lag quoted in the data file's header
  from the literature (a fixed, published value: nothing is fitted).

Prints a markdown table (particles, steps, wall seconds, error, observed order between
successive levels and a least-squares order over the ladder), writes it to
``OUT/accuracy.md`` (``--name``) with the raw numbers in ``OUT/accuracy.json``, and plots error
against wall time (log-log) in ``OUT/accuracy.png``.
"""

import math
import os

import numpy as np

from bench.common import ROOT
from bench.study import PARTICLES, STEPS, Column, Study, cell, key, ladder, ladder_order, successive_order
from sph_petsc.post.analysis import (extract, front_record, hydrostatic_error, record_error, reference_points,
                                     snapshots, summary, wall_elevation)

# a copy of ../shared/data/dambreak2d_martin_moyce1952_front.csv (its header cites the source)
DATA = os.path.join(ROOT, "bench", "data", "dambreak2d_martin_moyce1952_front.csv")
# the time shift for the experiment's gate removal that the data file's header quotes (the
# Lethe dam-break-2d example shifts the simulation by +0.175 in T); not fitted here
GATE_SHIFT_T = 0.175
ERROR_KEYS = ("pressure_rms", "period", "damping_excess", "front_rms", "front_rms_gate_shift", "front_speed_excess")
# the late front speed dZ/dT is fitted over this range of T, where the surge runs at a steady
# speed in the experiment (Ritter's inviscid solution: dZ/dT = 2)
FRONT_SPEED_T = (2.0, 3.0)
ZETA_LAMINAR = -math.log(0.95) / 20 / (2 * math.pi)   # 5 % amplitude loss in 20 periods


def spacing(out):
    return summary(out)["config"]["particles"]["spacing"]


def err_hydrostatic(out, args=None):
    dx = spacing(out)
    return {"dx": dx, "pressure_rms": hydrostatic_error(snapshots(out)[-1], 0.3, dx, 1000.0, 9.81)[0]}


def err_standing_wave(out, args=None):
    t, left, right = wall_elevation(out)
    t1 = 1.1133
    try:
        period, zeta, _ = extract(t, left - right)
    except ValueError:
        return {"dx": spacing(out), "period": float("nan"), "damping_excess": float("nan")}
    return {"dx": spacing(out), "period": abs(period - t1) / t1, "damping_excess": zeta - ZETA_LAMINAR,
            "T": period, "zeta": zeta}


def err_dam_break(out, args=None, dx=None):
    dx = dx or spacing(out)
    t_ref, z_ref = reference_points(DATA)
    ts, zs = front_record(out, dx, a=0.1, g=9.81)

    def speed(t, z):
        k = (t >= FRONT_SPEED_T[0]) & (t <= FRONT_SPEED_T[1])
        return float(np.polyfit(t[k], z[k], 1)[0]) if k.sum() >= 2 else float("nan")
    v_sim, v_exp = speed(ts, zs), speed(t_ref, z_ref)
    return {"dx": dx, "front_rms": record_error(t_ref, z_ref, ts, zs),
            "front_speed": v_sim, "front_speed_exp": v_exp, "front_speed_excess": v_sim / v_exp - 1.0,
            # the experiment's gate delay, as the data file's header quotes it from the literature
            "front_rms_gate_shift": record_error(t_ref, z_ref, ts, zs, delay=GATE_SHIFT_T), "T_max": float(ts[-1]),
            "front_T": ts.tolist(), "front_Z": zs.tolist()}


LADDERS = {   # case, levels, measure, main error, overrides(smoke), step
    "hydrostatic": ("hydrostatic.yaml", [0.02, 0.01, 0.005, 0.0025], err_hydrostatic, "pressure_rms",
                    lambda smoke: ["tank.size=[0.2, 0.4]", f"time.t_end={0.1 if smoke else 0.5}",
                                   f"time.output_interval={0.1 if smoke else 0.5}"], None),
    "standing_wave": ("standing_wave.yaml", [0.05, 0.02, 0.01, 0.005], err_standing_wave, "period",
                      lambda smoke: [f"time.t_end={0.2 if smoke else 5.57}", "time.output_interval=0",
                                     "output.snapshots=false"], None),
    "dam_break": ("dam_break_2d.yaml", [0.01, 0.005, 0.0025, 0.00125], err_dam_break, "front_rms",
                  lambda smoke: [f"time.t_end={0.08 if smoke else 0.22}", "time.output_interval=0.005"], "auto"),
}


def variants(a):
    return [v for name, (case, levels, err, main, over, dt) in LADDERS.items() if not a.only or name in a.only
            for v in ladder(levels[:2] if a.smoke else levels, lambda dx: f"{name} dx={dx}", a.ranks, dt, over(a.smoke),
                            case=case, measure=err, group=name, cells={"ladder": name, "key": main})]


def rows(s):
    """One row per error of the level (or its main error, for a failed run)."""
    return [dict(s, _key=k) for k in ERROR_KEYS if k in s] or [dict(s, _key=s["_v"]["key"])]


def plots(medians, args):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    name = args.name or "accuracy"
    raw = {lad: [m for label, m in medians.items() if m and label.startswith(lad + " ")] for lad in LADDERS}
    fig, ax = plt.subplots(figsize=(6, 4))
    for lad, res in ((k, v) for k, v in raw.items() if v):
        for k in [k for k in ERROR_KEYS if k in res[0]]:
            ax.loglog([r["wall_seconds"] for r in res], [abs(r.get(k, float("nan"))) for r in res], "o-",
                      label=f"{lad}: {k}")
    ax.set_xlabel(f"wall time on {args.ranks} ranks [s]")
    ax.set_ylabel("error (relative, see table)")
    ax.set_title("error against wall time")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(args.out, f"{name}.png"), dpi=120)
    if raw["dam_break"]:   # the surge fronts against the experiment
        t_ref, z_ref = reference_points(DATA)
        fig, ax = plt.subplots(figsize=(6, 4))
        ax.plot(t_ref, z_ref, "ks", label="Martin & Moyce 1952")
        for r in raw["dam_break"]:
            ax.plot(r["front_T"], r["front_Z"], "-", label=f"dx = {r['dx']} m")
        ax.set_xlabel("T = t sqrt(2g/a)")
        ax.set_ylabel("Z = front x / a")
        ax.set_title("2D dam break, surge front (no time shift)")
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(os.path.join(args.out, f"{name}_front.png"), dpi=120)
    return []


def error_value(r):
    note = "" if r["status"] == "ok" else f" ({r['status'][:40]})"
    return f"{r.get(r['_key'], float('nan')):.3e}{note}"


STUDY = Study(
    name="accuracy", doc=__doc__, case=None, variants=variants, rows=rows, lead=False, phases=False,
    footer=plots, footer_all=False,
    options=[(("--ranks",), dict(type=int, default=2)), (("--only",), dict(nargs="+", choices=list(LADDERS))),
             (("--smoke",), dict(action="store_true", help="2 coarse levels, short runs (CI)"))],
    title=lambda a, runs: (f"Accuracy ladder on {a.ranks} ranks{' (smoke)' if a.smoke else ''}"
                           f"{', with ' + ' '.join(a.extra) if a.extra else ''}; "
                           "order p: error ~ dx^p between successive levels, and over the ladder (least squares)."),
    columns=[cell("ladder", "case"), Column("error", lambda r: r["_key"]), cell("dx", "dx [m]"), PARTICLES, STEPS,
             key("wall_seconds", "wall [s]", "{:.1f}"), Column("error value", error_value),
             successive_order(lambda r: r["_key"]), ladder_order(lambda r: r["_key"])])
main = STUDY.main

if __name__ == "__main__":
    main()
