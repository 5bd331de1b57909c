"""Cost of one BoomerAMG set-up and one V-cycle against the number of rows.

    .venv/bin/python -m bench amg_cost [--ranks 1 2] [--sizes 20 40 56 80 160] [--repeat 6]

For 2D five-point Poisson matrices (m x m grid, a small shift so that the matrix is
definite) with the solver's defaults (:class:`sph_petsc.parallel.ppe.PPESolver`: BoomerAMG with
PMIS and ext+i), on each rank count: the median time of a preconditioner set-up (a new
KSP each time) and the mean time of one V-cycle (``PCApply``), in total and per row.  It
tells whether the PPE's cost at the slosh case's size (3162 rows) is a fixed overhead or
proportional to the rows.  Prints a markdown table.
"""

import argparse
import sys
import time

import numpy as np

from bench.common import parser, run_worker
from sph_petsc.run.runner import start


def laplacian_rows(m, lo, hi):
    """Rows lo..hi-1 of the 5-point Laplacian on an m x m grid (+0.05 on the diagonal)."""
    ptr, cols, vals = [0], [], []
    for r in range(lo, hi):
        i, j = divmod(r, m)
        entries = [(r, 4.05)]
        for a, b in ((i - 1, j), (i + 1, j), (i, j - 1), (i, j + 1)):
            if 0 <= a < m and 0 <= b < m:
                entries.append((a * m + b, -1.0))
        cols += [c for c, _ in entries]
        vals += [v for _, v in entries]
        ptr.append(len(cols))
    return np.array(ptr), np.array(cols, dtype=np.int32), np.array(vals)


def worker(sizes, repeat):
    from sph_petsc.parallel.ppe import PPESolver

    comm = start()
    out = []
    for m in sizes:
        n = m * m
        lo, hi = comm.rank * n // comm.size, (comm.rank + 1) * n // comm.size
        rows = laplacian_rows(m, lo, hi)
        solver = PPESolver(comm, 1e-8, 500, {}, 0)
        setups = []
        for _ in range(repeat):
            solver.assemble(*rows)          # without reuse: a new KSP, never set up
            solver.ksp.setOperators(solver.A)
            comm.Barrier()
            t0 = time.perf_counter()
            solver.ksp.setUp()
            comm.Barrier()
            setups.append(time.perf_counter() - t0)
        pc = solver.ksp.getPC()
        b = solver.A.createVecLeft()
        b.setRandom()
        y = b.duplicate()
        comm.Barrier()
        t0 = time.perf_counter()
        for _ in range(50):
            pc.apply(b, y)
        comm.Barrier()
        vcycle = (time.perf_counter() - t0) / 50
        out.append((n, float(np.median(setups)), vcycle))
        solver.destroy()
    if comm.rank == 0:
        for n, s, v in out:
            print(f"| {comm.size} | {n} | {1e3 * s:.2f} | {1e6 * s / n:.2f} | {1e3 * v:.3f} | {1e6 * v / n:.3f} |")


def main():
    ap = parser(__doc__, out=None)
    ap.add_argument("--ranks", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--sizes", type=int, nargs="+", default=[20, 40, 56, 80, 160])
    ap.add_argument("--repeat", type=int, default=6)
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        return worker(args.sizes, args.repeat)
    print("| ranks | rows | set-up [ms] | set-up per row [µs] | V-cycle [ms] | V-cycle per row [µs] |")
    print("|---|---|---|---|---|---|")
    sys.stdout.flush()
    for r in args.ranks:
        run_worker("bench.amg_cost", r, "--worker", "--repeat", str(args.repeat), "--sizes", *map(str, args.sizes))


if __name__ == "__main__":
    main()
