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

import argparse
import os
import tempfile

import numpy as np

from sph_petsc.run.runner import run_case

from bench.common import ROOT, write_results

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


def final_pressure(out):
    from sph_petsc.io.output import read_snapshot

    d = os.path.join(out, "snapshots")
    last = sorted(f for f in os.listdir(d) if f.endswith(".h5"))[-1]
    return read_snapshot(os.path.join(d, last))["pressure"]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ranks", type=int, default=2)
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--big-steps", type=int, default=15)
    ap.add_argument("--out", default=os.path.join(ROOT, "bench", "results"))
    ap.add_argument("--smoke", action="store_true", help="20 slosh steps, 2 configurations, no big case (CI)")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    configs = CONFIGS[:2] if args.smoke else CONFIGS
    cases = {"slosh": CASES["slosh"]} if args.smoke else CASES
    steps = {"slosh": 20 if args.smoke else args.steps, "wave_153k": args.big_steps}
    rows = ["| case | configuration | PPE its | PPE set-up+solve [ms/step] | assembly [ms/step] | step [ms] | "
            "PC set-ups | max \\|Δp\\| / ρgh |", "|---|---|---|---|---|---|---|---|"]
    raw = []
    with tempfile.TemporaryDirectory() as tmp:
        for cname, (case, over) in cases.items():
            ref = None
            for k, (label, extra) in enumerate(configs):
                if cname == "wave_153k" and k not in BIG_CONFIGS:
                    continue
                out = os.path.join(tmp, f"{cname}_{k}")
                s = run_case(case, out, over(steps[cname]) + extra, args.ranks)
                n = max(s["steps"], 1)
                ph = s["phase_seconds"]
                dp = float("nan")
                if s["status"] == "ok":
                    p = final_pressure(out)
                    if ref is None:
                        ref = p
                    dp = float(np.abs(p - ref).max() / (1000 * 9.81 * 0.3)) if len(p) == len(ref) else float("nan")
                rec = {"case": cname, "config": label, "its": s["ppe_iterations_mean"],
                       "solve_ms": 1e3 * ph["ppe_solve"] / n, "assembly_ms": 1e3 * ph["ppe_assembly"] / n,
                       "step_ms": 1e3 * s["seconds_per_step"], "setups": s.get("ppe_setups"), "dp": dp,
                       "status": s["status"], "particles": s["n_fluid"] + s["n_wall"], "steps": s["steps"]}
                raw.append(rec)
                print(rec, flush=True)
                status = "" if s["status"] == "ok" else f" ({s['status'][:30]})"
                rows.append(f"| {cname} ({rec['particles']} particles, {rec['steps']} steps) | {label}{status} | "
                            f"{rec['its']:.1f} | {rec['solve_ms']:.2f} | {rec['assembly_ms']:.2f} | "
                            f"{rec['step_ms']:.1f} | {rec['setups']} | {dp:.1e} |")
    write_results(args.out, "solvers", "\n".join(rows), raw)


if __name__ == "__main__":
    main()
