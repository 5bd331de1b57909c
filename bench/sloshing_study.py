"""The seed's sloshing study (Asai, Sugi & Sonoda, section 3) as ensembles.

    .venv/bin/python -m bench sloshing_study [--jobs 2] [--runs runs/study] [--out bench/results]
                                             [--figures docs/figures/study] [--analyse-only]

Five configurations of the seed's tank (80 cm, 30 cm of water, A = 0.33 cm, 1 cm, Δt = 1e-3 s,
20 s):

* ``none_seed``: no structure, excited at the seed's 1.1363 s (the experiment's period);
* ``none_own``: no structure, excited at the bare tank's natural period measured here;
* ``l_seed``: the seed's L, its arm spanning the still-water level (``cases/slosh_l_baffle.yaml``);
* ``l_lid``: the L with its arm raised into a lid (``cases/slosh_l_lid.yaml``);
* ``box``: the submerged boxes (``cases/slosh_box_baffle.yaml``).

As the seed does with the experiment's periods, each structure is excited at its own
first-mode period.  Step 1 measures it for each geometry (``sph_petsc.tools.natural_period``:
free decay from the bare tank's first mode, 4 linear periods, damped-sinusoid fit).  Step 2 runs
each configuration as an ensemble of three members that differ only in the PPE tolerance
(``solver.rtol`` = 1e-7, 1e-8, 1e-9), far below the discretisation error: the members'
spread is how far one run's peak can be trusted in this chaotic flow.  The 1e-8 member writes
snapshots every 0.05 s for the figures.  Every run is one MPI rank, ``--jobs`` at a time.

For each member: the largest rise above still water at the left and right wall gauges in
10-20 s, and their maximum (``both``).  For each configuration: mean and spread (max - min).
Configuration A is said to rise less than B only when A's largest member is below B's
smallest (the ranges do not overlap).  For the seed's L, the share of 10-20 s in which a wall
gauge reads water above the arm's top (riding over it).

Runs are kept in ``--runs`` and a finished run is not repeated, so the script can be stopped
and restarted.  Writes OUT/sloshing_study.md and .json, and the figures: the comparison of
the per-cycle peak rise with the ensemble spread shaded (``compare_ensembles.png``) and,
for each configuration, the seed-style snapshots (``<config>/snapshots_*.png``).
"""

import json
import os
import subprocess
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from sph_petsc.run.runner import mpi_env, mpirun, run_case

from bench.common import ROOT, parser, write_results
from sph_petsc.post.analysis import cycle_peaks, ensemble, ordering, wall_rises

SEED_PERIOD = 1.1363
GEOMETRIES = {"none": "slosh.yaml", "l_seed": "slosh_l_baffle.yaml", "l_lid": "slosh_l_lid.yaml",
              "box": "slosh_box_baffle.yaml"}
# configuration -> (geometry, excitation period: the seed's, or None = the geometry's own)
CONFIGS = {"none_seed": ("none", SEED_PERIOD), "none_own": ("none", None), "l_seed": ("l_seed", None),
           "l_lid": ("l_lid", None), "box": ("box", None)}
LABELS = {"none_seed": "no structure, seed's period", "none_own": "no structure, own period",
          "l_seed": "L (seed: arm at the surface)", "l_lid": "L (lid variant)", "box": "box"}
# the seed's L: its wall gauges stand under the arm, which a 1 cm free decay does not overtop
DECAY_ARGS = {"l_seed": ("--gauges", "x020", "x060")}
RTOLS = ("1e-8", "1e-7", "1e-9")      # the first writes the snapshots
SNAPSHOT_RTOL = RTOLS[0]
MIN_MEMBERS = 3                       # no ordering claim from smaller ensembles
WINDOW = (10.0, 20.0)
ARM_TOP = 0.015                       # the seed's L: the arm's top above the still water [m]


def _run(cmd, log):
    with open(log, "w") as fh:
        return subprocess.run(cmd, env=mpi_env(), cwd=ROOT, stdout=fh, stderr=subprocess.STDOUT).returncode


def natural_period(geom, runs):
    out = os.path.join(runs, f"decay_{geom}")
    path = os.path.join(out, "natural_period.json")
    if not os.path.exists(path):
        os.makedirs(runs, exist_ok=True)
        _run(mpirun(1, "-m", "sph_petsc.tools.natural_period", os.path.join("cases", GEOMETRIES[geom]),
                    "--out", out, *DECAY_ARGS.get(geom, ())), os.path.join(runs, f"decay_{geom}.log"))
    with open(path) as fh:
        return json.load(fh)


def member(config, rtol, period, runs):
    geom = CONFIGS[config][0]
    out = os.path.join(runs, config, f"rtol{rtol}")
    path = os.path.join(out, "summary.json")
    if os.path.exists(path):
        with open(path) as fh:
            s = json.load(fh)
        if s.get("status") == "ok" and abs(s["config"]["motion"]["period"] - period) < 5e-5:
            return s
    os.makedirs(os.path.dirname(out), exist_ok=True)
    sets = [f"motion.period={period:.4f}", f"solver.rtol={rtol}",
            "time.output_interval=0.05" if rtol == SNAPSHOT_RTOL else "output.snapshots=false"]
    return run_case(GEOMETRIES[geom], out, sets, 1)


def figures(runs, periods, stats, fig_dir):
    from sph_petsc import plot

    plt = plot._mpl()
    os.makedirs(fig_dir, exist_ok=True)
    fig, ax = plt.subplots(figsize=(8.5, 4.2))
    for config in periods:
        tracks = []
        for rtol in RTOLS:
            out = os.path.join(runs, config, f"rtol{rtol}")
            if os.path.exists(os.path.join(out, "wall_elevation.csv")):
                tracks.append(cycle_peaks(out, periods[config]))
        if not tracks:
            continue
        n = min(len(p) for _, p in tracks)
        t = tracks[0][0][:n]
        p = 100 * np.array([p[:n] for _, p in tracks])
        line, = ax.plot(t, p.mean(axis=0), lw=1.3, label=f"{LABELS[config]} (T = {periods[config]:.4f} s, "
                                                          f"{len(tracks)} members)")
        ax.fill_between(t, p.min(axis=0), p.max(axis=0), color=line.get_color(), alpha=0.25, lw=0)
    ax.axvspan(*WINDOW, color="0.93", zorder=0)
    ax.set_xlabel("time t [s] (end of each forcing cycle)")
    ax.set_ylabel("largest rise at either wall in the cycle [cm]")
    ax.set_title("The seed's study: ensemble mean, min-max of the members shaded; grey = 10-20 s window",
                 fontsize=9)
    ax.legend(fontsize=7.5, loc="upper left")
    fig.tight_layout()
    written = [os.path.join(fig_dir, "compare_ensembles.png")]
    fig.savefig(written[0], dpi=130)
    plt.close(fig)
    for config in periods:
        out = os.path.join(runs, config, f"rtol{SNAPSHOT_RTOL}")
        if os.path.isdir(os.path.join(out, "snapshots")):
            written += plot.plot_run(out, os.path.join(fig_dir, config), win=WINDOW, every=0.2, panels=6, gif=False)
    return written


def main():
    ap = parser(__doc__)
    ap.add_argument("--jobs", type=int, default=2, help="runs at once, one rank each")
    ap.add_argument("--runs", default=os.path.join(ROOT, "runs", "study"))
    ap.add_argument("--figures", default=os.path.join(ROOT, "docs", "figures", "study"))
    ap.add_argument("--only", nargs="+", choices=list(CONFIGS), help="run these configurations only")
    ap.add_argument("--analyse-only", action="store_true", help="do not start runs; analyse the finished ones")
    args = ap.parse_args()
    runs = os.path.abspath(args.runs)
    configs = args.only or list(CONFIGS)
    geoms = sorted({CONFIGS[c][0] for c in configs}, key=list(GEOMETRIES).index)

    with ThreadPoolExecutor(args.jobs) as pool:
        if args.analyse_only:
            decay = {g: json.load(open(os.path.join(runs, f"decay_{g}", "natural_period.json"))) for g in geoms}
        else:
            decay = dict(zip(geoms, pool.map(lambda g: natural_period(g, runs), geoms)))
        for g in geoms:
            print(f"natural period {g}: {decay[g]['period']:.4f} s, damping ratio {decay[g]['damping_ratio']:+.4f}",
                  flush=True)
        periods = {c: CONFIGS[c][1] or round(decay[CONFIGS[c][0]]["period"], 4) for c in configs}
        todo = [(c, r) for r in RTOLS for c in configs]
        if not args.analyse_only:
            for (c, r), s in zip(todo, pool.map(lambda m: member(m[0], m[1], periods[m[0]], runs), todo)):
                print(f"{c} rtol {r}: {s['status']}, {s.get('wall_seconds', float('nan')):.0f} s", flush=True)

    results, stats = {}, {}
    for c in configs:
        results[c] = []
        for r in RTOLS:
            out = os.path.join(runs, c, f"rtol{r}")
            try:
                s = json.load(open(os.path.join(out, "summary.json")))
            except OSError:
                continue
            row = {"rtol": r, "status": s["status"], "wall_seconds": s.get("wall_seconds"),
                   "steps": s.get("steps"), "n_fluid": s.get("n_fluid"), "n_fluid_final": s.get("n_fluid_final"),
                   "version": s.get("version")}
            if s["status"] == "ok":
                row.update(wall_rises(out, WINDOW, ARM_TOP))
            results[c].append(row)
        ok = [m for m in results[c] if m["status"] == "ok"]
        if ok:
            stats[c] = {k: ensemble([m[k] for m in ok])
                        for k in ("rise_left", "rise_right", "rise_both", "over_arm_fraction", "rise_x020")
                        if all(m[k] is not None for m in ok)}

    version = sorted({m.get("version") or "?" for ms in results.values() for m in ms})
    lines = [f"Version {', '.join(version)}. `python -m bench sloshing_study --jobs {args.jobs}`: one rank a run, "
             f"{args.jobs} at once; members differ in solver.rtol ({', '.join(RTOLS)}); rises above still water at "
             "the wall gauges in 10-20 s.", "",
             "Natural periods (free decay, 4 linear periods, damped-sinusoid fit of left - right wall elevation):", "",
             "| geometry | case | period [s] | damping ratio | cycles fitted |", "|---|---|---|---|---|"]
    for g in geoms:
        lines.append(f"| {g} | `cases/{GEOMETRIES[g]}` | {decay[g]['period']:.4f} | {decay[g]['damping_ratio']:+.4f} "
                     f"| {decay[g]['cycles']} |")
    lines += ["", "Members:", "", "| configuration | excitation period [s] | rtol | status | max rise L [cm] "
              "| max rise R [cm] | both [cm] | open water x = 0.2 m [cm] | gauge above the arm's top [% of 10-20 s] "
              "| fluid kept | wall [s] |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]
    for c in configs:
        for m in results[c]:
            if m["status"] == "ok":
                over = f"{100 * m['over_arm_fraction']:.1f}" if c == "l_seed" else "-"
                x020 = "-" if m["rise_x020"] is None else f"{100 * m['rise_x020']:.2f}"
                lines.append(f"| {c} | {periods[c]:.4f} | {m['rtol']} | ok | {100 * m['rise_left']:.2f} | "
                             f"{100 * m['rise_right']:.2f} | {100 * m['rise_both']:.2f} | {x020} | {over} | "
                             f"{m['n_fluid_final']}/{m['n_fluid']} | {m['wall_seconds']:.0f} |")
            else:
                lines.append(f"| {c} | {periods[c]:.4f} | {m['rtol']} | {m['status'][:60]} | | | | | | | |")
    lines += ["", "Ensembles (mean ± half the spread; the spread is max - min over the members):", "",
              "| configuration | excitation period [s] | members | max rise L [cm] | max rise R [cm] | both [cm] "
              "| range of both [cm] | open water x = 0.2 m [cm] |", "|---|---|---|---|---|---|---|---|"]
    for c in configs:
        if c not in stats:
            lines.append(f"| {LABELS[c]} | {periods[c]:.4f} | 0 | | | | | |")
            continue
        st = stats[c]
        cell = [f"{100 * st[k]['mean']:.2f} ± {50 * (st[k]['max'] - st[k]['min']):.2f}"
                for k in ("rise_left", "rise_right", "rise_both")]
        x020 = (f"{100 * st['rise_x020']['mean']:.2f} ± {50 * (st['rise_x020']['max'] - st['rise_x020']['min']):.2f}"
                if "rise_x020" in st else "-")
        lines.append(f"| {LABELS[c]} | {periods[c]:.4f} | {st['rise_both']['n']} | " + " | ".join(cell) +
                     f" | {100 * st['rise_both']['min']:.2f}-{100 * st['rise_both']['max']:.2f} | {x020} |")
    orders = {}
    for key, what in (("rise_both", "the largest rise at either wall gauge (`both`)"),
                      ("rise_x020", "the largest rise in open water at x = 0.2 m (the cases with that gauge)")):
        names, below, overlap = ordering(stats, key, MIN_MEMBERS)
        orders[key] = {"names": names, "below": below, "overlap": overlap}
        lines += ["", f"Ordering by {what}, lowest first: " + ", ".join(LABELS[c] for c in names) + ".", ""]
        lines += [f"- {LABELS[a]} < {LABELS[b]}: the ranges do not overlap." for a, b in below]
        lines += [f"- {LABELS[a]} and {LABELS[b]}: the ranges overlap, or an ensemble has fewer than {MIN_MEMBERS} "
                  "members; no ordering is claimed." for a, b in overlap]
    write_results(args.out, "sloshing_study", "\n".join(lines),
                  {"natural_periods": decay, "periods": periods, "members": results, "ensembles": stats,
                   "orderings": orders})
    for p in figures(runs, periods, stats, args.figures):
        print("wrote", os.path.relpath(p, ROOT))


if __name__ == "__main__":
    main()
