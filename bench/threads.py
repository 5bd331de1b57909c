"""Ranks against threads: the same case as R ranks x T Numba threads, for R x T = cores.

    .venv/bin/python -m bench threads [--case slosh.yaml] [--t-end 2] [--repeat 3] [--set k=v ...]

Each layout runs the case through the CLI (``--threads T`` on ``R`` ranks), one run at a
time, interleaved over the repeats; the table gives the median time loop (``wall_seconds``)
and its phases in ms a step.  Only the Numba passes are threaded (:mod:`sph_petsc.threads`);
the PPE solve and the halo run one thread per rank.  Writes OUT/threads_<case>.md and .json.
"""

import argparse
import os
import tempfile

from sph_petsc.runner import run_case

from bench.common import ROOT, write_results
from bench.common import median_run, phase_table

LAYOUTS = ((2, 1), (1, 2), (1, 1))   # (ranks, threads)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--case", default="slosh.yaml")
    ap.add_argument("--t-end", type=float, default=2.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    ap.add_argument("--out", default=os.path.join(ROOT, "bench", "results"))
    args = ap.parse_args()
    overrides = [f"time.t_end={args.t_end}", "output.snapshots=false"] + args.overrides
    runs = {lay: [] for lay in LAYOUTS}
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.repeat):
            for ranks, threads in LAYOUTS:
                out = os.path.join(tmp, f"{ranks}x{threads}_{k}")
                runs[(ranks, threads)].append(run_case(args.case, out, overrides, ranks, ["--threads", str(threads)]))
    med = {lay: median_run(r) for lay, r in runs.items()}
    base = med[LAYOUTS[0]]["wall_seconds"]
    lines = [f"`cases/{args.case}` to t = {args.t_end} s ({' '.join(args.overrides) or 'as shipped'}), "
             f"median of {args.repeat}; {med[LAYOUTS[0]]['n_fluid'] + med[LAYOUTS[0]]['n_wall']} particles.", "",
             "| ranks x threads | time loop [s] | steps | ms/step | vs 2 x 1 | threads in summary |",
             "|---|---|---|---|---|---|"]
    for (ranks, threads), s in med.items():
        lines.append(f"| {ranks} x {threads} | {s['wall_seconds']:.2f} | {s['steps']} | "
                     f"{1e3 * s['seconds_per_step']:.2f} | {s['wall_seconds'] / base:.2f} | {s.get('threads')} |")
    table = "\n".join(lines) + "\n\nPhases [ms/step]:\n\n" + phase_table(
        [(f"{r} x {t}", s) for (r, t), s in med.items()])
    name = "threads_" + os.path.splitext(os.path.basename(args.case))[0]
    write_results(args.out, name, table, {f"{r}x{t}": v for (r, t), v in runs.items()})


if __name__ == "__main__":
    main()
