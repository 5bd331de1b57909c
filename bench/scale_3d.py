"""The 3D dam break at scale: 1 -> 2 rank speed-up, memory per particle, a million particles.

    .venv/bin/python -m bench scale_3d [--repeat 3] [--steps-time 0.03] [--million 0.009]
                                       [--out bench/results] [--skip-million]

All runs are ``cases/dam_break_3d.yaml`` (SPHERIC Test 2) at a finer spacing, from t = 0
for ``--steps-time`` seconds (the column starts to fall; about 3 steps of 10 ms):

* **speed-up**: dx = 4 cm (26 782 particles) and 1.5 cm (314 291 particles, > 200 000) on
  1 and 2 ranks, ``--repeat`` times interleaved; the median seconds per step of each, and
  t(1 rank) / t(2 ranks);
* **memory per particle**: the slope of the peak resident memory (summed over ranks)
  between the two spacings on the same rank count, which removes the fixed footprint of
  Python, PETSc, hypre and the Numba kernels (as ``bench/profile.py``);
* **a million particles**: dx = ``--million`` (9 mm: 1 228 708 particles) on 2 ranks, once,
  with parallel HDF5 snapshots every 0.01 s and their XDMF index: seconds per step, the
  start-up (generation, neighbour search, warm-up: ``total_seconds - wall_seconds``) in
  steps, memory per particle (peak less the start-up footprint of the interpreter and the
  libraries, over the particles), and the largest share of the particles one rank held.

Writes ``OUT/scale_3d.md`` and ``.json``.  Heavy: about 15 minutes, with nothing else running.
"""

import glob
import os
import statistics
import sys
import xml.etree.ElementTree as ET

from bench.common import phase_table
from bench.study import PARTICLES, Column, Study, Variant, cell, public
from sph_petsc.post.analysis import median_shares

SHARES = {"ppe_solve": "PPE solve", "ppe_assembly": "assembly", "operators": "operators", "neighbours": "neighbours",
          "halo": "halo"}


def overrides(dx, t_end, snapshots=False):
    return [f"particles.spacing={dx}", f"time.t_end={t_end}", f"output.snapshots={'true' if snapshots else 'false'}",
            "time.output_interval=0.01", "probes.interval=0.01"]


def files(out, args):
    """The million run's snapshots: their number and bytes, and the grids of their XDMF index."""
    snaps = sorted(glob.glob(os.path.join(out, "snapshots", "snap_*.h5")))
    xdmf = os.path.join(out, "snapshots", "snapshots.xdmf")
    grids = len(ET.parse(xdmf).getroot().findall(".//Grid[@GridType='Uniform']")) if os.path.exists(xdmf) else 0
    return {"snapshots": len(snaps), "xdmf_grids": grids, "snapshot_bytes": sum(os.path.getsize(f) for f in snaps)}


def variants(a):
    out = [Variant(f"dx {dx}, {r} rank(s)", overrides(dx, a.steps_time), r, group=dx, cells={"dx": dx, "ranks": r})
           for dx in a.spacings for r in (1, 2)]
    return out + ([] if a.skip_million else [Variant("million", overrides(a.million, 0.02, snapshots=True), 2,
                                                     measure=files, once=True, cells={"million": True})])


def sps(s):
    return statistics.median(r["seconds_per_step"] for r in s["_repeats"])


def peak(s):
    return statistics.median(r["peak_memory_bytes"] for r in s["_repeats"])


def footer(medians, args):
    ladder = [m for m in medians.values() if m and "million" not in m["_v"]]
    lines = []
    for r in (1, 2):
        a, b = [m for m in ladder if m["_v"]["ranks"] == r][:2]
        slope = (peak(b) - peak(a)) / (b["n_fluid"] + b["n_wall"] - a["n_fluid"] - a["n_wall"])
        lines.append(f"* peak memory per particle on {r} rank(s) (slope between the two spacings): {slope:.0f} bytes")
    lines += ["", phase_table([(m["_v"]["label"], public(m)) for m in ladder])]
    s = medians.get("million")
    if s:
        n, startup = s["n_fluid"] + s["n_wall"], s["total_seconds"] - s["wall_seconds"]
        per = (s["peak_memory_bytes"] - s["startup_memory_bytes"]) / n
        text = (f"**A million particles**: dx = {args.million} m, {n} particles ({s['n_fluid']} fluid) on 2 ranks, "
                f"{s['steps']} steps ({s['status']}): {s['seconds_per_step']:.1f} s per step "
                f"(PPE {s['ppe_iterations_mean']:.1f} CG iterations), start-up {startup:.1f} s "
                f"= {startup / s['seconds_per_step']:.1f} steps, {per:.0f} bytes per particle "
                f"(peak {s['peak_memory_bytes'] / 2 ** 30:.2f} GiB over both ranks), "
                f"{s['snapshots']} parallel HDF5 snapshots ({s['snapshot_bytes'] / 2 ** 20:.0f} MiB) indexed by an "
                f"XDMF of {s['xdmf_grids']} grids.")
        if s.get("max_rank_share"):
            text += f" The most particles one rank held: {100 * s['max_rank_share']:.0f} % of the case."
        lines += ["", text, "", phase_table([(f"dx {args.million}, 2 ranks", public(s))])]
    return lines


STUDY = Study(
    name="scale_3d", doc=__doc__, case="dam_break_3d.yaml", variants=variants, repeats=3, lead=False, phases=False,
    rows=lambda s: [] if "million" in s["_v"] else [s], footer=footer, footer_all=False,
    title=lambda a, runs: "    .venv/bin/python " + " ".join(["-m bench scale_3d"] + sys.argv[1:]),
    options=[(("--steps-time",), dict(type=float, default=0.03)),
             (("--spacings",), dict(type=float, nargs=2, default=[0.04, 0.015])),
             (("--million",), dict(type=float, default=0.009)), (("--skip-million",), dict(action="store_true"))],
    columns=[cell("dx", "dx [m]"), PARTICLES, cell("ranks"), Column("s/step (median)", sps, "{:.3f}"),
             Column("speed-up 1 -> 2", lambda r, g, k: sps(g[0]) / sps(r), "{:.2f}", cross=True)]
    + [Column(f"{h} %", (lambda p: lambda s: median_shares(s["_repeats"], (p,))[p])(p), "{:.0f}") for p, h in SHARES.items()]
    + [Column("peak memory [MB]", lambda s: peak(s) / 2 ** 20, "{:.0f}")])
main = STUDY.main

if __name__ == "__main__":
    main()
