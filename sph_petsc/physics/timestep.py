"""Time-step size and output times.

Adaptive step (``time.dt: auto``)
    The step is the smallest of three stability limits of explicit particle methods,

        dt_u  = C h / max_i |u_i|           advective (CFL) limit,
        dt_f  = C sqrt(h / |f|)             body-force limit,
        dt_nu = 0.125 h^2 / nu              viscous limit,

    with C = ``time.cfl`` (default 0.25) and h the smoothing length.  The advective and
    body-force forms with C = 0.25 are Monaghan's (1992, Annu. Rev. Astron. Astrophys.
    30:543, section 10) and those of DualSPHysics-ISPH (Chow et al. 2018); the viscous one
    with 0.125 is Morris, Fox & Zhu (1997, J. Comput. Phys. 136:214, eq. 24).  In an
    incompressible scheme there is no sound speed, so the advective limit is the one that
    binds in a violent flow: it keeps a particle from crossing more than C h in one step,
    which is what the neighbour lists, the wall layers and the contact guards assume.
    ``|u|`` is the largest fluid speed after the previous step, ``|f|`` the body force at
    the start of the step (gravity plus the tank's inertial force).

The time stepper (:class:`TimeStepper`) owns every limit and the landing: it takes the
fluid's speed after a step, finds the body force from the tank's motion, and fits the step
to the output schedule, whose streams the monitors declare (``Monitor.schedule``).

Output times
    Snapshots, probes and wall gauges are written at whole multiples of their intervals.
    With an adaptive step the step before an output time is shortened so that the run lands
    on it exactly: the gap to the next output time is split into ``ceil(gap / dt)`` equal
    steps, so no step is longer than the limit and none is a sliver.  A fixed step keeps the
    case's dt, and an output is written at the first step that reaches its time.
"""

from __future__ import annotations

import math

import numpy as np

from ..core.particles import FLUID

VISCOUS_COEFF = 0.125


def stable_dt(cfl, h, u_max, f_max, nu):
    """The adaptive step and the name of the limit that binds (see the module docstring)."""
    limits = {
        "advective": cfl * h / u_max if u_max > 0 else math.inf,
        "body force": cfl * math.sqrt(h / f_max) if f_max > 0 else math.inf,
        "viscous": VISCOUS_COEFF * h * h / nu if nu > 0 else math.inf,
    }
    name = min(limits, key=limits.get)
    return limits[name], name


class OutputClock:
    """The next output time of each named stream (interval > 0), and the steps that land on them."""

    def __init__(self, intervals, t_end):
        self.t_end = t_end
        self.intervals, self.count = {}, {}
        self.add(intervals)

    def add(self, intervals):
        """More streams {name: interval}; an interval of 0 is no stream."""
        for k, v in intervals.items():
            if v > 0:
                self.intervals[k] = v
                self.count[k] = 1   # the next output is count * interval

    def next_time(self):
        times = [self.count[k] * v for k, v in self.intervals.items()]
        return min([self.t_end] + times)

    def fit(self, t, dt_limit):
        """The step from t that lands on the next output time in equal steps <= dt_limit,
        and whether this step reaches it."""
        t_next = self.next_time()
        gap = t_next - t
        n = max(1, math.ceil(gap / dt_limit * (1.0 - 1e-12)))
        return gap / n, n == 1, t_next

    def due(self, t, tol):
        """Names of the streams whose next output time is reached at t (within tol); advances them."""
        names = []
        for k, v in self.intervals.items():
            if t >= self.count[k] * v - tol:
                names.append(k)
                while self.count[k] * v <= t + tol:
                    self.count[k] += 1
        return names


class TimeStepper:
    """Every limit of the step and the landing on the output schedule (module docstring).

    ``motion``: the tank's :class:`~sph_petsc.physics.motion.TankMotion` (the body force);
    ``comm``: the ranks, over which the body force's maximum is reduced.  The output
    streams are added with :meth:`schedule` before the first step."""

    def __init__(self, case, motion, comm):
        self.time = case.time
        self.h = case.particles.h
        self.nu = case.fluid.viscosity if case.physics.viscosity else 0.0
        self.motion, self.comm = motion, comm
        self.clock = OutputClock({}, case.time.t_end)

    def schedule(self, intervals):
        """Output streams {name: interval [s]} that the steps land on (0: none)."""
        self.clock.add(intervals)

    def body_force_magnitude(self, t, parts):
        """The largest |f| over the fluid at t (collective): the body-force limit's."""
        motion = self.motion
        if not motion.rotates:
            return float(np.linalg.norm(motion.uniform_force(t)))
        from mpi4py import MPI

        n = parts.n_owned
        fluid = parts.kind[:n] == FLUID
        f = motion.force(t, parts.x[:n][fluid], parts.u[:n][fluid])
        return self.comm.allreduce(float(np.sqrt((f ** 2).sum(axis=1).max())) if len(f) else 0.0, op=MPI.MAX)

    def next(self, step, t, speed, parts):
        """(dt, the time after it, the limit that binds or None for a fixed step) of the
        step after ``step`` from ``t``, with ``speed`` the fluid's largest after the last."""
        tc = self.time
        if not tc.adaptive:
            return tc.dt, (step + 1) * tc.dt, None
        dt_limit, limit = stable_dt(tc.cfl, self.h, speed, self.body_force_magnitude(t, parts), self.nu)
        dt, lands, t_next = self.clock.fit(t, dt_limit)
        return dt, (t_next if lands else t + dt), limit

    def due(self, t, dt):
        """The output streams due at ``t`` after a step of ``dt``; advances them."""
        return self.clock.due(t, 1e-9 * dt)

    # -- the state interface (sph_petsc.core.state) ------------------------------------
    def state(self):
        return {"clock": dict(self.clock.count)}

    def restore(self, state, same_ranks):
        self.clock.count.update(state["clock"])

    def summary(self):
        return {}
