"""The time loop's running state, declared once: what a checkpoint keeps of it, what a
resume reads back, and what ``summary.json`` reports.

Each field of :class:`RunState` says in its metadata whether it is ``saved`` (written to
the checkpoint's ``state`` under its own name and read back by :meth:`RunState.restore`)
and under which ``summary`` key it is reported.  A new counter of the time loop is one
field here: the checkpoint, the resume and the summary follow from it.  The per-step
series (CG iterations and Δt) are datasets of the checkpoint file (sph_petsc.io.checkpoint).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, fields

import numpy as np


def _kept(summary=None, default=0, factory=None):
    """A field saved in the checkpoint (and reported as ``summary`` if given)."""
    meta = {"saved": True, "summary": summary}
    if factory is not None:
        return field(default_factory=factory, metadata=meta)
    return field(default=default, metadata=meta)


@dataclass
class RunState:
    """The values the time loop carries from step to step (one copy, the same on every rank)."""

    step: int = field(default=0, metadata={"summary": "steps"})   # in the checkpoint's attrs
    t: float = field(default=0.0, metadata={"summary": "t_final"})
    speed: float = _kept(default=0.0)             # max |u| after the last step (the next dt's CFL)
    limit: str = _kept(default="fixed")           # what limited the last dt (timestep.stable_dt)
    max_speed: float = _kept("max_speed", 0.0)
    cfl_warned: bool = _kept(default=False)
    wall_seconds: float = _kept(default=0.0)      # the time loop's wall time up to the last checkpoint
    segments: int = _kept("segments", 1)          # 1 + the resumes
    n_fluid: int = _kept("n_fluid", 0)
    n_wall: int = _kept("n_wall", 0)
    n_spilled: int = _kept("n_spilled", 0)        # fluid thrown over the rim (Simulation._spill)
    iterations: list = field(default_factory=list)   # per step: CG iterations (checkpoint dataset)
    dts: list = field(default_factory=list)          # per step: dt (checkpoint dataset)
    # not saved: this segment's start and the last checkpoint's step
    t_loop: float = field(default_factory=time.perf_counter)
    last_checkpoint_step: int = -1
    signal_step: int = 0            # the step a stop signal was seen after, while the run steps on to its checkpoint
    signal_exact: bool = True       # the signal's checkpoint is on the preconditioner's schedule (Simulation._stop_here)

    def saved(self):
        """The saved fields, for the checkpoint's ``state`` (JSON)."""
        out = {f.name: getattr(self, f.name) for f in fields(self) if f.metadata.get("saved")}
        out["wall_seconds"] = self.elapsed()
        return out

    @classmethod
    def restore(cls, ck):
        """The state at a checkpoint (a :class:`~sph_petsc.io.checkpoint.Checkpoint`): the
        saved fields, the step, time and series, and one more segment."""
        st = ck.state
        rs = cls(**{f.name: st[f.name] for f in fields(cls) if f.metadata.get("saved")})
        rs.step, rs.t = ck.step, ck.time
        rs.iterations, rs.dts = list(ck.iterations), list(ck.dt)
        rs.segments += 1
        rs.last_checkpoint_step = ck.step
        return rs

    def advance(self, dt, t_next, iterations):
        """One step done: its time (``t_next``), dt and CG iterations."""
        self.step += 1
        self.t = t_next
        self.dts.append(dt)
        self.iterations.append(iterations)

    def elapsed(self):
        """The time loop's wall time over every segment so far."""
        return self.wall_seconds + time.perf_counter() - self.t_loop

    def summary(self):
        """The summary keys this state reports."""
        out = {f.metadata["summary"]: getattr(self, f.name) for f in fields(self) if f.metadata.get("summary")}
        its = np.array(self.iterations) if self.iterations else np.zeros(1)
        dts = np.array(self.dts) if self.dts else np.zeros(1)
        wall = self.elapsed()
        out.update({
            "wall_seconds": wall, "seconds_per_step": wall / max(self.step, 1),
            "dt_min": float(dts.min()), "dt_mean": float(dts.mean()), "dt_max": float(dts.max()),
            "ppe_iterations_mean": float(its.mean()), "ppe_iterations_max": int(its.max()),
        })
        return out
