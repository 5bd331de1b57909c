"""Ranks against threads: the same case as R ranks x T Numba threads, for R x T = cores.

    .venv/bin/python -m bench threads [--case slosh.yaml] [--t-end 2] [--repeat 3] [--set k=v ...]

Each layout runs the case through the CLI (``--threads T`` on ``R`` ranks), one run at a
time, interleaved over the repeats; the table gives the median time loop (``wall_seconds``)
and its phases in ms a step.  Only the Numba passes are threaded (:mod:`sph_petsc.core.threads`);
the PPE solve and the halo run one thread per rank.  Writes OUT/threads.md and .json.
"""

from bench.study import MS_PER_STEP, STEPS, WALL, Study, Variant, key

LAYOUTS = ((2, 1), (1, 2), (1, 1))   # (ranks, threads)

STUDY = Study(
    name="threads", doc=__doc__, case="slosh.yaml", repeats=3,
    options=[(("--t-end",), dict(type=float, default=2.0))],
    overrides=lambda a: [f"time.t_end={a.t_end}", "output.snapshots=false"],
    variants=lambda a: [Variant(f"{r} x {t}", (), r, ("--threads", str(t))) for r, t in LAYOUTS],
    columns=[WALL, STEPS, MS_PER_STEP, key("threads", "threads in summary")],
    footer=lambda m, a: [f"1 x 2 / 2 x 1 wall time: {m['1 x 2']['wall_seconds'] / m['2 x 1']['wall_seconds']:.2f}"])
main = STUDY.main

if __name__ == "__main__":
    main()
