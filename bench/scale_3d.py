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

import argparse
import glob
import os
import statistics
import sys
import tempfile
import xml.etree.ElementTree as ET

from sph_petsc.run.runner import run_case

from bench.common import ROOT, phase_table, write_results
from sph_petsc.post.analysis import median_run, median_shares

CASE = "dam_break_3d.yaml"


def overrides(dx, t_end, snapshots=False):
    return [f"particles.spacing={dx}", f"time.t_end={t_end}", f"output.snapshots={'true' if snapshots else 'false'}",
            "time.output_interval=0.01", "probes.interval=0.01"]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--steps-time", type=float, default=0.03)
    ap.add_argument("--spacings", type=float, nargs=2, default=[0.04, 0.015])
    ap.add_argument("--million", type=float, default=0.009)
    ap.add_argument("--skip-million", action="store_true")
    ap.add_argument("--name", default="scale_3d", help="result file name in --out")
    ap.add_argument("--out", default=os.path.join(ROOT, "bench", "results"))
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    runs = {(dx, r): [] for dx in args.spacings for r in (1, 2)}
    raw = {"command": " ".join(["bench/scale_3d.py"] + sys.argv[1:])}
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.repeat):
            for dx in args.spacings:
                for r in (1, 2):
                    s = run_case(CASE, os.path.join(tmp, f"d{dx}_{r}_{k}"), overrides(dx, args.steps_time), r)
                    if s.get("status") != "ok":
                        sys.exit(f"scale_3d: dx {dx} on {r} rank(s) failed: {s.get('status')}")
                    runs[(dx, r)].append(s)
                    print(f"dx {dx} {r} rank(s): {s['seconds_per_step']:.3f} s/step", flush=True)
        rows = ["| dx [m] | particles | ranks | s/step (median) | speed-up 1 -> 2 | PPE solve % | assembly % | "
                "operators % | neighbours % | halo % | peak memory [MB] |", "|" + "---|" * 11]
        raw["runs"] = []
        for dx in args.spacings:
            base = None
            for r in (1, 2):
                ss = runs[(dx, r)]
                sps = statistics.median(s["seconds_per_step"] for s in ss)
                base = base or sps
                n = ss[0]["n_fluid"] + ss[0]["n_wall"]
                share = median_shares(ss, ("ppe_solve", "ppe_assembly", "operators", "neighbours", "halo"))
                peak = statistics.median(s["peak_memory_bytes"] for s in ss)
                raw["runs"].append({"dx": dx, "particles": n, "ranks": r, "seconds_per_step": sps,
                                    "speedup": base / sps, "shares": share, "peak_bytes": peak,
                                    "all_seconds_per_step": [s["seconds_per_step"] for s in ss]})
                rows.append(f"| {dx} | {n} | {r} | {sps:.3f} | {base / sps:.2f} | "
                            + " | ".join(f"{share[p]:.0f}" for p in share) + f" | {peak / 2 ** 20:.0f} |")
        lines = []
        for r in (1, 2):
            a, b = [x for x in raw["runs"] if x["ranks"] == r]
            slope = (b["peak_bytes"] - a["peak_bytes"]) / (b["particles"] - a["particles"])
            raw[f"bytes_per_particle_{r}"] = slope
            lines.append(f"* peak memory per particle on {r} rank(s) (slope between the two spacings): {slope:.0f} bytes")
        text = "\n".join(rows) + "\n\n" + "\n".join(lines)
        text += "\n\n" + phase_table([(f"dx {dx}, {r} rank(s)", median_run(runs[(dx, r)]))
                                        for dx in args.spacings for r in (1, 2)])

        if not args.skip_million:
            out = os.path.join(tmp, "million")
            s = run_case(CASE, out, overrides(args.million, 0.02, snapshots=True), 2)
            n = s["n_fluid"] + s["n_wall"]
            startup = s["total_seconds"] - s["wall_seconds"]
            snaps = sorted(glob.glob(os.path.join(out, "snapshots", "snap_*.h5")))
            xdmf = os.path.join(out, "snapshots", "snapshots.xdmf")
            grids = len(ET.parse(xdmf).getroot().findall(".//Grid[@GridType='Uniform']")) if os.path.exists(xdmf) else 0
            per = (s["peak_memory_bytes"] - s["startup_memory_bytes"]) / n
            m = {"dx": args.million, "particles": n, "n_fluid": s["n_fluid"], "status": s["status"],
                 "steps": s["steps"], "seconds_per_step": s["seconds_per_step"], "startup_seconds": startup,
                 "startup_in_steps": startup / s["seconds_per_step"], "bytes_per_particle": per,
                 "peak_memory_bytes": s["peak_memory_bytes"], "snapshots": len(snaps), "xdmf_grids": grids,
                 "snapshot_bytes": sum(os.path.getsize(f) for f in snaps), "phase_seconds": s["phase_seconds"],
                 "ppe_iterations_mean": s["ppe_iterations_mean"], "max_rank_share": s.get("max_rank_share")}
            raw["million"] = m
            text += (f"\n\n**A million particles**: dx = {args.million} m, {n} particles ({s['n_fluid']} fluid) on 2 ranks, "
                     f"{s['steps']} steps ({s['status']}): {s['seconds_per_step']:.1f} s per step "
                     f"(PPE {s['ppe_iterations_mean']:.1f} CG iterations), start-up {startup:.1f} s "
                     f"= {startup / s['seconds_per_step']:.1f} steps, {per:.0f} bytes per particle "
                     f"(peak {s['peak_memory_bytes'] / 2 ** 30:.2f} GiB over both ranks), "
                     f"{len(snaps)} parallel HDF5 snapshots ({m['snapshot_bytes'] / 2 ** 20:.0f} MiB) indexed by an "
                     f"XDMF of {grids} grids.")
            if m["max_rank_share"]:
                text += f" The most particles one rank held: {100 * m['max_rank_share']:.0f} % of the case."
            text += "\n\n" + phase_table([(f"dx {args.million}, 2 ranks", s)])
    write_results(args.out, args.name, f"    .venv/bin/python {raw['command']}\n\n" + text, raw)


if __name__ == "__main__":
    main()
