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
``OUT/accuracy.md`` with the raw numbers in ``OUT/accuracy.json``, and plots error against
wall time (log-log) in ``OUT/accuracy.png``.
"""

import argparse
import math
import os
import tempfile

import numpy as np

from bench.common import ROOT, write_results
from sph_petsc.post.analysis import extract, front_record, hydrostatic_error, record_error, reference_points, snapshots, wall_elevation
from sph_petsc.run.runner import run_case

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


def err_hydrostatic(out, dx, smoke):
    rms = hydrostatic_error(snapshots(out)[-1], 0.3, dx, 1000.0, 9.81)[0]
    return {"pressure_rms": rms}


def err_standing_wave(out, dx, smoke):
    t, left, right = wall_elevation(out)
    t1 = 1.1133
    try:
        period, zeta, _ = extract(t, left - right)
    except ValueError:
        return {"period": float("nan"), "damping_excess": float("nan")}
    return {"period": abs(period - t1) / t1, "damping_excess": zeta - ZETA_LAMINAR,
            "T": period, "zeta": zeta}


def err_dam_break(out, dx, smoke):
    t_ref, z_ref = reference_points(DATA)
    ts, zs = front_record(out, dx, a=0.1, g=9.81)

    def speed(t, z):
        k = (t >= FRONT_SPEED_T[0]) & (t <= FRONT_SPEED_T[1])
        return float(np.polyfit(t[k], z[k], 1)[0]) if k.sum() >= 2 else float("nan")
    v_sim, v_exp = speed(ts, zs), speed(t_ref, z_ref)
    return {"front_rms": record_error(t_ref, z_ref, ts, zs),
            "front_speed": v_sim, "front_speed_exp": v_exp, "front_speed_excess": v_sim / v_exp - 1.0,
            # the experiment's gate delay, as the data file's header quotes it from the literature
            "front_rms_gate_shift": record_error(t_ref, z_ref, ts, zs, delay=GATE_SHIFT_T), "T_max": float(ts[-1]),
            "front_T": ts.tolist(), "front_Z": zs.tolist()}


LADDERS = {
    "hydrostatic": dict(
        case="hydrostatic.yaml", levels=[0.02, 0.01, 0.005, 0.0025], error=err_hydrostatic, key="pressure_rms",
        overrides=lambda dx, smoke: [f"particles.spacing={dx}", "tank.size=[0.2, 0.4]",
                                     f"time.t_end={0.1 if smoke else 0.5}", f"time.output_interval={0.1 if smoke else 0.5}"]),
    "standing_wave": dict(
        case="standing_wave.yaml", levels=[0.05, 0.02, 0.01, 0.005], error=err_standing_wave, key="period",
        overrides=lambda dx, smoke: [f"particles.spacing={dx}", f"time.t_end={0.2 if smoke else 5.57}",
                                     "time.output_interval=0", "output.snapshots=false"]),
    "dam_break": dict(
        case="dam_break_2d.yaml", levels=[0.01, 0.005, 0.0025, 0.00125], error=err_dam_break, key="front_rms",
        overrides=lambda dx, smoke: [f"particles.spacing={dx}", "time.dt=auto",
                                     f"time.t_end={0.08 if smoke else 0.22}", "time.output_interval=0.005"]),
}


def order(errs, dxs):
    e, h = np.array(errs, float), np.array(dxs, float)
    ok = np.isfinite(e) & (e > 0)
    if ok.sum() < 2:
        return float("nan")
    return float(np.polyfit(np.log(h[ok]), np.log(e[ok]), 1)[0])


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ranks", type=int, default=2)
    ap.add_argument("--out", default=os.path.join(ROOT, "bench", "results"))
    ap.add_argument("--only", nargs="+", choices=list(LADDERS))
    ap.add_argument("--smoke", action="store_true", help="2 coarse levels, short runs (CI)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a case override for every run of the ladder (e.g. physics.wall_slip=free_slip)")
    ap.add_argument("--name", default="accuracy", help="file name of the results (OUT/NAME.md, .json, .png)")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    rows, raw = [], {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, lad in LADDERS.items():
            if args.only and name not in args.only:
                continue
            levels = lad["levels"][:2] if args.smoke else lad["levels"]
            res = []
            for dx in levels:
                out = os.path.join(tmp, f"{name}_{dx}")
                s = run_case(lad["case"], out, lad["overrides"](dx, args.smoke) + args.set, args.ranks)
                err = lad["error"](out, dx, args.smoke) if s["status"] == "ok" else {lad["key"]: float("nan")}
                res.append({"dx": dx, "particles": s["n_fluid"] + s["n_wall"], "steps": s["steps"],
                            "wall_seconds": s["wall_seconds"], "status": s["status"], **err})
                print(f"{name} dx={dx}: {res[-1]}", flush=True)
            raw[name] = res
    lines = [f"Accuracy ladder on {args.ranks} ranks{' (smoke)' if args.smoke else ''}"
             f"{', with ' + ' '.join(args.set) if args.set else ''}; "
             "order p: error ~ dx^p between successive levels, and over the ladder (least squares).", "",
             "| case | error | dx [m] | particles | steps | wall [s] | error value | p (successive) | p (ladder) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for name, res in raw.items():
        keys = [k for k in ERROR_KEYS if k in res[0]]
        for key in keys:
            errs = [r.get(key, float("nan")) for r in res]
            dxs = [r["dx"] for r in res]
            p_all = order(np.abs(errs), dxs)
            for k, r in enumerate(res):
                p = "" if k == 0 else f"{order(np.abs(errs[k - 1:k + 1]), dxs[k - 1:k + 1]):.2f}"
                note = "" if r["status"] == "ok" else f" ({r['status'][:40]})"
                lines.append(f"| {name} | {key} | {r['dx']} | {r['particles']} | {r['steps']} | "
                             f"{r['wall_seconds']:.1f} | {errs[k]:.3e}{note} | {p} | {p_all:.2f} |")
    write_results(args.out, args.name, "\n".join(lines), raw)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for name, res in raw.items():
        for key in [k for k in ERROR_KEYS if k in res[0]]:
            w = [r["wall_seconds"] for r in res]
            e = [abs(r.get(key, float("nan"))) for r in res]
            ax.loglog(w, e, "o-", label=f"{name}: {key}")
    ax.set_xlabel(f"wall time on {args.ranks} ranks [s]")
    ax.set_ylabel("error (relative, see table)")
    ax.set_title("error against wall time")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(args.out, f"{args.name}.png"), dpi=120)
    if "dam_break" in raw:   # the surge fronts against the experiment
        ref = np.array([r for r in np.loadtxt(DATA, delimiter=",", comments="#", dtype=str) if r[0] != "T"],
                       dtype=float)
        fig, ax = plt.subplots(figsize=(6, 4))
        ax.plot(ref[:, 0], ref[:, 1], "ks", label="Martin & Moyce 1952")
        for r in raw["dam_break"]:
            if "front_T" in r:
                ax.plot(r["front_T"], r["front_Z"], "-", label=f"dx = {r['dx']} m")
        ax.set_xlabel("T = t sqrt(2g/a)")
        ax.set_ylabel("Z = front x / a")
        ax.set_title("2D dam break, surge front (no time shift)")
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(os.path.join(args.out, f"{args.name}_front.png"), dpi=120)
    print(os.path.join(args.out, f"{args.name}.md"))


if __name__ == "__main__":
    main()
