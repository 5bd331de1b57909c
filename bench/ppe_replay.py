"""Replay recorded PPE systems of a case through several solver configurations.

    .venv/bin/python -m bench ppe_replay [--ranks 2] [--at 2 12] [--systems 30] [--repeat 5] [--out bench/results]
    .venv/bin/python -m bench ppe_replay --case dam_break_3d --dt 0.0025 --reuse 0 --configs 3d \
        --at 0.5 1.5 --systems 20 --repeat 3 --name ppe_replay_3d

``--configs 3d`` measures the BoomerAMG settings that hypre recommends for 3D problems
(strong threshold 0.5 instead of 0.25; HMIS or PMIS coarsening with ext+i interpolation;
aggressive coarsening on the first level; P_max), against PETSc's defaults, on the
systems of the 3D dam break (recorded with a fixed step ``--dt``, the case's own settings;
``--reuse`` is the preconditioner reuse of the replay).  ``--configs reuse`` compares
rebuilding with reusing, on systems recorded with one row per particle:

    .venv/bin/python -m bench ppe_replay --case dam_break_3d --dt 0.0025 --configs reuse \
        --record-set solver.pc_reuse=10 --at 0.5 1.5 --systems 20 --repeat 3 --name ppe_replay_3d_reuse

The 400 calm steps of ``bench/solvers.py`` say little about the violent phase of the
sloshing, where a step's PPE costs twice as much.  This records the PPE systems (each
rank's CSR rows and right-hand side) of ``--systems`` consecutive steps starting at each
time of ``--at`` (seconds) of ``cases/slosh.yaml`` with its own settings, then solves
the same sequences with each configuration below through :class:`sph_petsc.parallel.ppe.PPESolver`
(assembly + set-up + solve, with its preconditioner reuse, CG stopping on the true
residual unless stated), ``--repeat`` times
interleaved.  It reports the median time per system, the mean CG iterations, the
preconditioner set-ups, and the largest error against a tight solve (rtol 1e-14) on the
strongly coupled rows (diagonal at least a quarter of the median; a wall particle whose
only fluid neighbour sits at the edge of the support has a tiny diagonal, and its value
is the least determined by any solver).  Writes ``OUT/ppe_replay.md`` and ``.json``.
"""

import argparse
import json
import os
import sys
import tempfile
import time

import numpy as np

from bench.common import ROOT, parser, run_worker, write_results
from sph_petsc.run.runner import start

H = "pc_hypre_boomeramg_"
PMIS = {H + "coarsen_type": "PMIS", H + "interp_type": "ext+i", H + "P_max": 4}
CONFIGS = {
    "BoomerAMG, PMIS + ext+i + P_max 4 (the sloshing cases' setting)": PMIS,
    "the same, stopping on the preconditioned residual (PETSc's default for CG)":
        dict(PMIS, ksp_norm_type="preconditioned"),
    "BoomerAMG, PETSc's settings (Falgout, classical; the code's default)": {},
    "BoomerAMG, HMIS + ext+i + P_max 4": dict(PMIS, **{H + "coarsen_type": "HMIS"}),
    "BoomerAMG, PMIS + ext+i + Jacobi smoother": dict(PMIS, **{H + "relax_type_all": "Jacobi",
                                                        H + "relax_type_coarse": "Gaussian-elimination"}),
    "BoomerAMG, PMIS + ext+i + aggressive coarsening (agg_nl 1)": dict(PMIS, **{H + "agg_nl": 1}),
    "block Jacobi / ICC(0)": {"pc_type": "bjacobi", "sub_pc_type": "icc"},
}
S5 = {H + "strong_threshold": 0.5}
CONFIGS_3D = {
    "BoomerAMG, PETSc's settings (Falgout, classical, strong threshold 0.25; the code's default)": {},
    "the same, strong threshold 0.5": S5,
    "HMIS + ext+i + P_max 4, strong 0.5": dict(S5, **{H + "coarsen_type": "HMIS", H + "interp_type": "ext+i",
                                                     H + "P_max": 4}),
    "PMIS + ext+i + P_max 4, strong 0.5": dict(S5, **PMIS),
    "HMIS + ext+i + P_max 4, strong 0.5, aggressive coarsening (agg_nl 1)":
        dict(S5, **{H + "coarsen_type": "HMIS", H + "interp_type": "ext+i", H + "P_max": 4, H + "agg_nl": 1}),
    "PMIS + ext+i + P_max 4, strong 0.5, aggressive coarsening (agg_nl 1)": dict(S5, **PMIS, **{H + "agg_nl": 1}),
    "HMIS + ext+i + P_max 2, strong 0.5": dict(S5, **{H + "coarsen_type": "HMIS", H + "interp_type": "ext+i",
                                                     H + "P_max": 2}),
    "block Jacobi / ICC(0)": {"pc_type": "bjacobi", "sub_pc_type": "icc"},
}
# preconditioner reuse in 3D: replayed on systems recorded with one row per particle
# (--record-set solver.pc_reuse=10), the only layout in which a hierarchy can be reused
HMIS_AGG = CONFIGS_3D["HMIS + ext+i + P_max 4, strong 0.5, aggressive coarsening (agg_nl 1)"]
CONFIGS_REUSE = {
    "PETSc's settings, rebuilt every step": {"_reuse": 0},
    "PETSc's settings, reused <= 10 steps": {"_reuse": 10},
    "HMIS + ext+i + P_max 4, strong 0.5, agg_nl 1, rebuilt every step": dict(HMIS_AGG, _reuse=0),
    "HMIS + ext+i + P_max 4, strong 0.5, agg_nl 1, reused <= 10 steps": dict(HMIS_AGG, _reuse=10),
}

# Issue 35 item 4: cheaper cycles for the sloshing's violent phase (symmetric smoothers only:
# the preconditioner of CG), and the reuse against rebuilding, on the shipped 2D setting
CONFIGS_VIOLENT = {
    "PMIS + ext+i + P_max 4 (shipped), reused <= 20 steps (the 2D default)": dict(PMIS, _reuse=20),
    "the same, reused <= 10 steps": dict(PMIS, _reuse=10),
    "the same, reused <= 40 steps": dict(PMIS, _reuse=40),
    "the same, rebuilt every step": dict(PMIS, _reuse=0),
    "Jacobi smoother, reused <= 20": dict(PMIS, _reuse=20, **{H + "relax_type_all": "Jacobi",
                                                              H + "relax_type_coarse": "Gaussian-elimination"}),
    "l1-scaled Jacobi smoother, reused <= 20": dict(PMIS, _reuse=20, **{H + "relax_type_all": "l1scaled-Jacobi",
                                                                        H + "relax_type_coarse": "Gaussian-elimination"}),
    "Chebyshev smoother, reused <= 20": dict(PMIS, _reuse=20, **{H + "relax_type_all": "Chebyshev",
                                                                 H + "relax_type_coarse": "Gaussian-elimination"}),
    "strong threshold 0.5, reused <= 20": dict(PMIS, _reuse=20, **{H + "strong_threshold": 0.5}),
    "interpolation truncated at 0.2 (trunc_factor), reused <= 20": dict(PMIS, _reuse=20, **{H + "truncfactor": 0.2}),
}


def merged_rows(diag, offdiag, first):
    """One CSR with global columns from MPIAIJ's two blocks, the diagonal first in each row
    (the replay reads it there)."""
    (di, dj, da), (oi, oj, oa) = diag, offdiag
    n = len(di) - 1
    rows = np.concatenate([np.repeat(np.arange(n), np.diff(di)), np.repeat(np.arange(n), np.diff(oi))])
    cols = np.concatenate([dj.astype(np.int64) + first, oj.astype(np.int64)])
    vals = np.concatenate([da, oa])
    order = np.lexsort((cols, cols != rows + first, rows))
    indptr = np.concatenate([[0], np.cumsum(np.bincount(rows, minlength=n))])
    return indptr, cols[order], vals[order]


def record(tmp, t0, n_systems, case_name="slosh", dt=None, extra=()):
    """Run the case to t0 (fixed step: the case's, or ``dt``) and save the next n_systems
    PPE systems (per rank)."""
    from sph_petsc.config.case import load_case
    from sph_petsc.run.simulation import Simulation

    comm = start()
    case = load_case(os.path.join(ROOT, "cases", f"{case_name}.yaml"),
                     ["output.snapshots=false"] + ([f"time.dt={dt}"] if dt else []) + list(extra))
    sim = Simulation(case, comm, os.path.join(tmp, "run"), quiet=True)
    ppe, scheme = sim.ppe, sim.scheme
    scheme.warmup(sim.parts)
    recorder = Recorder(comm, lambda k: os.path.join(tmp, f"t{t0:g}_{k:03d}_r{comm.rank}.npz"))
    ppe.observers.append(recorder)
    n0 = int(round(t0 / case.time.dt))
    t, step = 0.0, 0
    while step < n0 + n_systems:
        recorder.on = step >= n0
        sim.parts, _ = scheme.step(sim.parts, t, case.time.dt)
        step += 1
        t = step * case.time.dt
    ppe.observers.remove(recorder)


class Recorder:
    """A PPE solver observer (``PPESolver.observers``) that saves each system while ``on``:
    this rank's rows as global CSR (taken before PETSc renumbers the off-diagonal columns
    in place) and the right-hand side, to ``path(k)`` for the k-th system."""

    def __init__(self, comm, path):
        self.comm, self.path, self.on, self.k, self.csr = comm, path, False, 0, None

    def assembled(self, diag, offdiag):
        if self.on:
            first = self.comm.exscan(len(diag[0]) - 1) or 0
            self.csr = merged_rows(diag, offdiag, first)

    def solved(self, rhs, sol, its):
        if self.on:
            a, c, v = self.csr
            np.savez(self.path(self.k), indptr=a, cols=c, vals=v, rhs=rhs)
            self.k += 1


def replay(tmp, t0, n_systems, repeat, configs=CONFIGS, reuse=10):
    from mpi4py import MPI
    from petsc4py import PETSc

    from sph_petsc.parallel.ppe import PPESolver

    comm = MPI.COMM_WORLD
    data = [dict(np.load(os.path.join(tmp, f"t{t0:g}_{k:03d}_r{comm.rank}.npz"))) for k in range(n_systems)]
    opts = PETSc.Options()
    ours = {"ksp_rtol", "ksp_max_it", "ksp_norm_type", "pc_type", "sub_pc_type"} | {k for c in configs.values() for k in c
                                                                                     if not k.startswith("_")} \
        | {H + "coarsen_type", H + "interp_type", H + "P_max"}

    def clear():
        for k in ours:
            if opts.hasName(k):
                opts.delValue(k)

    clear()
    tight = PPESolver(comm, 1e-14, 5000, {}, 0)
    for s in data:
        tight.assemble(s["indptr"], s["cols"], s["vals"])
        s["ref"] = tight.solve(s["rhs"])[0]
        diag = s["vals"][s["indptr"][:-1]]
        s["strong"] = diag >= 0.25 * np.median(diag)
    tight.destroy()
    results = {name: [] for name in configs}
    for _ in range(repeat):
        for name, cfg in configs.items():
            clear()
            cfg = dict(cfg)
            solver = PPESolver(comm, 1e-8, 500, cfg, cfg.pop("_reuse", reuse))
            its, err = [], 0.0
            comm.Barrier()
            t_start = time.perf_counter()
            for s in data:
                solver.assemble(s["indptr"], s["cols"], s["vals"])
                sol, it = solver.solve(s["rhs"])
                its.append(it)
                err = max(err, float(np.abs(sol - s["ref"])[s["strong"]].max(initial=0.0)))
            comm.Barrier()
            elapsed = time.perf_counter() - t_start
            results[name].append({"ms": 1e3 * elapsed / n_systems, "its": float(np.mean(its)),
                                  "setups": solver.setups, "err": comm.allreduce(err, op=MPI.MAX)})
            solver.destroy()
    clear()
    return results


def worker(args):
    from mpi4py import MPI

    out = {}
    configs = {"2d": CONFIGS, "3d": CONFIGS_3D, "reuse": CONFIGS_REUSE, "violent": CONFIGS_VIOLENT}[args.configs]
    for t0 in args.at:
        record(args.tmp, t0, args.systems, args.case, args.dt, args.record_set)
        out[f"{t0:g}"] = replay(args.tmp, t0, args.systems, args.repeat, configs, args.reuse)
    if MPI.COMM_WORLD.rank == 0:
        with open(os.path.join(args.tmp, "replay.json"), "w") as fh:
            json.dump(out, fh)


def main():
    ap = parser(__doc__)
    ap.add_argument("--ranks", type=int, default=2)
    ap.add_argument("--at", type=float, nargs="+", default=[2.0, 12.0])
    ap.add_argument("--systems", type=int, default=30)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--case", default="slosh", help="a case of cases/, by name")
    ap.add_argument("--dt", type=float, help="fixed step of the recording run (for cases with dt: auto)")
    ap.add_argument("--reuse", type=int, default=10, help="preconditioner reuse of the replay (steps)")
    ap.add_argument("--configs", choices=["2d", "3d", "reuse", "violent"], default="2d")
    ap.add_argument("--record-set", action="append", default=[], help="a --set of the recording run")
    ap.add_argument("--name", default="ppe_replay", help="result file name in --out")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--tmp", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        return worker(args)
    with tempfile.TemporaryDirectory() as tmp:
        run_worker("bench.ppe_replay", args.ranks, *sys.argv[1:], "--worker", "--tmp", tmp)   # the same command line
        with open(os.path.join(tmp, "replay.json")) as fh:
            res = json.load(fh)
    rows = [f"{args.case}.yaml PPE systems replayed on {args.ranks} ranks: {args.systems} consecutive steps from each "
            f"time{f' (fixed step {args.dt} s)' if args.dt else ''}, preconditioner reuse <= {args.reuse} steps, "
            f"rtol 1e-8, median of {args.repeat}", "", "    .venv/bin/python " + " ".join(["bench/ppe_replay.py"] + sys.argv[1:]),
            "", "| from t [s] | configuration | ms/system | CG its | PC set-ups | max error, strong rows [Pa] |",
            "|---|---|---|---|---|---|"]
    for t0, by_cfg in res.items():
        for name, reps in by_cfg.items():
            ms = float(np.median([r["ms"] for r in reps]))
            rows.append(f"| {t0} | {name} | {ms:.2f} | {reps[0]['its']:.1f} | {reps[0]['setups']} | "
                        f"{max(r['err'] for r in reps):.1e} |")
    write_results(args.out, args.name, "\n".join(rows), res)


if __name__ == "__main__":
    main()
