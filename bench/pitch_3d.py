"""Akyildiz & Unal (2006)'s pitching 3D tank: transducers 2 and 8 on a 2-level ladder.

    .venv/bin/python -m bench pitch_3d [--spacings 0.03 0.02] [--ranks 2] [--out bench/results]

``cases/sloshing_pitch_3d.yaml`` (0.92 x 0.46 x 0.62 m, 75 % full, 4 deg sin(2 t) about the
bottom centre) at each spacing, one run at a time.  The wall sensors T2 and T8 (points on
the wall faces, every 0.01 s) against the digitised records
(``bench/data/sloshing_akyildiz2006_pitch_{2,8}.csv``, kPa, one point every 0.37 s) from
3 s on: the RMS of the difference at the experiment's points, as a fraction of the
measured range (max - min), and the peak (the largest value) as a ratio to the measured
one.  A second RMS compares the records with their means removed: the data's static level
(the transducer's zero, and its height as read from the paper's figure) is the least
certain part of them.  The figure (both levels against the data) goes to
docs/figures/pitch_3d.png.  Writes OUT/pitch_3d.md and .json.
"""

import os

from bench.common import ROOT
from bench.study import STEPS, WALL, Study, ladder, metric_columns
from sph_petsc.post.analysis import record_vs_experiment, reference_points, sensor_record

DATA = {p: os.path.join(ROOT, "bench", "data", f"sloshing_akyildiz2006_pitch_{p[1:]}.csv") for p in ("T2", "T8")}
FROM = 3.0   # [s]: the comparison starts here (the window; the start-up is left out)


def loads(run_dir, args=None):
    """Per transducer, from FROM on (:func:`sph_petsc.post.analysis.record_vs_experiment`, RMS
    over the measured range), and the record itself (``_records``: for the figure only)."""
    rec, out = sensor_record(run_dir), {"_records": {}}
    for name, path in DATA.items():
        t, p = rec["t"], rec[f"p_{name}"] / 1e3
        m = record_vs_experiment(t, p, *reference_points(path), window=(FROM, float("inf")), norm="range")
        out.update({f"{name}_{k}": m[k] for k in ("rms", "rms_fluct", "peak_ratio", "mean_sim", "mean_exp")})
        out["_records"][name] = (t, p)
    return out


def footer(medians, args):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for ax, (name, path) in zip(axes, DATA.items()):
        t_ref, p_ref = reference_points(path)
        ax.plot(t_ref, p_ref, "ko", ms=4, label="Akyildiz & Unal 2006 (digitised)")
        for label, m in medians.items():
            t, p = m["_records"][name]
            ax.plot(t, p, lw=1, label=label)
        ax.axvline(FROM, color="0.7", lw=0.8)
        ax.set_ylabel(f"{name} [kPa]")
        ax.legend(fontsize=7)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle("Pitching tank, 4 deg at 2 rad/s, 75 % filling: transducers 2 and 8")
    fig.tight_layout()
    os.makedirs(os.path.join(ROOT, "docs", "figures"), exist_ok=True)
    fig.savefig(os.path.join(ROOT, "docs", "figures", "pitch_3d.png"), dpi=110)
    labels = list(medians)
    lines = [f"From {FROM:g} s on.  Change between the levels (finer minus coarser):", "",
             "| levels | T2 RMS / range | T8 RMS / range | T2 peak ratio | T8 peak ratio |", "|---|---|---|---|---|"]
    for a, b in zip(labels, labels[1:]):
        ma, mb = medians[a], medians[b]
        lines.append(f"| {a} → {b} | " + " | ".join(f"{mb[k] - ma[k]:+.3f}" for k in (
            "T2_rms", "T8_rms", "T2_peak_ratio", "T8_peak_ratio")) + " |")
    lines += ["", "Mean level from 3 s [kPa], simulation / experiment: " + "; ".join(
        f"{label}: T2 {m['T2_mean_sim']:.3f} / {m['T2_mean_exp']:.3f}, T8 {m['T8_mean_sim']:.3f} / "
        f"{m['T8_mean_exp']:.3f}" for label, m in medians.items())]
    return lines


COLUMNS = metric_columns(DATA, (("RMS / range", "rms"), ("RMS / range, means removed", "rms_fluct"),
                                ("peak ratio", "peak_ratio")))

STUDY = Study(
    name="pitch_3d", doc=__doc__, case="sloshing_pitch_3d.yaml",
    options=[(("--spacings",), dict(type=float, nargs="+", default=[0.03, 0.02])),
             (("--ranks",), dict(type=int, default=2)), (("--t-end",), dict(type=float, default=10.0))],
    overrides=lambda a: [f"time.t_end={a.t_end}", "output.snapshots=false"],
    variants=lambda a: ladder(a.spacings, lambda dx: f"dx = {dx * 100:g} cm", a.ranks),
    columns=[STEPS, WALL] + COLUMNS, measure=loads, footer=footer)
main = STUDY.main

if __name__ == "__main__":
    main()
