"""The wall's velocity in the viscous term (``physics.wall_slip``) against Stokes' first problem.

Fluid at rest relative to a flat wall that starts moving at t = 0, or, in the wall's frame,
fluid moving at U over a wall at rest: u(z, t) = U erf(z / (2 sqrt(nu t))) (Stokes 1851;
Batchelor 1967, section 4.3).  Only the viscous term acts (the particles do not move, and a
flow along the wall has no pressure gradient), so this checks
:func:`sph_petsc.sph.operators.wall_viscous_velocity` and the Morris et al. (1997) Laplacian that
reads it, with three layers of wall particles below the face z = 0 and periodic images in x.
"""

import math
import os

import numpy as np
import pytest
from scipy.special import erf

from conftest import CASES
from sph_petsc.sph import operators as op
from sph_petsc.config.case import load_case
from sph_petsc.sph.neighbors import neighbour_lists

DX, H = 0.01, 0.012


def stokes_first_problem(no_slip, nu=1e-3, dt=0.004, t_end=0.6, U=1.0, nx=40, nz=30, layers=3):
    """Fluid u at t_end on z > 0 of a periodic-in-x lattice: (z, u_x, u_z).  ``no_slip``:
    True / False for physics.wall_slip no_slip / free_slip; None gives the wall particles
    their own velocity (0), the rule that the mirror replaced."""
    xs = (np.arange(nx) + 0.5) * DX
    zs = np.concatenate([(np.arange(nz) + 0.5) * DX, -(np.arange(layers) + 0.5) * DX])
    x = np.stack([a.ravel() for a in np.meshgrid(xs, zs, indexing="ij")], 1)
    kind = np.where(x[:, 1] > 0, op.FLUID, op.WALL).astype(np.int64)
    n, period, reach = len(x), nx * DX, 2 * H
    lo, hi = np.flatnonzero(x[:, 0] < reach), np.flatnonzero(x[:, 0] > period - reach)
    src = np.concatenate([lo, hi])          # periodic images in x, after the rows
    ghosts = x[src].copy()
    ghosts[:len(lo), 0] += period
    ghosts[len(lo):, 0] -= period
    xa, ka = np.concatenate([x, ghosts]), np.concatenate([kind, kind[src]])
    ip, ind = neighbour_lists(xa, n, 2 * H, np.arange(len(xa)))
    nb = op.Neighbourhood(xa, ka, n, ip, ind, op.Kernel(2, DX, H))
    fluid = kind == op.FLUID
    u = np.zeros((len(xa), 2))
    u[:n][fluid, 0] = U
    u[n:] = u[src]
    for _ in range(round(t_end / dt)):
        uv = u.copy()
        if no_slip is not None:
            uv[:n] = op.wall_viscous_velocity(nb, u, no_slip)
            uv[n:] = uv[src]
        acc = op.viscous_acceleration(nb, uv, nu)
        u[:n][fluid] += dt * acc[fluid]
        u[n:] = u[src]
    return x[fluid, 1], u[:n][fluid, 0], u[:n][fluid, 1]


def test_no_slip_wall_matches_stokes_first_problem():
    nu, t, U = 1e-3, 0.6, 1.0
    z, ux, uz = stokes_first_problem(True, nu=nu, t_end=t, U=U)
    exact = U * erf(z / (2 * math.sqrt(nu * t)))        # boundary layer 2 sqrt(nu t) = 4.9 dx
    # the wall's drag reached the fluid: the first row is slowed to well below U ...
    assert ux[z < DX].max() < 0.2 * U
    # ... and the profile is the theory's to 3 % of U
    assert np.abs(ux - exact).max() < 0.03 * U
    assert np.abs(uz).max() < 1e-12
    # the check can fail: wall particles at u = 0 put the no-slip plane behind the face
    z0, ux0, _ = stokes_first_problem(None, nu=nu, t_end=t, U=U)
    assert np.abs(ux0 - U * erf(z0 / (2 * math.sqrt(nu * t)))).max() > 0.08 * U


def test_free_slip_wall_exerts_no_shear():
    z, ux, uz = stokes_first_problem(False)
    assert np.abs(ux - 1.0).max() < 1e-12   # uniform flow along a free-slip wall stays uniform
    assert np.abs(uz).max() < 1e-12


def test_wall_slip_is_read_from_the_case():
    case_file = os.path.join(CASES, "dam_break_2d.yaml")
    case = load_case(case_file, ["physics.wall_slip=free_slip"])
    assert case.physics.wall_slip == "free_slip"
    with pytest.raises(Exception, match="wall_slip"):
        load_case(case_file, ["physics.wall_slip=sticky"])
