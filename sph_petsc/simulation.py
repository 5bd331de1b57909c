"""Wires a case to the pieces (particles, slabs, scheme, PPE, output) and runs the time loop."""

from __future__ import annotations

import logging
import math
import os
import resource
import signal
import time

import numpy as np
from mpi4py import MPI

from . import checkpoint, geometry
from . import threads as thread_kernels
from .checkpoint import Checkpoint
from .decomposition import MigrationError, SlabDecomposition
from .kernels import SUPPORT
from .particles import FLUID
from .output import ElevationCSV, SnapshotWriter, TimeSeriesCSV, write_summary
from .particles import Particles
from .ppe import PPESolver, SolverError
from .probes import Gauges, WallElevation
from .scheme import SMACScheme
from .timestep import OutputClock, stable_dt
from .timing import PHASES, Phases

log = logging.getLogger("sph_petsc")


class BlowUpError(RuntimeError):
    """The solution stopped being finite."""


COLLECTIVE_ERRORS = (SolverError, MigrationError, BlowUpError)  # raised on all ranks together


def resident_bytes():
    """This process's resident set size now (Linux /proc; 0 elsewhere)."""
    try:
        with open("/proc/self/statm") as fh:
            return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        return 0


def peak_resident_bytes():
    """This process's peak resident set size so far (ru_maxrss is in KiB on Linux)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def initial_particles(case, x_lo, x_hi):
    """This rank's share of the initial state: lattice, velocity, hydrostatic pressure."""
    x, kind, pid = geometry.generate(case, x_lo, x_hi)
    u = geometry.initial_velocity(case, x)
    u[kind != FLUID] = 0.0
    fl = case.fluid
    depth = geometry.fill_extent(case)[-1]   # the depth the lattice holds (geometry.py)
    p = np.maximum(fl.density * fl.gravity * (depth - x[:, -1]), 0.0)
    return Particles(x, u, p, kind, pid)


WALL_WORK = 0.25


def particle_work(parts):
    """The slabs balance this work per owned particle: 1 for fluid, ``WALL_WORK`` for a wall.

    A fluid particle takes part in every stage of a step.  A wall particle takes part in
    the neighbour search and the geometry sums with about half a fluid particle's pairs (its
    support is half outside the tank), and in the PPE only when it has a fluid neighbour,
    with a row that couples to fluid only (about half the entries).  With the phase shares
    of the 3D dam break at 4 cm (docs/spheric-test2.md: neighbours 13 %, operators 28 %, of
    which about a third the geometry sums; PPE assembly and solve 53 %) and one wall
    particle in three wet: 0.5 x (0.13 + 0.09) + 0.5 x 0.53 / 3 = 0.2, rounded up to 0.25.
    Balancing counts would give the rank holding a water column far more work than one
    holding dry walls (docs/performance.md).
    """
    n = parts.n_owned
    return np.where(parts.kind[:n] == FLUID, 1.0, WALL_WORK)


class Simulation:
    """A run of a case: ``Simulation(case, comm, out_dir).run()`` returns the summary.

    ``resume``: a :class:`~sph_petsc.checkpoint.Checkpoint` (or its path) to continue
    from instead of the initial state; ``stop``: a :class:`StopSignals` whose signal ends
    the run at a step boundary with a checkpoint (sph_petsc.stop).
    """

    def __init__(self, case, comm, out_dir, quiet=False, resume=None, stop=None, petsc_args=(), threads=1):
        self.case, self.comm, self.out_dir, self.quiet = case, comm, out_dir, quiet
        self.threads = threads
        thread_kernels.use(threads)   # the kernels' threads; results do not depend on them (sph_petsc.threads)
        self.petsc_args = list(petsc_args)   # the command line's PETSc options, kept for a resume
        self.rank, self.size = comm.Get_rank(), comm.Get_size()
        self.t_created = time.perf_counter()
        self.rss_start = resident_bytes()   # interpreter, NumPy, PETSc, Numba: before any particle
        self.resume = Checkpoint(resume) if isinstance(resume, str) else resume
        self.stop = stop
        if self.rank == 0:
            os.makedirs(out_dir, exist_ok=True)
        comm.Barrier()
        dx, n_layers = case.particles.spacing, case.particles.layers
        x_lo, x_hi = -n_layers * dx, case.tank.size[0] + n_layers * dx
        # skin of one spacing: a particle at 1 m/s crosses it in 10 steps of 1 ms (decomposition)
        self.decomp = SlabDecomposition(comm, case.dim, SUPPORT * case.particles.h, x_lo, x_hi, skin=dx,
                                        weight=particle_work)
        self.phases = Phases()
        if self.resume is None:
            a, b = self.decomp.slab
            parts = self.decomp.maybe_rebalance(initial_particles(case, a, b), dx / 4, force=True)
            own = parts.kind[:parts.n_owned]
            self.n_fluid = comm.allreduce(int((own == FLUID).sum()), op=MPI.SUM)
            self.n_wall = comm.allreduce(int((own != FLUID).sum()), op=MPI.SUM)
            self.n_spilled = 0
            n_all = self.n_fluid + self.n_wall
        else:
            n_all = self.resume.state["n_fluid"] + self.resume.state["n_wall"]
        s = case.solver   # the solver's defaults depend on the dimension and the size (ppe.boomeramg_defaults)
        self.ppe = PPESolver(comm, s.rtol, s.max_it, s.petsc_options, s.reuse(case.dim), case.dim, n_all)
        self.scheme = SMACScheme(case, self.decomp, self.ppe, self.phases)
        self.parts = parts if self.resume is None else self._restore(self.resume)
        self.max_rank_owned = comm.allreduce(self.parts.n_owned, op=MPI.MAX)   # no rank holds the whole case
        self.elevation = WallElevation(case)
        self.gauges = Gauges(case) if case.probes.gauges or case.probes.pressure else None
        # the tank's inner box; open at the top, where 10 tank heights count as leaving it
        size = np.array(case.tank.size, dtype=float)
        self.box_lo = np.zeros(case.dim)
        self.box_hi = size.copy()
        self.box_hi[-1] = 10 * size[-1]
        self.speed_limit = 20.0 * math.sqrt(max(case.fluid.gravity, 1e-12) * size[-1])

    def _per_rank(self, values):
        """This rank's entry of a per-rank list of counters saved on the same rank count;
        on another count rank 0 takes the sums and the others start from zero."""
        if len(values) == self.size:
            return dict(values[self.rank])
        return {k: sum(v[k] for v in values) if self.rank == 0 else 0 for k in values[0]}

    def _restore(self, ck):
        """This rank's particles and every counter from a checkpoint (checkpoint.py)."""
        st = ck.state
        self.n_fluid, self.n_wall, self.n_spilled = st["n_fluid"], st["n_wall"], st["n_spilled"]
        same = ck.ranks == self.size
        if same:   # the same rows in the same order, and the same slabs: bit for bit
            parts = Particles(*ck.particles(self.rank))
            self.decomp.set_bounds(st["bounds"])
        else:      # another rank count: redistribute, and balance from scratch
            fields = ck.particles(None)
            mine = np.nonzero(self.decomp.owner(fields[0][:, 0]) == self.rank)[0]
            parts = self.decomp.maybe_rebalance(Particles(*(f[mine] for f in fields)),
                                                self.case.particles.spacing / 4, force=True)
        self.decomp.n_rebalance += st["rebalances"]
        self.decomp.n_migrations += st["migrations"]
        self.scheme.guard_counts = self._per_rank(st["guard_counts"])
        phases = st["phase_seconds"]
        self.phases.seconds = dict(phases[self.rank]) if same else \
            {k: max(v[k] for v in phases) for k in phases[0]}
        self.ppe.restore(st["ppe"], same)
        return parts

    def _check(self, local_speed):
        """After a step, in one collective: remove the fluid that left the tank over its rim
        (:meth:`_spill`), and find the global max speed, whether any fluid particle is
        outside the tank, and the stop signal of any rank."""
        spilled = self._spill()
        n = self.parts.n_owned
        fluid = self.parts.kind[:n] == FLUID
        x = self.parts.x[:n][fluid]
        bad = np.any(~np.isfinite(x), axis=1) | np.any(x < self.box_lo, axis=1) | np.any(x > self.box_hi, axis=1)
        out = bool(bad.any())
        if out:   # name the particle: where it is and how fast it goes (rank-aware log)
            u = self.parts.u[:n][fluid]
            k = int(np.argmax(bad))
            log.error("fluid particle outside the tank at x = %s, u = %s m/s", np.round(x[k], 4).tolist(),
                      np.round(u[k], 3).tolist())
        signum = self.stop.signum if self.stop else 0
        mine = np.array([local_speed if math.isfinite(local_speed) else np.inf, float(out), float(signum),
                         float(spilled)])
        every = np.empty((self.size, 4))
        self.comm.Allgather(mine, every)
        self.n_spilled += int(every[:, 3].sum())
        top = every[:, :3].max(axis=0)
        return top[0], bool(top[1]), int(top[2])

    def _spill(self):
        """Remove this rank's fluid that has left the open tank over its rim (above the rim
        and outside the tank's footprint): water thrown out of an open tank is physics, and
        it never comes back into the computational domain.  Returns how many (the caller
        sums them over the ranks into ``n_spilled``)."""
        n = self.parts.n_owned
        x = self.parts.x[:n]
        size = self.box_hi[:-1]
        over = (self.parts.kind[:n] == FLUID) & (x[:, -1] >= self.case.tank.size[-1]) & \
            np.any((x[:, :-1] < 0.0) | (x[:, :-1] > size), axis=1)
        if over.any():
            self.parts = self.parts.select(np.nonzero(~over)[0])
        return int(over.sum())

    def _global_fluid(self):
        return self.comm.allreduce(int((self.parts.kind[:self.parts.n_owned] == FLUID).sum()), op=MPI.SUM)

    def body_force_magnitude(self, t):
        return float(np.linalg.norm(self.scheme.body_force(t)))

    def _save_checkpoint(self, rs, outputs):
        """Write a checkpoint of the state at the end of step ``rs.step`` (collective)."""
        elev, probes, snaps = outputs
        with self.phases("output"):
            comm = self.comm
            state = {
                "case": self.case.to_dict(), "petsc_args": self.petsc_args, "n_fluid": self.n_fluid, "n_wall": self.n_wall,
                "n_spilled": self.n_spilled, "bounds": self.decomp.bounds.tolist(),
                "rebalances": self.decomp.n_rebalance, "migrations": self.decomp.n_migrations,
                "guard_counts": comm.allgather(dict(self.scheme.guard_counts)),
                "phase_seconds": comm.allgather(dict(self.phases.seconds)),
                "ppe": self.ppe.state(),
                "clock": dict(rs.clock.count), "speed": rs.speed, "limit": rs.limit,
                "snap_index": rs.snap_index, "snapshots": snaps.files if snaps else [],
                # the CSVs' lengths after a flush: a resume cuts them back to these
                "csv_bytes": {"elevation": elev.tell(), "probes": probes.tell() if probes else 0},
                "max_speed": rs.max_speed, "max_elev": [float(v) for v in rs.max_elev],
                "cfl_warned": rs.cfl_warned, "next_checkpoint": rs.next_checkpoint,
                "wall_seconds": rs.wall_before + time.perf_counter() - rs.t_loop,
                "segments": rs.segments,
            }
            path = checkpoint.write(comm, self.out_dir, rs.step, rs.t, self.parts,
                                    {"iterations": rs.iterations, "dt": rs.dts}, state)
            # the preconditioner is not in the file: rebuild it at the next step, as a resumed run will
            self.ppe.rebuild_next()
        rs.last_checkpoint_step = rs.step
        return path

    def run(self):
        case, comm = self.case, self.comm
        tc, t_end = case.time, case.time.t_end
        h = case.particles.h
        nu = case.fluid.viscosity if case.physics.viscosity else 0.0
        ck = self.resume
        st = ck.state if ck else None
        clock = OutputClock({"snapshot": tc.output_interval if case.output.snapshots else 0.0,
                             "elevation": case.output.elevation_interval,
                             "probes": case.probes.interval if self.gauges else 0.0}, t_end)
        snaps = SnapshotWriter(comm, self.out_dir, case, resume=(st["snapshots"], st["snap_index"]) if st else None) \
            if "snapshot" in clock.intervals else None
        offsets = st["csv_bytes"] if st else {}
        elev = ElevationCSV(comm, self.out_dir, resume_at=offsets.get("elevation"))
        probes = TimeSeriesCSV(comm, os.path.join(self.out_dir, "probes.csv"), self.gauges.columns,
                               resume_at=offsets.get("probes")) if self.gauges else None
        outputs = (elev, probes, snaps)
        from . import version

        summary = {"case": case.name, "version": comm.bcast(version() if self.rank == 0 else None),
                   "ranks": self.size, "threads": self.threads, "dim": case.dim, "n_fluid": self.n_fluid,
                   "n_wall": self.n_wall, "dt": tc.dt, "t_end": t_end, "steps": 0, "status": "running",
                   "solver": self.ppe.describe()}
        steps_text = "adaptive steps (CFL %.2f)" % tc.cfl if tc.adaptive else \
            "%d steps of %.3g s" % (int(round(t_end / tc.dt)), tc.dt)
        log.info("%s: %d fluid + %d wall particles, %s on %d rank(s)%s, PPE %s",
                 case.name, self.n_fluid, self.n_wall, steps_text, self.size,
                 " x %d threads" % self.threads if self.threads > 1 else "", summary["solver"])
        if ck:
            log.info("resumed from %s: step %d, t = %.6g s (written on %d rank(s))", ck.path, ck.step, ck.time,
                     ck.ranks)
        mismatch = geometry.lattice_mismatch(case)
        if mismatch:   # sizes that are not whole spacings (geometry.py): what the lattice holds
            summary["lattice_mismatch"] = {k: {"stated": a, "lattice": b} for k, (a, b) in mismatch.items()}
            log.info("lattice of %.4g m: %s", case.particles.spacing,
                     ", ".join(f"{k} {a:.6g} m holds {round(b / case.particles.spacing)} spacings = {b:.6g} m "
                               f"({100 * (b - a) / a:+.1f} %)" for k, (a, b) in mismatch.items()))

        self.scheme.warmup(self.parts)
        ck_interval = case.output.checkpoint_interval
        rs = _RunState(clock=clock, t_loop=time.perf_counter())
        if st is None:
            rs.speed = comm.allreduce(float(np.sqrt((self.parts.u ** 2).sum(axis=1).max()))
                                      if self.parts.n_owned else 0.0, op=MPI.MAX)
            rs.next_checkpoint = ck_interval
        else:
            clock.count.update(st["clock"])
            rs.step, rs.t, rs.speed, rs.limit = ck.step, ck.time, st["speed"], st["limit"]
            rs.snap_index, rs.max_speed, rs.cfl_warned = st["snap_index"], st["max_speed"], st["cfl_warned"]
            rs.max_elev = np.array(st["max_elev"], dtype=float)
            rs.iterations, rs.dts = list(ck.iterations), list(ck.dt)
            rs.next_checkpoint = st["next_checkpoint"] if ck_interval == case_interval(st) else \
                (math.floor(ck.time / ck_interval + 1e-9) + 1) * ck_interval if ck_interval > 0 else 0.0
            rs.wall_before, rs.segments = st["wall_seconds"], st["segments"] + 1
            rs.last_checkpoint_step = ck.step
        next_progress = rs.t_loop + case.output.progress_interval
        error = None
        signum = 0

        def write_outputs(names):
            with self.phases("output"):
                if "elevation" in names:
                    e = self.elevation.measure(comm, self.parts)
                    rs.max_elev = np.fmax(rs.max_elev, e)   # a dry gauge (nan) does not erase the maximum
                    elev.add(rs.t, *e)
                if probes and "probes" in names:
                    probes.add(rs.t, *self.gauges.measure(comm, self.parts))
                if snaps and "snapshot" in names:
                    snaps.write(rs.snap_index, rs.step, rs.t, self.parts)
                    rs.snap_index += 1

        try:
            if st is None:
                write_outputs(("elevation", "probes", "snapshot"))
            while rs.t < t_end * (1 - 1e-12):
                t = rs.t
                if tc.adaptive:
                    dt_limit, rs.limit = stable_dt(tc.cfl, h, rs.speed, self.body_force_magnitude(t), nu)
                    dt, lands, t_next = clock.fit(t, dt_limit)
                else:
                    dt = tc.dt
                self.parts, stats = self.scheme.step(self.parts, t, dt)
                rs.step += 1
                step = rs.step
                rs.t = t = (t_next if lands else t + dt) if tc.adaptive else step * tc.dt
                rs.dts.append(dt)
                rs.iterations.append(stats.iterations)
                speed, escaped, signum = self._check(stats.max_speed)
                rs.speed = speed
                if not math.isfinite(speed) or escaped:
                    if snaps:   # the state that failed, for inspection (collective: all ranks are here)
                        snaps.write(rs.snap_index, step, t, self.parts)
                    raise BlowUpError(f"{'a fluid particle left the tank' if escaped else 'non-finite velocity'} "
                                      f"at step {step} (t = {t:.4f} s, max speed {speed:.3g} m/s)")
                if speed > self.speed_limit:
                    raise BlowUpError(f"max speed {speed:.3g} m/s exceeds {self.speed_limit:.3g} m/s "
                                      f"(20 sqrt(g H)) at step {step} (t = {t:.4f} s): the run has blown up")
                rs.max_speed = max(rs.max_speed, speed)
                if not tc.adaptive and not rs.cfl_warned and speed > 0 and dt > tc.cfl * h / speed:
                    log.warning("CFL: dt = %.3g s exceeds %.2f h/|u|max = %.3g s at t = %.3f s",
                                dt, tc.cfl, tc.cfl * h / speed, t)
                    rs.cfl_warned = True
                names = clock.due(t, 1e-9 * dt)
                if probes and case.probes.interval == 0:   # every step
                    names.append("probes")
                if names:
                    write_outputs(names)
                if ck_interval > 0 and t >= rs.next_checkpoint - 1e-9 * dt:
                    rs.next_checkpoint = (math.floor(t / ck_interval + 1e-9) + 1) * ck_interval
                    self._save_checkpoint(rs, outputs)
                if signum:
                    break
                now = time.perf_counter()
                if not self.quiet and now >= next_progress:
                    done = t - (ck.time if ck else 0.0)
                    rate = (now - rs.t_loop) / done
                    log.info("t = %7.3f s  step %6d  dt %.3g s (%s)  PPE its %3d  %.2f ms/step  ETA %5.0f s",
                             t, step, dt, rs.limit, stats.iterations,
                             1e3 * (now - rs.t_loop) / (step - (ck.step if ck else 0)), rate * (t_end - t))
                    next_progress = now + case.output.progress_interval
            if rs.last_checkpoint_step != rs.step:   # the end, or the signal's step: continue from here
                self._save_checkpoint(rs, outputs)
        except COLLECTIVE_ERRORS as exc:
            # raised on every rank together: the summary can still be written collectively.
            # Any other exception propagates at once and the CLI aborts all ranks.
            error = exc
        step, t = rs.step, rs.t
        wall = rs.wall_before + time.perf_counter() - rs.t_loop
        elev.close()
        if probes:
            probes.close()
        phases = {k: comm.allreduce(v, op=MPI.MAX) for k, v in self.phases.seconds.items()}
        peak = comm.allreduce(peak_resident_bytes(), op=MPI.SUM)
        base = comm.allreduce(self.rss_start, op=MPI.SUM)
        n_all = max(self.n_fluid + self.n_wall, 1)
        its = np.array(rs.iterations) if rs.iterations else np.zeros(1)
        dts = np.array(rs.dts) if rs.dts else np.zeros(1)
        if error is not None:
            status = f"failed: {error}"
        elif signum:
            status = "interrupted"
        else:
            status = "ok"
        summary.update({
            "steps": step, "t_final": t, "status": status,
            "wall_seconds": wall, "total_seconds": time.perf_counter() - self.t_created,
            "seconds_per_step": wall / max(step, 1),
            "dt_min": float(dts.min()), "dt_mean": float(dts.mean()), "dt_max": float(dts.max()),
            "ppe_iterations_mean": float(its.mean()), "ppe_iterations_max": int(its.max()),
            "max_speed": rs.max_speed, "n_fluid_final": self._global_fluid(),
            # every fluid particle is accounted for: n_fluid = n_fluid_final + n_spilled
            "n_spilled": self.n_spilled, "n_wall_final": self.comm.allreduce(
                int((self.parts.kind[:self.parts.n_owned] != FLUID).sum()), op=MPI.SUM),
            **{k: self.comm.allreduce(v, op=MPI.SUM) for k, v in self.scheme.guard_counts.items()},
            # nan: the gauge was dry at every sample
            **{f"max_wall_elevation_{side}": float(v) if np.isfinite(v) else float("nan")
               for side, v in zip(("left", "right"), rs.max_elev)},
            "rebalances": self.decomp.n_rebalance,
            # the largest share of the particles one rank owned, at the start and at the end
            "max_rank_share": max(self.max_rank_owned, comm.allreduce(self.parts.n_owned, op=MPI.MAX)) / n_all,
            "migrations": self.decomp.n_migrations,
            "ppe_setups": self.ppe.setups,
            # PPE unknowns per system: without reuse, dry walls and surface particles are not rows
            "ppe_rows_mean": self.ppe.rows_assembled / max(self.ppe.systems, 1),
            "ppe_retries": self.ppe.retries,
            "ppe_wasted_iterations": self.ppe.wasted_iterations,
            "phase_seconds": {k: phases[k] for k in PHASES},
            # summed over ranks; "per particle" counts the growth above the start-up footprint
            "peak_memory_bytes": peak, "startup_memory_bytes": base,
            "peak_memory_bytes_per_particle": (peak - base) / n_all,
            # run segments (1 + resumes) and the newest checkpoint, to continue from
            "segments": rs.segments, "checkpoint": checkpoint.latest(self.out_dir),
            "config": case.to_dict(),
        })
        if signum:
            summary["signal"] = signal.Signals(signum).name
            summary["resume"] = ("" if self.size == 1 else f"mpirun -n {self.size} ") + \
                f"python -m sph_petsc --resume {self.out_dir}"
        write_summary(comm, self.out_dir, summary)
        if error is not None:
            raise error
        if signum:
            log.warning("interrupted by %s at step %d (t = %.6g s); checkpoint %s; continue with: %s",
                        summary["signal"], step, t, summary["checkpoint"], summary["resume"])
        else:
            log.info("done: %d steps in %.1f s (%.2f ms/step), PPE its mean %.1f max %d, max rise L %.4f R %.4f m",
                     step, wall, 1e3 * summary["seconds_per_step"], summary["ppe_iterations_mean"],
                     summary["ppe_iterations_max"], summary["max_wall_elevation_left"],
                     summary["max_wall_elevation_right"])
        self.ppe.destroy()
        return summary


def case_interval(state):
    """The checkpoint interval of the case a checkpoint was written with."""
    return state["case"]["output"]["checkpoint_interval"]


class _RunState:
    """The time loop's running values (saved in a checkpoint)."""

    def __init__(self, clock, t_loop):
        self.clock, self.t_loop = clock, t_loop
        self.step, self.t, self.speed, self.limit = 0, 0.0, 0.0, "fixed"
        self.snap_index, self.max_speed, self.cfl_warned = 0, 0.0, False
        self.max_elev = np.full(2, -np.inf)
        self.iterations, self.dts = [], []
        self.next_checkpoint = 0.0
        self.wall_before, self.segments = 0.0, 1
        self.last_checkpoint_step = -1
