"""The seed's sloshing case, whole, at its fixed step and with ``time.dt: auto``.

    .venv/bin/python -m bench headline [--ranks 2] [--repeat 1] [--t-end 20] [--rtols 1e-8]
    .venv/bin/python -m bench headline --rtols 1e-7 1e-8 1e-9     (ensembles)

``cases/slosh.yaml`` (3162 particles, 20 s) run through the CLI, one run at a time, without
snapshots: at the seed's Δt = 1e-3 s and with the adaptive step (``sph_petsc.physics.timestep``).
For each: the wall time of the time loop (``wall_seconds``: after start-up and the Numba
warm-up), ms per step, PPE iterations, preconditioner set-ups, and the largest rise at the
left and right walls over the whole run and over its second half ("late": from 10 s, the
steady forced response).  With ``--repeat N`` the median of N runs of each, interleaved.

``--rtols`` makes each step an ensemble whose members differ only in the PPE tolerance: a
perturbation far below the discretisation error, so the spread of the members measures how
far a single run's wall rise can be trusted; the footer gives each ensemble's mean and
spread (max - min).  Writes OUT/headline.md and .json.
"""

from sph_petsc.post.analysis import ensemble, wall_elevation, window_max

from bench.study import MS_PER_STEP, PPE_ITS, SETUPS, STEPS, WALL, Column, Study, Variant

DTS = ("1e-3", "auto")
RISES = ("rise_left", "rise_right", "rise_left_late", "rise_right_late")


def rises(run_dir, args):
    """The largest wall rises [m], over the run and from its middle on."""
    t, left, right = wall_elevation(run_dir)
    late = (min(10.0, args.t_end / 2), float("inf"))
    return {"rise_left": window_max(t, left, (0.0, late[1])), "rise_right": window_max(t, right, (0.0, late[1])),
            "rise_left_late": window_max(t, left, late), "rise_right_late": window_max(t, right, late)}


def label(dt, rtol, args):
    return dt if len(args.rtols) == 1 else f"{dt}, rtol {rtol}"


def footer(medians, args):
    lines = [f"auto / fixed wall time: "
             f"{medians[label('auto', args.rtols[0], args)]['wall_seconds'] / medians[label('1e-3', args.rtols[0], args)]['wall_seconds']:.2f}"]
    if len(args.rtols) > 1:
        lines += ["", "| dt | " + " | ".join(f"{k} [m]: mean ± spread/2" for k in RISES) + " |",
                  "|---|" + "---|" * len(RISES)]
        for dt in DTS:
            members = [medians[label(dt, r, args)] for r in args.rtols]
            stats = [ensemble([m[k] for m in members]) for k in RISES]
            lines.append(f"| {dt} | " + " | ".join(f"{e['mean']:.4f} ± {e['spread'] / 2:.4f}" for e in stats) + " |")
    return lines


STUDY = Study(
    name="headline", doc=__doc__, case="slosh.yaml",
    options=[(("--ranks",), dict(type=int, default=2)), (("--t-end",), dict(type=float, default=20.0)),
             (("--rtols",), dict(nargs="+", default=["1e-8"], help="PPE tolerances of the members"))],
    overrides=lambda a: [f"time.t_end={a.t_end}", "output.snapshots=false"],
    variants=lambda a: [Variant(label(dt, r, a), [f"time.dt={dt}", f"solver.rtol={r}"], a.ranks)
                        for dt in DTS for r in a.rtols],
    columns=[WALL, STEPS, MS_PER_STEP, PPE_ITS, SETUPS,
             Column("max rise L / R [cm]", lambda s: (100 * s["rise_left"], 100 * s["rise_right"]),
                    "{0[0]:.1f} / {0[1]:.1f}"),
             Column("late L / R [cm]", lambda s: (100 * s["rise_left_late"], 100 * s["rise_right_late"]),
                    "{0[0]:.1f} / {0[1]:.1f}")],
    measure=rises, footer=footer)
main = STUDY.main

if __name__ == "__main__":
    main()
