"""The seed's 20 s sloshing case, whole, at its fixed step and with ``time.dt: auto``.

    .venv/bin/python -m bench headline [--ranks 2] [--repeat 1] [--t-end 20] [--out bench/results]

``cases/slosh.yaml`` (3162 particles, 20 s) run through the CLI, one run at a time, without
snapshots: at the seed's Δt = 1e-3 s and with the adaptive step.  For each: the wall time of
the time loop (``wall_seconds``: after start-up and the Numba warm-up), ms per step, PPE
iterations, preconditioner set-ups, and the largest wall rise.  With ``--repeat N`` the
median of N runs of each, interleaved.  Writes OUT/headline.md and .json.
"""

from bench.study import MS_PER_STEP, PPE_ITS, SETUPS, STEPS, WALL, Column, Study, Variant

RISE = Column("max rise L / R [cm]", lambda s: (100 * s["max_wall_elevation_left"],
                                                100 * s["max_wall_elevation_right"]), "{0[0]:.1f} / {0[1]:.1f}")

STUDY = Study(
    name="headline", doc=__doc__, case="slosh.yaml",
    options=[(("--ranks",), dict(type=int, default=2)), (("--t-end",), dict(type=float, default=20.0))],
    overrides=lambda a: [f"time.t_end={a.t_end}", "output.snapshots=false"],
    variants=lambda a: [Variant(dt, [f"time.dt={dt}"], a.ranks) for dt in ("1e-3", "auto")],
    columns=[WALL, STEPS, MS_PER_STEP, PPE_ITS, SETUPS, RISE],
    footer=lambda m, a: [f"auto / fixed wall time: {m['auto']['wall_seconds'] / m['1e-3']['wall_seconds']:.2f}"])
main = STUDY.main

if __name__ == "__main__":
    main()
