"""Each guard of the scheme switched off in turn, and its Δt-consistency, on the impact cases.

    .venv/bin/python -m bench guards [--ranks 2] [--only NAME ...] [--out bench/results]

The guards (``sph_petsc.sph.operators.fluid_contact``, ``operators.wall_contact`` (which also
limits the shift), ``boundary.keep_out_of_solids``) act where the PPE cannot: between
free-surface particles, which carry p = 0, and at walls that a particle reaches within one
step.  For each case below this runs

* the defaults at ``time.cfl`` = 0.25 and at 0.125 (half the step): a guard is
  Δt-consistent when it acts per event, not per step, i.e. when its count per simulated
  second (``summary.json``: ``fluid_collisions``, ``wall_contacts``, ``solid_contacts``)
  does not double when the step halves, and the case's result does not change;
* each guard off (``physics.fluid_contact=0``, ``physics.wall_contact=0``,
  ``physics.solid_gap=0``), at the default step.

It reports whether the run completed (and where it stopped), the fluid left in the tank and
spilled over the rim, the largest speed, the guard counts per simulated second and, for the
Martin & Moyce case, the front error (``bench/accuracy.py``'s ``err_dam_break``), and for
Buchner's case the wall loads (``bench/buchner.py``'s ``loads``).  Writes OUT/NAME.md and .json
(``--name``, default guards).
"""

import argparse
import os
import tempfile

from sph_petsc.run.runner import run_case

from bench.common import ROOT, write_results

from bench.accuracy import err_dam_break
from bench.buchner import loads
from sph_petsc.post.analysis import bin_means, first_impact, sensor_record

CASES = {
    "dam_break_2d": dict(file="dam_break_2d.yaml", overrides=["time.output_interval=0.005", "time.t_end=0.22"],
                         front_dx=0.005),
    "dam_break_2d_pysph": dict(file="dam_break_2d_pysph.yaml", overrides=["output.snapshots=false"]),
    "dam_break_3d": dict(file="dam_break_3d.yaml", overrides=["time.t_end=1.0", "output.snapshots=false"],
                         sensor="P1"),
    # the wall-pressure case: do the guards drive its impact peaks? (bench/buchner.py's loads, H/60)
    "dam_break_buchner_2d": dict(file="dam_break_buchner_2d.yaml",
                                 overrides=["time.t_end=1.9", "output.snapshots=false", "particles.spacing=0.01"],
                                 loads=True),
}
VARIANTS = {
    "defaults": [],
    "half step (cfl 0.125)": ["time.cfl=0.125"],
    "no fluid collision": ["physics.fluid_contact=0"],
    "no wall contact": ["physics.wall_contact=0"],
    "no solid gap": ["physics.solid_gap=0"],
    # the collision as a rate (scheme.SMACScheme.collision_share): at the default step and at half of it
    "collision as a rate": ["physics.fluid_contact_time=0.25"],
    "collision as a rate, half step": ["physics.fluid_contact_time=0.25", "time.cfl=0.125"],
}
COUNTS = ("fluid_collisions", "collision_impulses", "wall_contacts", "solid_contacts")


def sensor_load(run_dir, name):
    """The sampled peak (1 kHz bin means, first 0.6 s) and the first impact's impulse of a
    wall sensor (bench/spheric_test2.py's measures)."""
    rec = sensor_record(run_dir)
    t, p = bin_means(rec["t"], rec[f"p_{name}"], 1000.0)
    early = t <= 0.6
    return {"sensor_peak": float(p[early].max()), "sensor_impulse": first_impact(t, p, 500.0, 0.1)[1]}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ranks", type=int, default=2)
    ap.add_argument("--only", nargs="+", choices=list(CASES))
    ap.add_argument("--out", default=os.path.join(ROOT, "bench", "results"))
    ap.add_argument("--name", default="guards", help="file name of the results (OUT/NAME.md, .json)")
    ap.add_argument("--variants", nargs="+", choices=list(VARIANTS), help="only these variants")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    res = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, c in CASES.items():
            if args.only and name not in args.only:
                continue
            for var, ov in VARIANTS.items():
                if args.variants and var not in args.variants:
                    continue
                out = os.path.join(tmp, f"{name}_{len(res)}")
                s = run_case(c["file"], out, c["overrides"] + ov, args.ranks)
                r = {"case": name, "variant": var, "status": s["status"], "t_final": s.get("t_final", float("nan")),
                     "steps": s["steps"], "wall_seconds": s["wall_seconds"], "dt_mean": s.get("dt_mean", float("nan")),
                     "n_fluid": s["n_fluid"], "n_fluid_final": s.get("n_fluid_final", 0),
                     "n_spilled": s.get("n_spilled", 0), "max_speed": s.get("max_speed", float("nan"))}
                t = max(r["t_final"], 1e-12)
                for k in COUNTS:
                    r[k + "_per_s"] = s.get(k, 0) / t
                if "front_dx" in c and s["status"] == "ok":
                    r["front_rms"] = err_dam_break(out, c["front_dx"], False)["front_rms"]
                if c.get("loads") and s["status"] == "ok":
                    r.update(loads(out, None))
                if c.get("sensor") and s["status"] == "ok":
                    r.update(sensor_load(out, c["sensor"]))
                print(r, flush=True)
                res.append(r)
    lines = [f"Guards off one at a time, and the step halved, on {args.ranks} rank(s) (bench/guards.py).", "",
             "| case | variant | status | t reached [s] | steps | mean dt [s] | fluid left / spilled | max speed [m/s] "
             "| collisions /s | collision impulses /s | wall contacts /s | solid contacts /s | front RMS (Z) | wall [s] |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in res:
        front = f"{r['front_rms']:.3f}" if "front_rms" in r else ""
        lines.append(f"| {r['case']} | {r['variant']} | {r['status'][:60]} | {r['t_final']:.3f} | {r['steps']} | "
                     f"{r['dt_mean']:.2e} | {r['n_fluid_final']} / {r['n_spilled']} | {r['max_speed']:.2f} | "
                     + " | ".join(f"{r[k + '_per_s']:.0f}" for k in COUNTS) + f" | {front} | {r['wall_seconds']:.0f} |")
    sensed = [r for r in res if "sensor_peak" in r]
    if sensed:
        lines += ["", "SPHERIC Test 2's P1 as a wall sensor (1 kHz bin means): the peak of the first 0.6 s and the "
                  "impulse over 0.1 s from arrival (p > 500 Pa), against the experiment's 11.24 kPa and 797 Pa s:", "",
                  "| case | variant | P1 peak [kPa] | P1 impulse [Pa s] |", "|---|---|---|---|"]
        for r in sensed:
            lines.append(f"| {r['case']} | {r['variant']} | {r['sensor_peak'] / 1e3:.2f} | {r['sensor_impulse']:.0f} |")
    loaded = [r for r in res if "P1_peak_ratio" in r]
    if loaded:
        lines += ["", "Wall pressure against Buchner (2002), bench/buchner.py's measures (1 kHz bin means, "
                  "over the record's span):", "",
                  "| case | variant | P1 peak ratio | P1 impulse ratio | P1 RMS / peak | P2 peak ratio | P2 impulse ratio "
                  "| P2 RMS / peak |", "|---|---|---|---|---|---|---|---|"]
        for r in loaded:
            lines.append(f"| {r['case']} | {r['variant']} | " + " | ".join(
                f"{r[f'{p}_{k}']:.2f}" for p in ("P1", "P2") for k in ("peak_ratio", "impulse_ratio", "rms")) + " |")
    write_results(args.out, args.name, "\n".join(lines), res)


if __name__ == "__main__":
    main()
