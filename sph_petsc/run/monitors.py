"""What the time loop does besides stepping: outputs, checkpoints and the progress line,
as monitors that :meth:`sph_petsc.run.simulation.Simulation.run` calls around the steps.

A monitor has four hooks, each collective where it writes:

* ``start(sim, rs)``: before the first step of this segment;
* ``step(sim, rs, stats)``: after every step (``stats``: :class:`sph_petsc.physics.scheme.StepStats`);
* ``state()``: what it adds to a checkpoint's ``state`` to continue from it;
* ``close(sim, rs)``: at the end of the segment, also after a collective error.

``Outputs`` (wall elevation, probes, snapshots), ``Sensors`` (wall pressure sensors, every
step), ``Checkpoints`` and ``Progress``.

A monitor keeps what it needs from a checkpoint itself (``Outputs`` its clock, snapshot
list and CSV lengths), and the time loop's own counters live in
:class:`sph_petsc.core.runstate.RunState`.
"""

from __future__ import annotations

import logging
import math
import os
import time

import numpy as np

from ..io.output import ElevationCSV, SnapshotWriter, TimeSeriesCSV
from ..physics.timestep import OutputClock

log = logging.getLogger("sph_petsc")


class Monitor:
    def start(self, sim, rs):
        pass

    def step(self, sim, rs, stats):
        pass

    def state(self):
        return {}

    def close(self, sim, rs):
        pass


class Outputs(Monitor):
    """The wall-elevation CSV (and with it a moving tank's pose, ``motion.csv``), the probes
    CSV and the snapshots, each on its interval of the output clock (:class:`sph_petsc.physics.timestep.OutputClock`; probes at interval 0 every
    step).  A resumed run cuts the CSVs back to their length at the checkpoint and
    continues the snapshot series."""

    def __init__(self, sim, st=None):
        case, comm = sim.case, sim.comm
        self.case = case
        self.clock = OutputClock({"snapshot": case.time.output_interval if case.output.snapshots else 0.0,
                                  "elevation": case.output.elevation_interval,
                                  "probes": case.probes.interval if sim.gauges else 0.0}, case.time.t_end)
        self.snap_index = 0
        if st:
            self.clock.count.update(st["clock"])
            self.snap_index = st["snap_index"]
        motion = sim.scheme.motion
        self.motion = motion if motion.moves else None
        self.snaps = SnapshotWriter(comm, sim.out_dir, case, resume=(st["snapshots"], st["snap_index"])
                                    if st else None, lab=self.motion.lab_positions if self.motion else None) \
            if "snapshot" in self.clock.intervals else None
        offsets = st["csv_bytes"] if st else {}
        self.elev = ElevationCSV(comm, sim.out_dir, resume_at=offsets.get("elevation"))
        self.pose = TimeSeriesCSV(comm, os.path.join(sim.out_dir, "motion.csv"), self.motion.columns,
                                  resume_at=offsets.get("motion")) if self.motion else None
        self.probes = TimeSeriesCSV(comm, os.path.join(sim.out_dir, "probes.csv"), sim.gauges.columns,
                                    resume_at=offsets.get("probes")) if sim.gauges else None
        self.fresh = st is None

    def start(self, sim, rs):
        if self.fresh:
            self.write(sim, rs, ("elevation", "probes", "snapshot"))

    def step(self, sim, rs, stats):
        names = self.clock.due(rs.t, 1e-9 * rs.dts[-1])
        if self.probes and self.case.probes.interval == 0:   # every step
            names.append("probes")
        if names:
            self.write(sim, rs, names)

    def write(self, sim, rs, names):
        with sim.phases("output"):
            if "elevation" in names:
                e = sim.elevation.measure(sim.comm, sim.parts)
                rs.max_elev = [float(v) for v in np.fmax(rs.max_elev, e)]   # a dry gauge (nan) keeps the maximum
                self.elev.add(rs.t, *e)
                if self.pose:
                    self.pose.add(rs.t, *self.motion.pose(rs.t))
            if self.probes and "probes" in names:
                self.probes.add(rs.t, *sim.gauges.measure(sim.comm, sim.parts))
            if self.snaps and "snapshot" in names:
                self.snap_index = self.snapshot(sim, rs)

    def snapshot(self, sim, rs):
        """A snapshot now (also of a state that failed, for inspection); the next index."""
        self.snaps.write(self.snap_index, rs.step, rs.t, sim.parts)
        return self.snap_index + 1

    def state(self):
        # the CSVs' lengths after a flush: a resume cuts them back to these
        return {"clock": dict(self.clock.count), "snap_index": self.snap_index,
                "snapshots": self.snaps.files if self.snaps else [],
                "csv_bytes": {"elevation": self.elev.tell(), "probes": self.probes.tell() if self.probes else 0,
                              "motion": self.pose.tell() if self.pose else 0}}

    def close(self, sim, rs):
        self.elev.close()
        if self.probes:
            self.probes.close()
        if self.pose:
            self.pose.close()


class Sensors(Monitor):
    """The wall pressure sensors (:class:`sph_petsc.sph.probes.WallSensors`) after every step,
    in ``sensors.csv`` (time, p_<name>...); the body force is that of the step's end."""

    def __init__(self, sim, st=None):
        self.csv = TimeSeriesCSV(sim.comm, os.path.join(sim.out_dir, "sensors.csv"), sim.sensors.names,
                                 resume_at=(st or {}).get("sensors_csv_bytes"))
        self.fresh = st is None

    def start(self, sim, rs):
        if self.fresh:
            self.write(sim, rs)

    def step(self, sim, rs, stats):
        self.write(sim, rs)

    def write(self, sim, rs):
        with sim.phases("output"):
            n = sim.parts.n_owned
            force = sim.scheme.body_force(rs.t, sim.parts.x[:n], sim.parts.u[:n])
            self.csv.add(rs.t, *sim.sensors.measure(sim.comm, sim.parts, force))

    def state(self):
        return {"sensors_csv_bytes": self.csv.tell()}

    def close(self, sim, rs):
        self.csv.close()


class Checkpoints(Monitor):
    """A checkpoint every ``output.checkpoint_interval`` of simulated time (0: none on the
    way), and one at the end of the segment (:meth:`Simulation.save_checkpoint`)."""

    def __init__(self, sim, st=None, t=0.0):
        self.interval = dt = sim.case.output.checkpoint_interval
        if st is None:
            self.next = dt
        elif dt == st["case"]["output"]["checkpoint_interval"]:
            self.next = st["next_checkpoint"]
        else:   # the resumed case changed the interval: the next multiple of the new one
            self.next = (math.floor(t / dt + 1e-9) + 1) * dt if dt > 0 else 0.0

    def step(self, sim, rs, stats):
        if self.interval > 0 and rs.t >= self.next - 1e-9 * rs.dts[-1]:
            self.next = (math.floor(rs.t / self.interval + 1e-9) + 1) * self.interval
            sim.save_checkpoint(rs)

    def state(self):
        return {"next_checkpoint": self.next}


class Progress(Monitor):
    """A progress line every ``output.progress_interval`` seconds of wall time."""

    def __init__(self, sim):
        self.every = sim.case.output.progress_interval
        self.t_end = sim.case.time.t_end

    def start(self, sim, rs):
        self.first_step, self.first_t = rs.step, rs.t
        self.t0 = rs.t_loop
        self.next = self.t0 + self.every

    def step(self, sim, rs, stats):
        now = time.perf_counter()
        if now < self.next:
            return
        rate = (now - self.t0) / (rs.t - self.first_t)
        log.info("t = %7.3f s  step %6d  dt %.3g s (%s)  PPE its %3d  %.2f ms/step  ETA %5.0f s",
                 rs.t, rs.step, rs.dts[-1], rs.limit, stats.iterations,
                 1e3 * (now - self.t0) / (rs.step - self.first_step), rate * (self.t_end - rs.t))
        self.next = now + self.every
