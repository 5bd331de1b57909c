"""Buchner (2002)'s 2D dam-break wall pressure on a 3-level ladder.

    .venv/bin/python -m bench buchner [--spacings 0.02 0.01 0.005] [--ranks 2] [--out bench/results]

``cases/dam_break_buchner_2d.yaml`` (the Colagrossi & Landrini set-up, H = 0.6 m) at each
spacing, one run at a time.  For the sensors P1 and P2 on the right wall, each record is
sampled as the sensor would (bin means at its rate, ``sph_petsc.post.analysis.bin_means``),
made dimensionless (p / rho g H against t sqrt(g / H)) and compared over the span of the
experiment's digitised record (``bench/data/dambreak2d_buchner2002_wallpressure_P*.csv``):
the peak, the impulse (the integral of p* over the span) and the RMS of the difference (at
the experiment's points), each as a ratio to or a fraction of the experiment's.  The
footer gives the change between successive levels.  Writes OUT/buchner.md and .json.
"""

import math
import os

from bench.common import ROOT
from bench.study import STEPS, WALL, Study, ladder, metric_columns
from sph_petsc.post.analysis import bin_means, record_vs_experiment, reference_points, sensor_record

H, G = 0.6, 9.81
DATA = {p: os.path.join(ROOT, "bench", "data", f"dambreak2d_buchner2002_wallpressure_{p}.csv") for p in ("P1", "P2")}


def loads(run_dir, args=None):
    """Per sensor: peak ratio, impulse ratio and RMS / experiment's peak, over the record's span
    (:func:`sph_petsc.post.analysis.record_vs_experiment`, dimensionless)."""
    rec, out = sensor_record(run_dir), {}
    for name, path in DATA.items():
        t, p = bin_means(rec["t"], rec[f"p_{name}"], 1000.0)
        m = record_vs_experiment(t * math.sqrt(G / H), p / (1000.0 * G * H), *reference_points(path))
        out.update({f"{name}_{k}": m[k] for k in ("peak_ratio", "impulse_ratio", "rms")})
    return out


def footer(medians, args):
    labels = list(medians)
    lines = ["Change between successive levels (finer minus coarser):", "",
             "| levels | " + " | ".join(f"{p} peak / impulse / RMS" for p in DATA) + " |", "|---|---|---|"]
    for a, b in zip(labels, labels[1:]):
        ma, mb = medians[a], medians[b]
        lines.append(f"| {a} → {b} | " + " | ".join(
            " / ".join(f"{mb[f'{p}_{k}'] - ma[f'{p}_{k}']:+.3f}" for k in ("peak_ratio", "impulse_ratio", "rms"))
            for p in DATA) + " |")
    return lines


COLUMNS = metric_columns(DATA, (("peak ratio", "peak_ratio"), ("impulse ratio", "impulse_ratio"), ("RMS / peak", "rms")))

STUDY = Study(
    name="buchner", doc=__doc__, case="dam_break_buchner_2d.yaml",
    options=[(("--spacings",), dict(type=float, nargs="+", default=[0.02, 0.01, 0.005])),
             (("--ranks",), dict(type=int, default=2)), (("--t-end",), dict(type=float, default=1.9))],
    overrides=lambda a: [f"time.t_end={a.t_end}", "output.snapshots=false"],
    variants=lambda a: ladder(a.spacings, lambda dx: f"dx = H/{H / dx:.0f}", a.ranks),
    columns=[STEPS, WALL] + COLUMNS, measure=loads, footer=footer)
main = STUDY.main

if __name__ == "__main__":
    main()
