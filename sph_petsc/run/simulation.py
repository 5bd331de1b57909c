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

from ..io import checkpoint
from ..config.shapes import solids as case_solids
from ..io.output import write_surfaces
from ..physics import geometry
from ..core import threads as thread_kernels
from ..io.checkpoint import Checkpoint
from ..parallel.decomposition import MigrationError, SlabDecomposition
from ..sph.kernels import SUPPORT
from ..core.particles import FLUID
from .monitors import MONITORS, RunContext, StepView
from ..io.output import OutputError, check_writes, reset_writes, write_summary
from ..core.particles import Particles
from ..parallel.ppe import PPESolver, SolverError
from ..physics.motion import TankMotion
from ..physics.scheme import SMACScheme
from ..physics.solver_defaults import reuse_steps
from ..core.runstate import RunState
from ..physics.timestep import TimeStepper
from ..core.timing import Phases

log = logging.getLogger("sph_petsc")


class BlowUpError(RuntimeError):
    """The solution stopped being finite."""


COLLECTIVE_ERRORS = (SolverError, MigrationError, BlowUpError, OutputError)  # raised on all ranks together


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
    """This rank's share of the initial state: lattice (perturbed with
    ``initial.perturbation``), velocity, pressure (hydrostatic from each particle's depth,
    or zero with ``initial.pressure: zero``)."""
    x, kind, pid = geometry.generate(case, x_lo, x_hi)
    x = geometry.perturb(case, x, kind, pid)
    u = geometry.initial_velocity(case, x)
    u[kind != FLUID] = 0.0
    fl = case.fluid
    # the level the lattice holds (geometry.py): p = rho g (level - z), each particle's depth
    depth = geometry.held_level(case) if geometry.generic(case) else geometry.fill_extent(case)[-1]
    p = np.maximum(fl.density * fl.gravity * (depth - x[:, -1]), 0.0)
    if case.initial.velocity == "standing_wave_crest":   # the theory's, not the flat level's
        p = geometry.crest_pressure(case, x)
    if case.initial.pressure == "zero":
        p[:] = 0.0
    return Particles(x, u, p, kind, pid)


WALL_WORK = 0.25
# The slabs rebalance when the ranks' weighted work (particle_work) differs from their mean
# by more than this.  A rebalance is one Alltoallv of the particles that change rank and a new
# PPE row layout (a preconditioner set-up), a few steps' worth of halo traffic; a rank with 5 %
# more work than the other costs the other rank 5 % of every step in waiting.  So the bound is
# small: 3 %, the model's own accuracy (a fit of busy time = a fluid + b wall to two ranks'
# phase times gives b/a = 0.21 against WALL_WORK = 0.25: docs/performance.md, "Slab balance").
# A split that cannot get within it is not redone (SlabDecomposition._new_bounds).
IMBALANCE_TOL = 0.03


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

    ``resume``: a :class:`~sph_petsc.io.checkpoint.Checkpoint` (or its path) to continue
    from instead of the initial state; ``stop``: a :class:`StopSignals` whose signal ends
    the run at a step boundary with a checkpoint (sph_petsc.core.stop).
    """

    def __init__(self, case, comm, out_dir, quiet=False, resume=None, stop=None, petsc_args=(), threads=1):
        self.case, self.comm, self.out_dir, self.quiet = case, comm, out_dir, quiet
        self.threads = threads
        thread_kernels.use(threads)   # the kernels' threads; results do not depend on them (sph_petsc.core.threads)
        self.petsc_args = list(petsc_args)   # the command line's PETSc options, kept for a resume
        self.rank, self.size = comm.Get_rank(), comm.Get_size()
        self.t_created = time.perf_counter()
        self.rss_start = resident_bytes()   # interpreter, NumPy, PETSc, Numba: before any particle
        self.resume = Checkpoint(resume) if isinstance(resume, str) else resume
        self.stop = stop
        self.stop_again = False   # a second stop signal was seen (any rank): _stop_here stops at once
        # the tank's motion first: a bad motion file is a ConfigError before anything is written
        self.motion = TankMotion(case)
        failed = ""
        if self.rank == 0:
            os.makedirs(out_dir, exist_ok=True)
            tank, structures = case_solids(case)   # the outline beside the snapshots (ParaView)
            try:
                write_surfaces(os.path.join(out_dir, "geometry.vtk"), [tank] + structures)
            except OSError as e:
                failed = f"cannot write {os.path.join(out_dir, 'geometry.vtk')}: {e.strerror}"
        failed = comm.bcast(failed)
        if failed:   # on every rank together
            raise OutputError(failed)
        dx, n_layers = case.particles.spacing, case.particles.layers
        x_lo, x_hi = -n_layers * dx, case.tank.size[0] + n_layers * dx
        # skin of one spacing: a particle at 1 m/s crosses it in 10 steps of 1 ms (decomposition)
        self.decomp = SlabDecomposition(comm, case.dim, SUPPORT * case.particles.h, x_lo, x_hi, skin=dx,
                                        weight=particle_work, imbalance_tol=IMBALANCE_TOL)
        self.phases = Phases(comm)
        if self.resume is None:
            a, b = self.decomp.slab
            parts = self.decomp.maybe_rebalance(initial_particles(case, a, b), dx / 4, force=True)
            own = parts.kind[:parts.n_owned]
            self.rs = RunState(n_fluid=comm.allreduce(int((own == FLUID).sum()), op=MPI.SUM),
                               n_wall=comm.allreduce(int((own != FLUID).sum()), op=MPI.SUM))
        else:
            self.rs = RunState.restore(self.resume)
        n_all = self.rs.n_fluid + self.rs.n_wall
        s = case.solver   # the solver's defaults depend on the dimension and the size (ppe.boomeramg_defaults)
        self.ppe = PPESolver(comm, s.rtol, s.max_it, s.petsc_options, reuse_steps(s.pc_reuse, case.dim), case.dim, n_all)
        self.scheme = SMACScheme(case, self.decomp, self.ppe, self.phases, self.motion)
        self.stepper = TimeStepper(case, self.scheme.motion, comm)
        ctx = RunContext(case, comm, out_dir, self.phases, self.scheme.motion, lambda: self.save_checkpoint(self.rs),
                         quiet, lambda: self.decomp.bounds, self.decomp.skin)
        self.monitors = [m(ctx) for m in MONITORS if m.wanted(ctx)]
        for m in self.monitors:   # the output streams the steps land on
            self.stepper.schedule(m.schedule)
        # what carries state across a checkpoint (sph_petsc.core.state), in the order it is restored
        self.components = [self.decomp, self.scheme.contact_guards, self.phases, self.ppe, self.stepper,
                           *self.monitors]
        self.parts = parts if self.resume is None else self._restore(self.resume)
        self.max_rank_owned = comm.allreduce(self.parts.n_owned, op=MPI.MAX)   # no rank holds the whole case
        # the tank's inner box; open at the top, where 10 tank heights count as leaving it
        size = np.array(case.tank.size, dtype=float)
        self.box_lo = np.zeros(case.dim)
        self.box_hi = size.copy()
        if geometry.generic(case):   # the walls' outer edge: the solid-face constraint holds fluid up to dx/4
            # inside a curved or sloping wall, which may touch the bounding box (boundary.solid_face_offset)
            self.box_lo -= n_layers * dx
            self.box_hi += n_layers * dx
        self.box_hi[-1] = 10 * size[-1] if not case.tank.closed else self.box_hi[-1]
        self.spill_rim = size[-1]
        self.speed_limit = 20.0 * math.sqrt(max(case.fluid.gravity, 1e-12) * size[-1])

    def _restore(self, ck):
        """This rank's particles and every component's state from a checkpoint (checkpoint.py)."""
        same = ck.ranks == self.size
        if same:   # the same rows in the same order, and (restored below) the same slabs: bit for bit
            parts = Particles(*ck.particles(self.rank))
        else:      # another rank count: redistribute, and balance from scratch
            fields = ck.particles(None)
            mine = np.nonzero(self.decomp.owner(fields[0][:, 0]) == self.rank)[0]
            parts = self.decomp.maybe_rebalance(Particles(*(f[mine] for f in fields)),
                                                self.case.particles.spacing / 4, force=True)
        for c in self.components:
            c.restore(ck.state, same)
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
        again = getattr(self.stop, "again", False)
        mine = np.array([local_speed if math.isfinite(local_speed) else np.inf, float(out), float(signum),
                         float(spilled), float(again)])
        every = np.empty((self.size, 5))
        self.comm.Allgather(mine, every)
        self.rs.n_spilled += int(every[:, 3].sum())
        self.stop_again = bool(every[:, 4].max())   # a second signal on any rank: stop now
        top = every[:, :3].max(axis=0)
        return top[0], bool(top[1]), int(top[2])

    def _spill(self):
        """Remove this rank's fluid that has left the open tank over its rim (above the rim
        and outside the tank's footprint): water thrown out of an open tank is physics, and
        it never comes back into the computational domain.  Returns how many (the caller
        sums them over the ranks into ``n_spilled``)."""
        if self.case.tank.closed:   # a roof keeps the water in
            return 0
        n = self.parts.n_owned
        x = self.parts.x[:n]
        size = np.asarray(self.case.tank.size[:-1], dtype=float)
        over = (self.parts.kind[:n] == FLUID) & (x[:, -1] >= self.spill_rim) & \
            np.any((x[:, :-1] < 0.0) | (x[:, :-1] > size), axis=1)
        if over.any():
            self.parts = self.parts.select(np.nonzero(~over)[0])
        return int(over.sum())

    def save_checkpoint(self, rs):
        """Write a checkpoint of the state at the end of step ``rs.step`` (collective)."""
        with self.phases("output"):
            state = {"case": self.case.to_dict(), "petsc_args": self.petsc_args, **rs.saved()}
            for c in self.components:
                state.update(c.state())
            path = checkpoint.write(self.comm, self.out_dir, rs.step, rs.t, self.parts,
                                    {"iterations": rs.iterations, "dt": rs.dts}, state)
            # the preconditioner is not in the file: rebuild it at the next step, as a resumed run will
            self.ppe.rebuild_next()
        rs.last_checkpoint_step = rs.step
        return path

    def run(self):
        """Step to ``time.t_end`` (or a stop signal), calling the monitors after each step;
        returns the summary (also written as summary.json)."""
        rs, t_end = self.rs, self.case.time.t_end
        reset_writes()
        summary = self._start(rs)
        error, signum = None, 0
        try:
            view = self._view(rs, [], 0)
            for m in self.monitors:
                m.start(view)
            while rs.t < t_end * (1 - 1e-12):
                dt, t_next, limit = self.stepper.next(rs.step, rs.t, rs.speed, self.parts)
                rs.limit = limit or rs.limit
                self.parts, stats = self.scheme.step(self.parts, rs.t, dt)
                rs.advance(dt, t_next, stats.iterations)
                signum = self._after_step(rs, stats)
                view = self._view(rs, self.stepper.due(rs.t, dt), stats.iterations, stats.volume)
                for m in self.monitors:
                    m.step(view)
                check_writes(self.comm)   # a full disk stops every rank here, together
                if signum and self._stop_here(rs, signum):
                    break
            if signum and rs.t >= t_end * (1 - 1e-12):   # t_end came first: the run is whole
                log.info("%s: the run reached t_end before the next preconditioner rebuild", signal.Signals(signum).name)
                signum = 0
            if rs.last_checkpoint_step != rs.step:   # the end, or the signal's step: continue from here
                self.save_checkpoint(rs)
            check_writes(self.comm)
        except COLLECTIVE_ERRORS as exc:
            # raised on every rank together: the summary can still be written collectively.
            # Any other exception propagates at once and the CLI aborts all ranks.
            error = exc
        for m in self.monitors:
            m.close()
        return self._finish(rs, summary, error, signum)

    def _view(self, rs, due, iterations, volume=()):
        """The step as the monitors see it (sph_petsc.run.monitors.StepView)."""
        return StepView(rs.step, rs.t, rs.dts[-1] if rs.dts else 0.0, self.parts, iterations, rs.limit, due,
                        rs.t_loop, self.resume is None, volume)

    # a signal's checkpoint waits at most this many times pc_reuse steps (see _stop_here)
    SIGNAL_WAIT_FACTOR = 4

    def _stop_here(self, rs, signum):
        """Whether a stop signal's checkpoint is written after this step (collective).

        A checkpoint cannot hold the preconditioner, so the run resumed from it builds a new
        one (a new KSP, and the particles renumbered: :meth:`PPESolver.restore`) at its
        first step.  With ``solver.pc_reuse > 0`` the run straight through does exactly
        that only where a rebuild is due anyway: where its reuse rule expires
        (:meth:`PPESolver.rebuild_due`) or where particles migrate or the slabs rebalance
        (:meth:`SlabDecomposition.moves_next`; the scheme renumbers and rebuilds then,
        ``SMACScheme.exchange``).  A checkpoint anywhere else would make the resumed run
        apply another preconditioner from there on, and agree with the straight run only
        to the solver tolerance.  So the run steps on until the next step is such a step:
        then both runs build the same preconditioner from the same rows, and the resumed
        run repeats the straight one bit for bit.  The wait is at most ``pc_reuse`` steps
        (the rule's own limit) unless a spill, the one rebuild neither test foresees,
        restarts that count; it is cut at ``SIGNAL_WAIT_FACTOR`` x ``pc_reuse`` steps, or by a
        second signal, with a checkpoint off the schedule (the resume then agrees to the
        solver tolerance).  Rebuilding the same hierarchy from a stored matrix instead would
        store a matrix per checkpoint and still depend on hypre rebuilding bit for bit.
        """
        if self.ppe.rebuild_due() or self.decomp.moves_next(self.parts):
            return True
        if not rs.signal_step:
            rs.signal_step = rs.step
            log.info("%s at step %d: stepping on to the next preconditioner rebuild (at most %d steps) before the "
                     "checkpoint, so that --resume repeats the run bit for bit (a second signal stops at once)",
                     signal.Signals(signum).name, rs.step, self.ppe.pc_reuse)
        if self.stop_again or rs.step - rs.signal_step >= self.SIGNAL_WAIT_FACTOR * self.ppe.pc_reuse:
            log.warning("checkpoint at step %d, off the preconditioner's rebuild schedule (%s): --resume will agree "
                        "with a run straight through to the solver tolerance, not bit for bit", rs.step,
                        "a second signal" if self.stop_again else f"{rs.step - rs.signal_step} steps waited")
            rs.signal_exact = False
            return True
        return False

    def _start(self, rs):
        """The summary's head and the start line; the Numba warm-up."""
        case, comm, ck = self.case, self.comm, self.resume
        from .. import version

        tc = case.time
        summary = {"case": case.name, "version": comm.bcast(version() if self.rank == 0 else None),
                   "ranks": self.size, "threads": self.threads, "dim": case.dim, "n_fluid": rs.n_fluid,
                   "n_wall": rs.n_wall, "dt": tc.dt, "t_end": tc.t_end, "steps": 0, "status": "running",
                   "solver": self.ppe.describe()}
        steps_text = "adaptive steps (CFL %.2f)" % tc.cfl if tc.adaptive else \
            "%d steps of %.3g s" % (int(round(tc.t_end / tc.dt)), tc.dt)
        log.info("%s: %d fluid + %d wall particles, %s on %d rank(s)%s, PPE %s",
                 case.name, rs.n_fluid, rs.n_wall, steps_text, self.size,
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
        rs.t_loop = time.perf_counter()
        if ck is None:
            rs.speed = comm.allreduce(float(np.sqrt((self.parts.u ** 2).sum(axis=1).max()))
                                      if self.parts.n_owned else 0.0, op=MPI.MAX)
        return summary

    def _after_step(self, rs, stats):
        """The step's checks (one collective, :meth:`_check`): a blow-up raises
        :class:`BlowUpError`, a fixed dt beyond the CFL limit warns once; returns the stop
        signal of any rank (0: none)."""
        speed, escaped, signum = self._check(stats.max_speed)
        rs.speed = speed
        step, t, dt = rs.step, rs.t, rs.dts[-1]
        if not math.isfinite(speed) or escaped:
            view = self._view(rs, [], stats.iterations)
            for m in self.monitors:   # e.g. a snapshot of the state that failed (collective: all ranks are here)
                m.failed(view)
            raise BlowUpError(f"{'a fluid particle left the tank' if escaped else 'non-finite velocity'} "
                              f"at step {step} (t = {t:.4f} s, max speed {speed:.3g} m/s)")
        if speed > self.speed_limit:
            raise BlowUpError(f"max speed {speed:.3g} m/s exceeds {self.speed_limit:.3g} m/s "
                              f"(20 sqrt(g H)) at step {step} (t = {t:.4f} s): the run has blown up")
        rs.max_speed = max(rs.max_speed, speed)
        tc, h = self.case.time, self.case.particles.h
        if not tc.adaptive and not rs.cfl_warned and speed > 0 and dt > tc.cfl * h / speed:
            log.warning("CFL: dt = %.3g s exceeds %.2f h/|u|max = %.3g s at t = %.3f s",
                        dt, tc.cfl, tc.cfl * h / speed, t)
            rs.cfl_warned = True
        return signum

    def _finish(self, rs, summary, error, signum):
        """The summary of the run so far (written collectively), the closing line."""
        comm = self.comm
        peak = comm.allreduce(peak_resident_bytes(), op=MPI.SUM)
        base = comm.allreduce(self.rss_start, op=MPI.SUM)
        n_all = max(rs.n_fluid + rs.n_wall, 1)
        own = self.parts.kind[:self.parts.n_owned]
        status = f"failed: {error}" if error is not None else "interrupted" if signum else "ok"
        summary.update({
            **rs.summary(), "status": status, "total_seconds": time.perf_counter() - self.t_created,
            # every fluid particle is accounted for: n_fluid = n_fluid_final + n_spilled
            "n_fluid_final": comm.allreduce(int((own == FLUID).sum()), op=MPI.SUM),
            "n_wall_final": comm.allreduce(int((own != FLUID).sum()), op=MPI.SUM),
            # the largest share of the particles one rank owned, at the start and at the end
            "max_rank_share": max(self.max_rank_owned, comm.allreduce(self.parts.n_owned, op=MPI.MAX)) / n_all,
            # summed over ranks; "per particle" counts the growth above the start-up footprint
            "peak_memory_bytes": peak, "startup_memory_bytes": base,
            "peak_memory_bytes_per_particle": (peak - base) / n_all,
            # the newest checkpoint, to continue from
            "checkpoint": checkpoint.latest(self.out_dir),
        })
        for c in self.components:   # (collective: some reduce over the ranks)
            summary.update(c.summary())
        summary["config"] = self.case.to_dict()
        if signum:
            summary["signal"] = signal.Signals(signum).name
            # the step after which the signal was seen (the checkpoint may be a few steps later)
            summary["signal_step"] = rs.signal_step or rs.step
            summary["signal_checkpoint_exact"] = rs.signal_exact   # on the preconditioner's schedule
            summary["resume"] = ("" if self.size == 1 else f"mpirun -n {self.size} ") + \
                f"python -m sph_petsc --resume {self.out_dir}"
        write_summary(comm, self.out_dir, summary)
        if error is not None:
            raise error
        if signum:
            log.warning("interrupted by %s at step %d (t = %.6g s); checkpoint %s; continue with: %s",
                        summary["signal"], rs.step, rs.t, summary["checkpoint"], summary["resume"])
        else:
            log.info("done: %d steps in %.1f s (%.2f ms/step), PPE its mean %.1f max %d, max rise L %.4f R %.4f m",
                     rs.step, summary["wall_seconds"], 1e3 * summary["seconds_per_step"],
                     summary["ppe_iterations_mean"], summary["ppe_iterations_max"],
                     summary["max_wall_elevation_left"], summary["max_wall_elevation_right"])
        self.ppe.destroy()
        return summary

