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

from bench.accuracy import err_dam_break
from bench.buchner import loads
from bench.study import STATUS, STEPS, Column, Study, Variant, cell, key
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
    # the collision as a rate (physics.guards.ContactGuards.collision_share): at the default step and at half of it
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


def measure(c):
    """The case's own measures of a run: the front error, Buchner's loads, a wall sensor's."""
    def m(out, args):
        r = {"front_rms": err_dam_break(out, dx=c["front_dx"])["front_rms"]} if "front_dx" in c else {}
        return {**r, **(loads(out) if c.get("loads") else {}), **(sensor_load(out, c["sensor"]) if "sensor" in c else {})}
    return m


def variants(a):
    return [Variant(f"{name}: {var}", c["overrides"] + ov, a.ranks, case=c["file"], measure=measure(c),
                    cells={"case_name": name, "variant": var})
            for name, c in CASES.items() if not a.only or name in a.only
            for var, ov in VARIANTS.items() if not a.variants or var in a.variants]


def per_second(k):
    return Column(k.replace("_", " ").replace("fluid collisions", "collisions") + " /s",
                  lambda s: s.get(k, 0) / max(s.get("t_final", float("nan")), 1e-12), "{:.0f}")


def footer(medians, args):
    lines, ok = [], [m for m in medians.values() if m]
    sensed, loaded = [m for m in ok if "sensor_peak" in m], [m for m in ok if "P1_peak_ratio" in m]
    if sensed:
        lines += ["SPHERIC Test 2's P1 as a wall sensor (1 kHz bin means): the peak of the first 0.6 s and the "
                  "impulse over 0.1 s from arrival (p > 500 Pa), against the experiment's 11.24 kPa and 797 Pa s:", "",
                  "| case | variant | P1 peak [kPa] | P1 impulse [Pa s] |", "|---|---|---|---|"]
        lines += [f"| {r['_v']['case_name']} | {r['_v']['variant']} | {r['sensor_peak'] / 1e3:.2f} | "
                  f"{r['sensor_impulse']:.0f} |" for r in sensed]
    if loaded:
        lines += ([""] if lines else []) + [
            "Wall pressure against Buchner (2002), bench/buchner.py's measures (1 kHz bin means, "
            "over the record's span):", "",
            "| case | variant | P1 peak ratio | P1 impulse ratio | P1 RMS / peak | P2 peak ratio | P2 impulse ratio "
            "| P2 RMS / peak |", "|---|---|---|---|---|---|---|---|"]
        lines += [f"| {r['_v']['case_name']} | {r['_v']['variant']} | " + " | ".join(
            f"{r[f'{p}_{k}']:.2f}" for p in ("P1", "P2") for k in ("peak_ratio", "impulse_ratio", "rms")) + " |"
            for r in loaded]
    return lines


STUDY = Study(
    name="guards", doc=__doc__, case=None, variants=variants, lead=False, phases=False, footer=footer, footer_all=False,
    options=[(("--ranks",), dict(type=int, default=2)), (("--only",), dict(nargs="+", choices=list(CASES))),
             (("--variants",), dict(nargs="+", choices=list(VARIANTS), help="only these variants"))],
    title=lambda a, runs: f"Guards off one at a time, and the step halved, on {a.ranks} rank(s) (bench/guards.py).",
    columns=[cell("case_name", "case"), cell("variant"), STATUS, key("t_final", "t reached [s]", "{:.3f}"), STEPS,
             key("dt_mean", "mean dt [s]", "{:.2e}"),
             Column("fluid left / spilled", lambda s: f"{s.get('n_fluid_final', 0)} / {s.get('n_spilled', 0)}"),
             key("max_speed", "max speed [m/s]", "{:.2f}")] + [per_second(k) for k in COUNTS] + [
             Column("front RMS (Z)", lambda s: f"{s['front_rms']:.3f}" if "front_rms" in s else ""),
             key("wall_seconds", "wall [s]", "{:.0f}")])
main = STUDY.main

if __name__ == "__main__":
    main()
