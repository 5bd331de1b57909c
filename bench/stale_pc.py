"""Preconditioner reuse against rebuilding every step, on the 3D dam break, in one run.

    .venv/bin/python -m bench stale_pc [--t-end 0.6] [--ranks 2] [--reuse 10] [--out bench/results]

``cases/dam_break_3d.yaml`` (SPHERIC Test 2 at 4 cm, dt: auto) run with a kept
preconditioner (``solver.pc_reuse=--reuse``: a stale one gives up at the reuse rule's leash
and is rebuilt, ``sph_petsc/parallel/ppe.py``) and with a rebuild every step (``solver.pc_reuse=0``).
The violent phase (the surge hitting the obstacle and the far wall) is where a stale
BoomerAMG hierarchy stops converging.  Prints wall time, PPE iterations, set-ups, retries
and the iterations wasted in stale attempts, and writes ``OUT/stale_pc.md`` and ``.json``.
"""

from bench.study import PPE_ITS, SETUPS, STEPS, WALL, Study, Variant, key

STUDY = Study(
    name="stale_pc", doc=__doc__, case="dam_break_3d.yaml",
    options=[(("--ranks",), dict(type=int, default=2)), (("--t-end",), dict(type=float, default=0.6)),
             (("--reuse",), dict(type=int, default=10))],
    overrides=lambda a: [f"time.t_end={a.t_end}", "output.snapshots=false"],
    variants=lambda a: [Variant(f"pc_reuse {r}", [f"solver.pc_reuse={r}"], a.ranks) for r in (a.reuse, 0)],
    columns=[key("t_final", "t reached [s]", "{:.3f}"), STEPS, WALL, PPE_ITS, key("ppe_iterations_max", "max"),
             SETUPS, key("ppe_retries", "retries"), key("ppe_wasted_iterations", "wasted its")],
    footer=lambda m, a: [f"wall time with reuse / without: "
                         f"{m[f'pc_reuse {a.reuse}']['wall_seconds'] / m['pc_reuse 0']['wall_seconds']:.2f}"])
main = STUDY.main

if __name__ == "__main__":
    main()
