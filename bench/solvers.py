"""PPE solver study: preconditioners, preconditioner reuse and initial guesses, on 2 ranks.

    .venv/bin/python -m bench solvers [--ranks 2] [--steps 400] [--big-steps 15] [--out bench/results] [--smoke]

Runs ``cases/slosh.yaml`` (3162 particles) for ``--steps`` steps and a 2D standing wave at
dx = 1.25 mm (153 600 fluid particles, > 100 000 in all) for ``--big-steps`` steps with each
configuration below (the large case: BoomerAMG rebuilt and reused with its case file's
PETSc settings and with PMIS, GAMG and ICC), and reports the PPE iterations (mean), the PPE
set-up + solve time and
the assembly time per step (``ppe_solve`` and ``ppe_assembly`` phases, max over ranks), the
whole step, and the effect on the result: the largest pressure difference against the
first configuration at the end, relative to rho g h (every configuration solves to the same
``-ksp_rtol``, so it should stay near that tolerance).  Writes ``OUT/solvers.md``.

The slosh window is the first 400 steps, the calm start; whole 20 s runs with and without
reuse are compared in docs/performance.md.
"""

import os

import numpy as np

from bench.study import Column, Study, Variant, against_first
from sph_petsc.io.output import read_snapshot

# explicit settings (each replaces the case's solver.petsc_options; the slosh case's own is PMIS)
PETSC_AMG = ["solver.petsc_options={}"]
PMIS = "pc_hypre_boomeramg_coarsen_type: PMIS, pc_hypre_boomeramg_interp_type: ext+i, pc_hypre_boomeramg_P_max: 4"
PMIS_AMG = ["solver.petsc_options={" + PMIS + "}"]
PMIS_JACOBI = ["solver.petsc_options={" + PMIS + ", pc_hypre_boomeramg_relax_type_all: Jacobi, "
               "pc_hypre_boomeramg_relax_type_coarse: Gaussian-elimination}"]
CONFIGS = [
    ("CG + BoomerAMG as in the case file, rebuilt every step", ["solver.pc_reuse=0"]),
    ("CG + BoomerAMG as in the case file, reused <= 10 steps (default)", ["solver.pc_reuse=10"]),
    ("the same, previous p' as guess", ["solver.pc_reuse=10", "solver.initial_guess=previous"]),
    ("CG + BoomerAMG, PETSc's settings (Falgout, classical), every step", ["solver.pc_reuse=0"] + PETSC_AMG),
    ("CG + BoomerAMG, PETSc's settings, reused <= 10 steps", ["solver.pc_reuse=10"] + PETSC_AMG),
    ("CG + BoomerAMG, PMIS + ext+i + P_max 4, every step", ["solver.pc_reuse=0"] + PMIS_AMG),
    ("CG + BoomerAMG, PMIS + ext+i + P_max 4, reused <= 10 steps", ["solver.pc_reuse=10"] + PMIS_AMG),
    ("CG + BoomerAMG, PMIS + ext+i + Jacobi smoother, reused <= 10 steps", ["solver.pc_reuse=10"] + PMIS_JACOBI),
    ("CG + GAMG, every step", ["solver.pc_reuse=0", "solver.petsc_options={pc_type: gamg}"]),
    ("CG + GAMG, reused <= 10 steps", ["solver.pc_reuse=10", "solver.petsc_options={pc_type: gamg}"]),
    ("CG + block Jacobi / ICC(0), every step", ["solver.pc_reuse=0",
                                                "solver.petsc_options={pc_type: bjacobi, sub_pc_type: icc}"]),
    ("CG + block Jacobi / ICC(0), reused <= 10 steps", ["solver.pc_reuse=10",
                                                        "solver.petsc_options={pc_type: bjacobi, sub_pc_type: icc}"]),
]
# on the large case (the standing wave's case file uses PETSc's settings, so rows 3-4 repeat
# rows 0-1 there and are skipped): rebuilt / reused, PMIS, GAMG, ICC
BIG_CONFIGS = (0, 1, 5, 6, 8, 10)
CASES = {
    "slosh": ("slosh.yaml", lambda steps: [f"time.t_end={steps * 1e-3}", f"time.output_interval={steps * 1e-3}"]),
    "wave_153k": ("standing_wave.yaml", lambda steps: ["particles.spacing=0.00125", f"time.t_end={steps * 1e-3}",
                                                      f"time.output_interval={steps * 1e-3}"]),
}


def final_pressure(out, args=None):
    """The fluid and wall pressure of the last snapshot (kept for the table only)."""
    d = os.path.join(out, "snapshots")
    return {"_p": read_snapshot(os.path.join(d, sorted(f for f in os.listdir(d) if f.endswith(".h5"))[-1]))["pressure"]}


def variants(a):
    steps = {"slosh": 20 if a.smoke else a.steps, "wave_153k": a.big_steps}
    return [Variant(f"{name}: {label}", over(steps[name]) + extra, a.ranks, case=case, group=name,
                    cells={"case_name": name, "config": label})
            for name, (case, over) in CASES.items() if not a.smoke or name == "slosh"
            for k, (label, extra) in enumerate(CONFIGS[:2] if a.smoke else CONFIGS)
            if name != "wave_153k" or k in BIG_CONFIGS]


def per_step(phase, header):
    return Column(header, lambda s: 1e3 * s["phase_seconds"][phase] / max(s["steps"], 1), "{:.2f}")


def dp(r, ref):
    """max |p - p_ref| / rho g h against the first configuration's run, h = 0.3 m."""
    return float(np.abs(r["_p"] - ref["_p"]).max() / (1000 * 9.81 * 0.3)) if len(r["_p"]) == len(ref["_p"]) \
        else float("nan")


STUDY = Study(
    name="solvers", doc=__doc__, case=None, variants=variants, measure=final_pressure, lead=False, phases=False,
    title=lambda a, runs: "",
    options=[(("--ranks",), dict(type=int, default=2)), (("--steps",), dict(type=int, default=400)),
             (("--big-steps",), dict(type=int, default=15)),
             (("--smoke",), dict(action="store_true", help="20 slosh steps, 2 configurations, no big case (CI)"))],
    columns=[Column("case", lambda s: f"{s['_v']['case_name']} ({s['n_fluid'] + s['n_wall']} particles, "
                                      f"{s['steps']} steps)"),
             Column("configuration", lambda s: s["_v"]["config"] + ("" if s["status"] == "ok" else
                                                                     f" ({s['status'][:30]})")),
             Column("PPE its", lambda s: s["ppe_iterations_mean"], "{:.1f}"),
             per_step("ppe_solve", "PPE set-up+solve [ms/step]"), per_step("ppe_assembly", "assembly [ms/step]"),
             Column("step [ms]", lambda s: 1e3 * s["seconds_per_step"], "{:.1f}"),
             Column("PC set-ups", lambda s: s.get("ppe_setups")), against_first(dp, "max \\|Δp\\| / ρgh")])
main = STUDY.main

if __name__ == "__main__":
    main()
