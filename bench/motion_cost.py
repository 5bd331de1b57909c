"""The cost of the rotation terms: the seed's case with and without a rotating tank.

    .venv/bin/python -m bench motion_cost [--repeat 3] [--t-end 2] [--ranks 2]

``cases/slosh.yaml`` as shipped (harmonic surge: one body force for every particle) against
the same surge plus a pitch of 1e-6 degree, which makes the tank frame rotate: the body
force becomes one per particle with the Euler, Coriolis and centrifugal terms
(:func:`sph_petsc.physics.motion.TankMotion.force`), while the flow stays the same to round-off,
so that the two runs do the same work otherwise.  Median of ``--repeat`` interleaved runs;
the ratio of the ms per step is the cost.  Writes OUT/motion_cost.md and .json.
"""

from bench.study import MS_PER_STEP, PPE_ITS, STEPS, WALL, Study, Variant

STUDY = Study(
    name="motion_cost", doc=__doc__, case="slosh.yaml", repeats=3,
    options=[(("--ranks",), dict(type=int, default=2)), (("--t-end",), dict(type=float, default=2.0))],
    overrides=lambda a: [f"time.t_end={a.t_end}", "output.snapshots=false"],
    variants=lambda a: [Variant("surge (uniform body force)", [], a.ranks),
                        Variant("surge + pitch 1e-6 deg (rotating frame)",
                                ["motion.pitch={amplitude: 1.0e-6, period: 1.1363}"], a.ranks)],
    columns=[STEPS, WALL, MS_PER_STEP, PPE_ITS])
main = STUDY.main

if __name__ == "__main__":
    main()
