"""The SMAC-SPH time step (Sakai et al. 2004; seed paper section 2.2).

    predictor  (11)  u* = u_n + dt (-grad p_n / rho + nu lap u_n + f(t_n))
    PPE        (14)  lap p' = (rho / dt) div u*        p' = -p_n on the free surface
    corrector  (12)  u_{n+1} = u* - (dt / rho) grad p'
               (13)  p_{n+1} = p_n + p'
    move             x_{n+1} = x_n + dt u_{n+1}          (symplectic Euler)

The same (kernel-corrected, see operators.pressure_acceleration) gradient is used for p_n
and p', so by linearity u_{n+1} = u_n + dt(-grad p_{n+1}/rho + nu lap u_n + f) exactly:
the SMAC identity (10).  Optional, per case: particle shifting after the move (Lind et
al. 2012), the density-relaxation term in the PPE source (Asai et al. 2012), and the
wall-contact guard before the move, which also removes any part of the shifting
displacement toward a wall particle within the guard radius (shifting is not a
velocity, so the guard on u_{n+1} alone let it push particles toward a wall; without it
the bare tank forced at its own period stopped at t = 18.1 s with a fluid particle past
the wall face, with it the same run completes 20 s; being chaotic, the two runs do not
prove that this particle was shifted, only that the guard closes that path).

Density relaxation (default alpha = 0.02, band 0.01): the divergence-free projection alone
lets the kernel sum drift; in the violent 20 s sloshing runs the water expanded by 8 % (the
interior n_i fell to 0.93 n0) and p = 0 bubbles appeared inside it.  Asai's term adds
-alpha rho/dt^2 (1 - n_i/n0) to the source, only (a) where the kernel support is full (no
free-surface particle within it: near the surface n_i < n0 is truncation, and relaxing it
gave a 4 % hydrostatic error) and (b) for the part of |1 - n_i/n0| beyond the band (the
per-cent changes of n_i in a distorted lattice are not compression; relaxing them made the
standing wave 2.2 % slow and noisy).  Measured (README, "density relaxation"): box case at
8 s, interior n/n0 0.98 and pressure noise 280 Pa (off: 0.93 and 1.1 kPa); bare-tank free
decay 1.1135 s (off: 1.1174 s; theory 1.1133 s).

Shifting coefficient (default A = 2, Lind et al.'s range is 1-6): shifting is a
regularisation, not physics, so the default is the smallest A at which the results stop
depending on it.  Measured on 20 s forced runs (README, "Choosing the shifting
coefficient"): the box-baffle wall rise in 10-20 s is 5.3/5.1 cm at A = 6, 6.7/6.4 at 4,
8.7/9.5 at 2 and 8.8/8.5 at 1, i.e. A = 6 added numerical damping that the study had read
as suppression by the box; the velocity noise (bench/particle_quality.py) falls from 0.098
to 0.05 m/s between A = 6 and A <= 2, where it levels off, and the bare tank (15.3/15.4 cm
against 15.7/14.7 cm) and the free-decay period (1.1188 s against 1.1182 s) barely move.
All three configurations complete 20 s at A = 2 and at A = 1.  The Taylor correction of the
shifted particles' u and p (``physics.shifting_correction``, Lind et al. 2012, eq. 23) is
off: on the box case at A = 6 it raised the velocity noise from 0.098 to 0.127 m/s and the
pressure noise from 444 to 616 Pa, and at A = 2 from 0.051 to 0.060 m/s (a likely reason,
not tested: the gradient of a noisy field feeds the noise back).

The flow is computed in the frame of the tank: a harmonic tank motion x_T = A sin(wt)
enters as the body force f = (A w^2 sin(wt), -g) (DESIGN.md), and walls are at rest.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from . import boundary, operators as op
from .kernels import SUPPORT, normalisation, w
from .neighbors import NeighbourSearch


@dataclass
class StepStats:
    iterations: int
    n_surface: int
    max_speed: float


class SMACScheme:
    def __init__(self, case, decomposition, ppe, phases):
        self.case = case
        self.decomp = decomposition
        self.ppe = ppe
        self.phases = phases
        self.comm = decomposition.comm
        pc = case.particles
        self.dim = case.dim
        self.dx = pc.spacing
        self.h = pc.h
        self.support = SUPPORT * self.h
        self.alpha = normalisation(self.dim, self.h)
        self.vol = self.dx ** self.dim
        self.eta2 = 0.01 * self.h ** 2
        self.rho = case.fluid.density
        self.nu = case.fluid.viscosity if case.physics.viscosity else 0.0
        self.n0 = boundary.full_lattice_density(self.dim, self.dx, self.h, self.alpha)
        self.beta = case.physics.free_surface_threshold
        self.relax = case.physics.density_relaxation
        self.relax_band = case.physics.density_relaxation_band
        self.gamma = case.physics.free_surface_asymmetry
        self.beta_asym = case.physics.free_surface_asymmetry_density
        self.r_contact = case.physics.wall_contact * self.dx
        self.r_fluid = case.physics.fluid_contact * self.dx
        self.restitution = case.physics.restitution
        self.shift = case.physics.shifting
        self.shift_correct = case.physics.shifting_correction
        self.w_dx = w(self.dx, self.h, self.alpha)
        self.neighbours = NeighbourSearch(self.support)
        # with a reused preconditioner the PPE keeps one row per owned particle, so that its
        # size changes only when particles migrate (see operators.ppe_rows)
        self.full_layout = case.solver.pc_reuse > 0
        self.fixed_diag = boundary.interior_diagonal(self.dim, self.dx, self.h, self.alpha, self.eta2) \
            if self.full_layout else 0.0

    def body_force(self, t):
        f = np.zeros(self.dim)
        f[-1] = -self.case.fluid.gravity
        m = self.case.motion
        if m.type == "harmonic":
            omega = 2 * np.pi / m.period
            f["xy".index(m.axis)] += m.amplitude * omega ** 2 * np.sin(omega * t)
        return f

    def step(self, parts, t, dt):
        """Advance ``parts`` (owned particles) from t to t + dt; return (parts, StepStats)."""
        ph, decomp, rho = self.phases, self.decomp, self.rho
        h, alpha, vol, eta2 = self.h, self.alpha, self.vol, self.eta2
        with ph("halo"):
            parts = decomp.migrate(parts)
            parts = decomp.maybe_rebalance(parts, self.dx / 4)
            decomp.exchange_halo(parts)
        n = parts.n_owned
        x, kind = parts.x, parts.kind
        with ph("neighbours"):
            indptr, indices = self.neighbours(x, n, parts.pid)
        with ph("operators"):
            own_kind = kind[:n]
            fluid = own_kind == op.FLUID
            geo = op.geometry(x, kind, n, indptr, indices, h, alpha, vol, eta2, self.w_dx)   # once per step
            pairs, density, grad_c, lmat = geo.pairs, geo.density, geo.grad_c, geo.lmat
            code = boundary.classify(own_kind, density, geo.asymmetry, self.n0, self.beta, self.gamma,
                                     geo.fluid_neighbours, self.beta_asym)
            surface = code == boundary.DIRICHLET
            acc = op.pressure_acceleration(x, parts.p, kind, lmat, n, indptr, indices, h, alpha, vol, rho, pairs)
            if self.nu > 0:
                acc += op.viscous_acceleration(x, parts.u, kind, n, indptr, indices, h, alpha, vol, self.nu, eta2,
                                               pairs)
            acc[fluid] += self.body_force(t)
            u_star = parts.u.copy()
            u_star[:n][fluid] += dt * acc[fluid]
            unknown = code == 0
            if self.full_layout:   # one PPE row per owned particle (identity rows for prescribed ones)
                offset = self.comm.exscan(n) or 0
                own_num = offset + np.arange(n, dtype=np.int64)
            else:                  # unknowns only
                n_unknown = int(unknown.sum())
                offset = self.comm.exscan(n_unknown) or 0
                own_num = np.full(n, -1, dtype=np.int64)
                own_num[unknown] = offset + np.arange(n_unknown)
            row = np.empty(parts.n_total, dtype=np.float64)
            row[:n] = code
            row[:n][unknown] = own_num[unknown]
        with ph("halo"):
            decomp.update_ghosts(u_star, row)
        with ph("operators"):
            row = row.astype(np.int64)
            source = -(rho / dt) * op.divergence(x, u_star, lmat, n, indptr, indices, h, alpha, vol, pairs)
            if self.relax > 0:  # Asai et al. (2012): + alpha rho/dt^2 (n0 - n_i)/n0 in lap p'
                # only where the support is full: near the free surface n_i < n0 is kernel
                # truncation, not compression, and relaxing it pulls the surface layer down
                # and only beyond a dead band: the lattice distortion of an ordinary flow
                # changes n_i by about a per cent, and relaxing that stiffens the water
                full = fluid & ~op.touches(n, indptr, indices, row == boundary.DIRICHLET)
                dev = 1.0 - density[full] / self.n0
                dev = np.sign(dev) * np.maximum(np.abs(dev) - self.relax_band, 0.0)
                source[full] -= self.relax * rho / dt ** 2 * dev
            walls = ~fluid
            source[walls] = op.wall_rhs(x, parts.p, kind, n, indptr, indices, h, alpha, vol, eta2, rho,
                                        self.body_force(t + dt), pairs)[walls]
            dirichlet = -parts.p
        with ph("ppe_assembly"):
            a_ptr, a_cols, a_vals, rhs = op.ppe_rows(x, kind, row, dirichlet, source, n, indptr, indices,
                                                     h, alpha, vol, eta2, own_num, self.fixed_diag, pairs)
            self.ppe.assemble(a_ptr, a_cols, a_vals)
            del a_ptr, a_cols, a_vals   # PETSc holds its own copy: free these before the solve
            pairs = (None, pairs[1], None)   # only the gradient kernel is used after the solve
        with ph("ppe_solve"):
            sol, its = self.ppe.solve(rhs)
        with ph("operators"):
            p_prime = np.zeros(parts.n_total)
            own = p_prime[:n]
            if self.full_layout:
                own[:] = sol
            else:
                own[unknown] = sol
            own[~unknown] = -parts.p[:n][~unknown]   # p_{n+1} = 0 on the surface and outside the system
        with ph("halo"):
            decomp.update_ghosts(p_prime)
        with ph("operators"):
            acc = op.pressure_acceleration(x, p_prime, kind, lmat, n, indptr, indices, h, alpha, vol, rho, pairs)
            u_new = u_star[:n]
            u_new[fluid] += dt * acc[fluid]
        if self.r_fluid > 0:   # u_new is u_star's owned part: refresh the ghosts to u_{n+1}
            with ph("halo"):
                decomp.update_ghosts(u_star)
        with ph("operators"):
            if self.r_fluid > 0:
                u_new += op.fluid_contact(x, u_star, kind, n, indptr, indices, self.r_fluid, self.restitution)
            if self.r_contact > 0:
                op.wall_contact(x, u_new, kind, n, indptr, indices, self.r_contact)
            dr = None
            if self.shift > 0:
                dr = op.shifting(grad_c, u_new, own_kind, surface, n, h, dt, self.shift)
                if self.r_contact > 0:   # the wall guard holds for the shift too (README, limitations)
                    op.wall_contact(x, dr, kind, n, indptr, indices, self.r_contact)
        if dr is not None and self.shift_correct:
            with ph("halo"):   # the gradients need u_{n+1} on the ghosts (after the contacts)
                decomp.update_ghosts(u_star)
            with ph("operators"):
                p_next = parts.p + p_prime   # p_{n+1} on owned and ghost particles
                du, dp = op.shift_correction(x, u_star, p_next, kind, lmat, dr, unknown, n, indptr, indices,
                                             h, alpha, vol, pairs)
                u_new += du
                own += dp
        with ph("operators"):
            parts.drop_ghosts()
            parts.u = u_new
            parts.p = parts.p + own
            parts.x = x[:n].copy()
            parts.x[fluid] += dt * u_new[fluid]
            if dr is not None:
                parts.x += dr
            speed2 = float((u_new[fluid] ** 2).sum(axis=1).max()) if fluid.any() else 0.0
        return parts, StepStats(its, int((surface & fluid).sum()), np.sqrt(speed2))

    def warmup(self, parts):
        """Compile (or load from cache) every Numba kernel on a copy of the real data."""
        n = parts.n_owned
        indptr, indices = self.neighbours(parts.x, n, parts.pid)
        args = (n, indptr, indices, self.h, self.alpha)
        geo = op.geometry(parts.x, parts.kind, *args, self.vol, self.eta2, self.w_dx)
        grad_c, lmat = geo.grad_c, geo.lmat
        op.shifting(grad_c, parts.u, parts.kind, np.zeros(n, dtype=np.bool_), n, self.h, 1e-3, 1.0)
        op.pressure_acceleration(parts.x, parts.p, parts.kind, lmat, *args, self.vol, self.rho)
        op.viscous_acceleration(parts.x, parts.u, parts.kind, *args, self.vol, 1e-6, self.eta2)
        op.divergence(parts.x, parts.u, lmat, *args, self.vol)
        op.wall_rhs(parts.x, parts.p, parts.kind, *args, self.vol, self.eta2, self.rho, np.zeros(self.dim))
        op.wall_contact(parts.x, parts.u.copy(), parts.kind, n, indptr, indices, 0.0)
        op.fluid_contact(parts.x, parts.u, parts.kind, n, indptr, indices, 0.0, 0.2)
        op.touches(n, indptr, indices, np.zeros(parts.n_total, dtype=np.bool_))
        op.shift_correction(parts.x, parts.u, parts.p, parts.kind, lmat, np.zeros((n, self.dim)),
                            np.ones(n, dtype=np.bool_), *args, self.vol)
        row = np.full(parts.n_total, -2, dtype=np.int64)
        op.ppe_rows(parts.x, parts.kind, row, parts.p, np.zeros(n), *args, self.vol, self.eta2,
                    np.arange(n, dtype=np.int64), 1.0)
        self.comm.Barrier()
