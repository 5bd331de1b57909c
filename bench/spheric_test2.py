"""SPHERIC Test 2 (Kleefsman et al. 2005): runs of cases/dam_break_3d.yaml against the experiment.

    .venv/bin/python -m bench spheric_test2 RUN_DIR [RUN_DIR ...] \
        [--md bench/results/spheric_test2.md] [--fig docs/figures/spheric_test2_probes.png]

Each RUN_DIR is a finished (or interrupted) run of the case, at any spacing; several runs
make a resolution ladder.  The experiment is ``bench/data/spheric_test2_kleefsman2005_exp.csv``
(a copy of ../shared/data/, whose header gives the source and the column-to-probe mapping;
probe positions in ``bench/data/spheric_test2_geometry.json``).

Measures, per run (written as a markdown table and a JSON next to it):

* H1-H4 RMS error in % of the initial depth 0.55 m over 0-2 s and 0-6 s (nan when the
  run ends earlier): our gauge (water height = elevation above still water + 0.55 m; 0 where the gauge
  line is dry) interpolated linearly onto the experiment's 1 kHz times;
* the P1 impact peak (the largest pressure in 0-1 s) and its time, against the experiment's
  (:func:`sph_petsc.post.analysis.record_vs_experiment`)
  (raw samples, no filter, no offset removed: the experiment's offset is ~ +-50 Pa);
* the same peak of a 10 ms running mean of each signal (both alike, on a 1 ms grid: the
  length of the experiment's impact rise), which a single-step spike cannot set;
* the arrival time at H1 and H2: the first time the water height exceeds 1 cm.

Time zero is the experiment's as its file states it (door release).  Our gate is removed at
t = 0 in no time, so no shift is applied; the arrival-time rows show the difference that
the door's finite opening makes, and nothing is fitted to the curves.
"""

import json
import os

import numpy as np

from sph_petsc.plot import load_run
from bench.common import ROOT, parser
from sph_petsc.post.analysis import bin_means, first_impact, record_error, record_vs_experiment, sensor_record

EXP = os.path.join(ROOT, "bench", "data", "spheric_test2_kleefsman2005_exp.csv")
DEPTH = 0.55          # the benchmark's initial water height [m]: the RMS reference
ARRIVAL = 0.01        # water height that counts as arrival at a gauge [m]
GAUGES = ("H1", "H2", "H3", "H4")
SENSORS = tuple(f"P{k}" for k in range(1, 9))
IMPACT_THRESHOLD = 500.0   # [Pa]: arrival at a pressure sensor, well above the experiment's +-90 Pa offset noise
FIRST_SECOND = (-np.inf, 1.0)   # the impact peak's window [s]
IMPACT_WINDOW = 0.1        # [s]: the first impact's impulse, from arrival over the peak and its decay


def experiment():
    with open(EXP) as fh:
        lines = [ln for ln in fh if not ln.startswith("#")]
    header = lines[0].strip().split(",")
    data = np.loadtxt(lines[1:], delimiter=",")
    return {h.split("_")[0]: data[:, k] for k, h in enumerate(header)}


def ours(run):
    summary, _, probes, _ = load_run(run)
    if probes is None:
        raise SystemExit(f"{run}: no probes.csv (not a run of cases/dam_break_3d.yaml?)")
    header, arr = probes
    out = {"t": arr[:, 0]}
    depth = summary["config"]["fill"]["depth"]
    for k, h in enumerate(header[1:], start=1):
        name = h.split("_", 1)[1]
        v = arr[:, k]
        out[name] = np.nan_to_num(v + depth, nan=0.0) if h.startswith("eta_") else v
    return summary, out


def arrival(t, height):
    wet = np.nonzero(height > ARRIVAL)[0]
    return float(t[wet[0]]) if len(wet) else float("nan")


def running_mean_peak(t, p, window=0.010, t1=1.0):
    """The largest ``window`` running mean of p in 0-t1 s, on a 1 ms grid (both signals alike)."""
    grid = np.arange(0.0, t1, 0.001)
    m = np.isfinite(p)
    v = np.interp(grid, t[m], p[m])
    k = max(1, int(round(window / 0.001)))
    return float(np.convolve(v, np.ones(k) / k, mode="valid").max())


def measure(run, exp):
    summary, sim = ours(run)
    t_end = float(sim["t"][-1])
    row = {"run": run, "dx": summary["config"]["particles"]["spacing"], "n_fluid": summary["n_fluid"],
           "n_wall": summary["n_wall"], "ranks": summary["ranks"], "t_final": t_end,
           "wall_seconds": summary.get("wall_seconds"), "steps": summary.get("steps"), "status": summary["status"]}
    for g in GAUGES:
        for a, b in ((0.0, 2.0), (0.0, 6.0)):
            if t_end < b - 1e-6:   # the run does not cover the window: no number
                row[f"{g}_rms_{a:g}_{b:g}"] = float("nan")
                continue
            m = (exp["t"] >= a) & (exp["t"] <= b)
            row[f"{g}_rms_{a:g}_{b:g}"] = 100 * record_error(exp["t"][m], exp[g][m], sim["t"], sim[g]) / DEPTH
    for g in ("H1", "H2"):
        row[f"{g}_arrival"] = arrival(sim["t"], sim[g])
        row[f"{g}_arrival_exp"] = arrival(exp["t"], exp[g])
    m = record_vs_experiment(sim["t"], sim["P1"], exp["t"], exp["P1"], window=FIRST_SECOND)
    row.update({f"P1_{k}": m[k] for k in ("peak", "peak_t", "peak_exp", "peak_t_exp", "peak_ratio")})
    row["P1_peak_10ms"] = running_mean_peak(sim["t"], sim["P1"])
    row["P1_peak_10ms_exp"] = running_mean_peak(exp["t"], exp["P1"])
    sampled = sampled_sensors(run, summary)
    for name, record in sampled.items():   # the figure plots the sensors where the run has them
        sim[f"sensor_{name}"] = record
    if "P1" in sampled:
        row.update(wall_sensor_loads(*sampled["P1"], exp))
    return row, sim


def sampled_sensors(run, summary):
    """{name: (t, p)}: each wall sensor's record sampled at its rate (bin means; the record
    as computed at rate 0), or {} for a run without sensors.csv."""
    if not os.path.exists(os.path.join(run, "sensors.csv")):
        return {}
    rec = sensor_record(run)
    out = {}
    for s in summary["config"]["probes"]["wall_sensors"]:
        t, p = rec["t"], rec[f"p_{s['name']}"]
        out[s["name"]] = bin_means(t, p, s["rate"]) if s["rate"] > 0 else (t, p)
    return out


def wall_sensor_loads(ts, ps, exp):
    """P1 as the experiment measures it (a wall sensor, cases/dam_break_3d.yaml's
    probes.wall_sensors), from its sampled record (ts, ps): the peak in 0-1 s, and the
    arrival and impulse of the first impact (IMPACT_WINDOW seconds from where p first
    exceeds IMPACT_THRESHOLD, sph_petsc.post.analysis.first_impact), against the experiment's
    1 kHz record."""
    m = record_vs_experiment(ts, ps, exp["t"], exp["P1"], window=FIRST_SECOND)
    out = {f"P1_sensor_{k}": m[k] for k in ("peak", "peak_t", "peak_ratio")}
    out["P1_arrival"], out["P1_impulse"] = first_impact(ts, ps, IMPACT_THRESHOLD, IMPACT_WINDOW)
    out["P1_arrival_exp"], out["P1_impulse_exp"] = first_impact(exp["t"], exp["P1"], IMPACT_THRESHOLD, IMPACT_WINDOW)
    out["P1_impulse_ratio"] = out["P1_impulse"] / out["P1_impulse_exp"]
    return out


def figure(results, exp, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(4, 3, figsize=(13, 10), sharex=True)
    names = list(GAUGES) + list(SENSORS)
    for ax, name in zip(axes.T.flat, names):
        scale = 1.0 if name.startswith("H") else 1e-3
        ax.plot(exp["t"], exp[name] * scale, color="k", lw=0.7, label="experiment (Kleefsman et al. 2005)")
        for row, sim in results:
            t, v = sim.get(f"sensor_{name}", (sim["t"], sim[name]))   # a wall sensor where the run has one
            ax.plot(t, v * scale, lw=0.8, label=f"sph_petsc, dx = {100 * row['dx']:.3g} cm")
        ax.set_title(name, fontsize=9)
        ax.set_ylabel("water height [m]" if name.startswith("H") else "pressure [kPa]", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.set_xlim(0, 6)
    for ax in axes[-1]:
        ax.set_xlabel("time t [s]", fontsize=8)
    axes[0, 0].legend(fontsize=7)
    sensed = any("sensor_P1" in sim for _, sim in results)
    fig.suptitle("SPHERIC Test 2: wave gauges H1-H4 and pressure sensors P1-P8 on the box against the "
                 "experiment (gate removed at t = 0, no time shift)"
                 + ("; P: wall sensors, 9 mm, bin means at 1 kHz" if sensed else "; P: point probes"), fontsize=10)
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def table(rows):
    out = ["| dx [cm] | fluid + wall particles | ranks | simulated [s] | wall [s] | steps | "
           + " | ".join(f"{g} RMS 0-2 s / 0-6 s [%]" for g in GAUGES)
           + " | P1 peak [kPa] (exp.) | P1 peak time [s] (exp.) | P1 peak ratio | P1 peak of the 10 ms mean [kPa] (exp.) "
           "| arrival H1 [s] (exp.) | arrival H2 [s] (exp.) |",
           "|" + "---|" * (6 + len(GAUGES) + 6)]
    for r in rows:
        wall = f"{r['wall_seconds']:.0f}" if r["wall_seconds"] is not None else "-"
        out.append(
            f"| {100 * r['dx']:.3g} | {r['n_fluid']} + {r['n_wall']} | {r['ranks']} | {r['t_final']:.2f} | {wall} | "
            f"{r['steps']} | "
            + " | ".join(f"{r[f'{g}_rms_0_2']:.1f} / {r[f'{g}_rms_0_6']:.1f}" for g in GAUGES)
            + f" | {r['P1_peak'] / 1e3:.2f} ({r['P1_peak_exp'] / 1e3:.2f}) | {r['P1_peak_t']:.3f} ({r['P1_peak_t_exp']:.3f})"
            f" | {r['P1_peak_ratio']:.2f} | {r['P1_peak_10ms'] / 1e3:.2f} ({r['P1_peak_10ms_exp'] / 1e3:.2f})"
            f" | {r['H1_arrival']:.3f} ({r['H1_arrival_exp']:.3f}) | "
            f"{r['H2_arrival']:.3f} ({r['H2_arrival_exp']:.3f}) |")
    sensed = [r for r in rows if "P1_sensor_peak" in r]
    if sensed:
        out += ["", f"P1 as a wall sensor (9 mm disc on the box face, record sampled at 1 kHz); impulse over "
                f"{IMPACT_WINDOW:g} s from arrival (p > {IMPACT_THRESHOLD:g} Pa):", "",
                "| dx [cm] | peak [kPa] (exp.) | peak ratio | peak time [s] | arrival [s] (exp.) | "
                "impulse [Pa s] (exp.) | impulse ratio |", "|---|---|---|---|---|---|---|"]
        for r in sensed:
            out.append(f"| {100 * r['dx']:.3g} | {r['P1_sensor_peak'] / 1e3:.2f} ({r['P1_peak_exp'] / 1e3:.2f}) | "
                       f"{r['P1_sensor_peak_ratio']:.2f} | {r['P1_sensor_peak_t']:.3f} | {r['P1_arrival']:.3f} "
                       f"({r['P1_arrival_exp']:.3f}) | {r['P1_impulse']:.0f} ({r['P1_impulse_exp']:.0f}) | "
                       f"{r['P1_impulse_ratio']:.2f} |")
    return "\n".join(out) + "\n"


def main():
    ap = parser(__doc__, out=None)
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--md", default=os.path.join(ROOT, "bench", "results", "spheric_test2.md"))
    ap.add_argument("--fig", default=os.path.join(ROOT, "docs", "figures", "spheric_test2_probes.png"))
    args = ap.parse_args()
    exp = experiment()
    results = sorted((measure(r, exp) for r in args.runs), key=lambda rs: -rs[0]["dx"])
    rows = [r for r, _ in results]
    text = table(rows)
    print(text)
    with open(args.md, "w") as fh:
        fh.write("# SPHERIC Test 2 against the experiment\n\n"
                 f"    .venv/bin/python -m bench spheric_test2 {' '.join(args.runs)}\n\n"
                 "Goals (issue 12): H RMS <= 10 % of 0.55 m to 2 s; P1 peak within +-25 %.\n\n" + text)
    with open(os.path.splitext(args.md)[0] + ".json", "w") as fh:
        json.dump(rows, fh, indent=1)
    figure(results, exp, args.fig)
    print(args.md, args.fig)


if __name__ == "__main__":
    main()
