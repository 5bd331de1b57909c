"""SPH operators: the reference passes, one operator per pass (no MPI, no PETSc).

Notation: ``r_ij = x_i - x_j``, ``r = |r_ij|``, ``grad_i W_ij = dW/dr(r) r_ij / r``,
``V_j = m_j / rho_j`` the particle volume (``dx^D``: the fluid is incompressible and every
particle, fluid or wall, carries the same volume).  Rows ``i`` are the owned particles
``0 .. n_rows-1``; neighbours ``j`` are any local particle (owned or ghost).  Wall particles
take part in the sums with their own state (the wall velocity, and a pressure from the PPE
rows of :func:`wall_rhs`); see :mod:`sph_petsc.sph.boundary` for the wall treatment.

The formulas are written once, as pair and row terms of :mod:`sph_petsc.sph.terms` (the PPE's
storage in :mod:`sph_petsc.sph.blocks`), which the fused stage passes of
:mod:`sph_petsc.sph.fused` use too; each operator here is a loop over the rows around one
term, what the tests check against exact results and the fused passes against.  The
compiled loops (``_name``) take the :class:`~sph_petsc.sph.terms.Pairs` bundle; the functions
that the scheme and the tests call take a :class:`Neighbourhood` (the positions, kinds and
neighbour CSR of one step, with its :class:`Kernel` and the position-only sums of
:class:`Geometry`) and the fields they act on.
"""

from functools import cached_property
from typing import NamedTuple

import numpy as np
from numba import njit, prange

from . import blocks, terms as tm
from .blocks import Layout
from .boundary import Row  # noqa: F401  (re-exported)
from .kernels import Kernel, brookshaw_factor, dwdr, w, w_dwdr  # noqa: F401  (Kernel, brookshaw_factor: re-exported)
from ..core.particles import FLUID, WALL, Kind, per_particle  # noqa: F401  (Kind: re-exported)
from ..core.threads import chunk, kernel
from .terms import Pairs  # noqa: F401  (re-exported)

class Geometry(NamedTuple):
    """What the step needs from the positions alone (:func:`geometry`)."""
    pairs: Pairs            # the neighbour CSR with the kernel weights of each pair
    density: np.ndarray     # n_i = W(0) + sum_j W_ij
    asymmetry: np.ndarray   # s_i = h |sum_j V_j grad_i W_ij|
    grad_c: np.ndarray      # grad C_i with the anti-clustering factor (shifting)
    lmat: np.ndarray        # L_i = B_i^-1 (kernel correction)
    fluid_neighbours: np.ndarray   # number of fluid neighbours j of each row
    moment: np.ndarray      # m_i = sum_j V_j F_ij (x_j - x_i), the Laplacian's first moment


@kernel(cache=True, fastmath=True, error_model="numpy")
def _geometry(x, kind, n_rows, indptr, indices, h, alpha, vol, eta2, w_dx, n_chunks):
    """One pass over the pairs for every quantity of :class:`Geometry`; the per-row sums
    are kept in scalars (x, y, z components; B is symmetric), which the compiler holds in
    registers."""
    dim = x.shape[1]
    three = dim == 3
    m = indptr[n_rows]
    wk = np.empty(m)
    gk = np.empty(m)
    fk = np.empty(m)
    dens = np.empty(n_rows)
    asym = np.empty(n_rows)
    grad_c = np.zeros((n_rows, dim))
    lmat = np.empty((n_rows, dim, dim))
    n_fluid = np.zeros(n_rows, dtype=np.int32)
    moment = np.empty((n_rows, dim))
    w0 = w(0.0, h, alpha)
    inv_h = 1.0 / h
    inv_w_dx = 1.0 / w_dx
    for ch in prange(n_chunks):
        lo, hi = chunk(ch, n_chunks, n_rows)
        b = np.zeros((dim, dim))
        for i in range(lo, hi):
            xi, yi = x[i, 0], x[i, 1]
            zi = x[i, 2] if three else 0.0
            s = w0
            gx = gy = gz = 0.0          # sum_j V_j grad_i W_ij
            cx = cy = cz = 0.0          # the same with the anti-clustering factor
            bxx = bxy = bxz = byy = byz = bzz = 0.0   # -B_i = sum_j V_j W'/r r r^T
            mx = my = mz = 0.0          # sum_j V_j F_ij r_ij = -m_i
            nf = 0
            for k in range(indptr[i], indptr[i + 1]):
                j = indices[k]
                rx = xi - x[j, 0]
                ry = yi - x[j, 1]
                rz = zi - x[j, 2] if three else 0.0
                r2 = rx * rx + ry * ry + rz * rz
                r = np.sqrt(r2)
                wv, d = w_dwdr(r * inv_h, alpha, inv_h)
                q2 = r2 + eta2
                inv = 1.0 / (r * q2)    # one division for 1/r = q2 inv and 1/q2 = r inv
                f = vol * d * (q2 * inv)
                wk[k] = wv
                gk[k] = f
                fv = vol * (-2.0 * r * d * (r * inv))
                fk[k] = fv
                mx += fv * rx
                my += fv * ry
                s += wv
                q = wv * inv_w_dx
                fc = f * (1.0 + 0.2 * q * q * q * q)
                gx += f * rx
                gy += f * ry
                cx += fc * rx
                cy += fc * ry
                bxx += f * rx * rx
                bxy += f * rx * ry
                byy += f * ry * ry
                if three:
                    mz += fv * rz
                    gz += f * rz
                    cz += fc * rz
                    bxz += f * rx * rz
                    byz += f * ry * rz
                    bzz += f * rz * rz
                if kind[j] == FLUID:
                    nf += 1
            dens[i] = s
            asym[i] = h * np.sqrt(gx * gx + gy * gy + gz * gz)
            grad_c[i, 0] = cx
            grad_c[i, 1] = cy
            b[0, 0] = -bxx
            b[0, 1] = b[1, 0] = -bxy
            b[1, 1] = -byy
            if three:
                grad_c[i, 2] = cz
                b[0, 2] = b[2, 0] = -bxz
                b[1, 2] = b[2, 1] = -byz
                b[2, 2] = -bzz
            _inverse_or_identity(b, lmat[i])
            n_fluid[i] = nf
            moment[i, 0] = -mx
            moment[i, 1] = -my
            if three:
                moment[i, 2] = -mz
    return wk, gk, fk, dens, asym, grad_c, lmat, n_fluid, moment


class Neighbourhood:
    """The relations of one step: positions ``x`` and kinds (owned rows ``0 .. n-1`` first,
    then ghosts), the neighbour CSR of the owned rows, the :class:`Kernel`, and ``geo``, the
    :class:`Geometry` of the positions, computed once here in one pass over the pairs:

    * ``pairs``: the CSR with (W_ij, V_j W'(r)/r, V_j F_ij) per entry (:class:`~sph_petsc.sph.terms.Pairs`),
      read by every pass;
    * ``density``: the kernel sum n_i = W(0) + sum_j W_ij (fluid and wall neighbours);
    * ``asymmetry``: s_i = h |sum_j V_j grad_i W_ij|, 0 in a full lattice and about 0.56
      with a half-empty support (h = 1.2 dx), growing under compression;
      :func:`sph_petsc.sph.boundary.classify` finds the free surface from n and s;
    * ``grad_c``: grad C_i = sum_j V_j grad_i W_ij with the anti-clustering factor
      1 + 0.2 (W_ij / W(dx))^4 of Lind et al. (2012, eq. 22), which separates pairs much
      closer than dx (for :func:`shifting`);
    * ``lmat``: L_i = B_i^-1, B_i = sum_j V_j grad_i W_ij (x) (x_j - x_i) (Bonet & Lok
      1999), with which sum_j V_j (f_j - f_i) L_i grad_i W_ij is exact for linear f;
      where B_i is near-singular (|det| < 1e-3, few neighbours) L_i = I;
    * ``fluid_neighbours``: the number of fluid neighbours of each row;
    * ``moment``: m_i = sum_j V_j F_ij (x_j - x_i), the first moment of the Laplacian's
      pair weights (zero where the support is full and symmetric; :func:`ppe_blocks`).
    """

    def __init__(self, x, kind, n, indptr, indices, kernel):
        # the kinds as Particles holds them (int8; no copy then): one type of Pairs for every
        # caller, so the kernels taking it have one specialisation per dimension
        kind = np.asarray(kind, dtype=np.int8)
        self.x, self.kind, self.n = x, kind, n
        self.indptr, self.indices, self.kernel = indptr, indices, kernel
        k = kernel
        wk, gk, fk, *rest = _geometry(x, kind, n, indptr, indices, k.h, k.alpha, k.vol, k.eta2, k.w_dx)
        self.geo = Geometry(Pairs(x, kind, int(n), indptr, indices, wk, gk, fk, k.vol), *rest)

    @cached_property
    def fluid(self):
        """Owned rows that are fluid (computed once: every stage reads it)."""
        return self.kind[:self.n] == FLUID

    @property
    def csr(self):
        return self.n, self.indptr, self.indices




@njit(cache=True, fastmath=True, error_model="numpy")
def _pressure_acceleration(pr, p, lmat, rho):
    x, kind, n_rows, indptr, indices, gk = pr.x, pr.kind, pr.n_rows, pr.indptr, pr.indices, pr.gk
    dim = x.shape[1]
    out = np.zeros((n_rows, dim))
    for i in range(n_rows):
        if kind[i] == FLUID:
            acc = tm.pressure_acceleration_row(x, indptr, indices, gk, p, lmat, i, rho)
            for a in range(dim):
                out[i, a] = acc[a]
    return out


def pressure_acceleration(nb, p, rho):
    """-(1/rho) grad p_i by the kernel-corrected difference form (Bonet & Lok 1999,
    :func:`sph_petsc.sph.terms.gradient_pair`):

        -(1/rho) grad p_i = -(1/rho) sum_j V_j (p_j - p_i) L_i grad_i W_ij,

    exact for linear pressure fields wherever L_i exists (interior, walls and free
    surface alike), so a hydrostatic field is an exact equilibrium.  Not the seed's
    symmetric eq. (6) (p_i + p_j): where the support is truncated at the free surface that
    gradient does not match the PPE Laplacian, and the projection amplifies the divergence
    there (docs/alternatives.md; tests/test_operators.py).  ``L_i`` is the Neighbourhood's ``lmat``.  Evaluated on fluid rows only.
    """
    return _pressure_acceleration(nb.geo.pairs, p, nb.geo.lmat, rho)


@njit(cache=True, fastmath=True, error_model="numpy")
def _viscous_acceleration(pr, u, nu):
    kind, n_rows, indptr, indices, fk = pr.kind, pr.n_rows, pr.indptr, pr.indices, pr.fk
    dim = u.shape[1]
    out = np.zeros((n_rows, dim))
    for i in range(n_rows):
        if kind[i] == FLUID:
            acc = tm.viscous_row(indptr, indices, fk, u, i, nu)
            for a in range(dim):
                out[i, a] = acc[a]
    return out


def viscous_acceleration(nb, u, nu):
    """nu lap u_i = sum_j V_j nu F_ij (u_j - u_i) on fluid rows (Morris, Fox & Zhu 1997;
    :func:`sph_petsc.sph.terms.viscous_pair`).  Wall particles enter with the velocity of
    :func:`wall_viscous_velocity` (no-slip or free-slip), which the caller puts into ``u``.
    """
    return _viscous_acceleration(nb.geo.pairs, u, nu)


@njit(cache=True, fastmath=True, error_model="numpy")
def _wall_viscous_velocity(x, u, kind, n_rows, indptr, indices, wk, no_slip):
    dim = u.shape[1]
    out = u[:n_rows].copy()
    acc = np.zeros(dim)
    for i in range(n_rows):
        if kind[i] == FLUID:
            continue
        s = 0.0
        acc[:] = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            if kind[j] != FLUID:
                continue
            wgt = wk[k]
            s += wgt
            for d in range(dim):
                acc[d] += wgt * u[j, d]
        if s > 0.0:
            for d in range(dim):
                out[i, d] = 2.0 * u[i, d] - acc[d] / s if no_slip else acc[d] / s
    return out


def wall_viscous_velocity(nb, u, no_slip):
    """The velocity that a wall particle carries in the viscous term (``physics.wall_slip``),
    after Adami, Hu & Adams (2012, J. Comput. Phys. 231:7057, eqs. 22-23).  With the Shepard
    average of the fluid around wall particle w,

        u~_w = sum_f u_f W_wf / sum_f W_wf,

    ``no_slip``:   u_w = 2 u_wall - u~_w.  The wall particle mirrors the nearby fluid about
                   the wall velocity, so that the velocity interpolated at the wall face is
                   u_wall: the no-slip condition sits at the face, not at the wall
                   particles (which stand dx/2 and more behind it).  Giving the wall
                   particles u_wall itself (Morris et al. 1997 without their extrapolation)
                   underestimates the shear, the more so the finer the layer spacing.
    ``free_slip``: u_w = u~_w: the wall carries the fluid's own velocity, so no shear stress
                   acts across the wall (du/dn = 0).

    Wall rows with no fluid neighbour keep their own velocity; fluid rows are returned
    unchanged.  ``u``: owned rows then ghosts (the sum reads ghost fluid); the result has the
    owned rows only, so the caller refreshes the ghosts before the viscous sum.
    """
    return _wall_viscous_velocity(nb.x, u, nb.kind, *nb.csr, nb.geo.pairs.wk, bool(no_slip))


@njit(cache=True, inline="always", fastmath=True, error_model="numpy")
def _inverse_or_identity(b, out):
    """out = b^-1 for a 2x2 or 3x3 matrix, or the identity when |det b| < 1e-3."""
    dim = b.shape[0]
    if dim == 2:
        det = b[0, 0] * b[1, 1] - b[0, 1] * b[1, 0]
    else:
        det = (b[0, 0] * (b[1, 1] * b[2, 2] - b[1, 2] * b[2, 1])
               - b[0, 1] * (b[1, 0] * b[2, 2] - b[1, 2] * b[2, 0])
               + b[0, 2] * (b[1, 0] * b[2, 1] - b[1, 1] * b[2, 0]))
    if abs(det) < 1e-3:
        for a in range(dim):
            for c in range(dim):
                out[a, c] = 1.0 if a == c else 0.0
        return
    if dim == 2:
        out[0, 0] = b[1, 1] / det
        out[0, 1] = -b[0, 1] / det
        out[1, 0] = -b[1, 0] / det
        out[1, 1] = b[0, 0] / det
    else:
        for a in range(3):
            for c in range(3):
                # cofactor of b[c, a], cyclic index form
                a1, a2 = (c + 1) % 3, (c + 2) % 3
                c1, c2 = (a + 1) % 3, (a + 2) % 3
                out[a, c] = (b[a1, c1] * b[a2, c2] - b[a1, c2] * b[a2, c1]) / det


@njit(cache=True, fastmath=True, error_model="numpy")
def _divergence(pr, u, lmat):
    x, n_rows, indptr, indices, gk = pr.x, pr.n_rows, pr.indptr, pr.indices, pr.gk
    three = x.shape[1] == 3
    out = np.zeros(n_rows)
    for i in range(n_rows):
        out[i] = tm.divergence_of(lmat, i, tm.velocity_gradient_row(x, indptr, indices, gk, u, i), three)
    return out


def divergence(nb, u):
    """Kernel-corrected divergence, exact for linear fields (:func:`sph_petsc.sph.terms.divergence_of`):

        div u_i = sum_j V_j (u_j - u_i) . (L_i grad_i W_ij).
    """
    return _divergence(nb.geo.pairs, u, nb.geo.lmat)


@njit(cache=True, fastmath=True, error_model="numpy")
def _wall_rhs(pr, p, rho, force):
    x, kind, n_rows, indptr, indices, fk = pr.x, pr.kind, pr.n_rows, pr.indptr, pr.indices, pr.fk
    three = x.shape[1] == 3
    out = np.zeros(n_rows)
    for i in range(n_rows):
        if kind[i] != WALL:
            continue
        s = 0.0
        xi = tm.point(x, i, three)
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            if tm.laplacian_couples(kind[i], kind[j]):
                s += tm.wall_rhs_pair(force, tm.r_ij(xi, x, j, three), fk[k], rho, p[i], p[j], j, three)
        out[i] = s
    return out


def wall_rhs(nb, p, rho, force):
    """Right-hand side (per unit volume) of the wall rows of the PPE
    (:func:`sph_petsc.sph.terms.wall_rhs_pair`):

        sum_f a_wf (p'_w - p'_f) = sum_f a_wf [rho f . (x_w - x_f) - p_w^n + p_f^n],

    ``force``: one vector for all, or one row per particle.  Returns that sum divided by V
    (``ppe_rows`` multiplies by V) for wall rows, 0 else.
    """
    return _wall_rhs(nb.geo.pairs, p, rho, per_particle(force, len(nb.x)))


def wall_contact(nb, u, r_contact):
    """Remove the velocity of fluid particles toward wall particles closer than r_contact
    (:func:`sph_petsc.sph.terms.wall_contact_row`).  Modifies ``u`` (owned rows) in place;
    returns the number of contacts.
    """
    return _wall_contact(nb.geo.pairs, u, r_contact)


@njit(cache=True, fastmath=True, error_model="numpy")
def _wall_contact(pr, u, r_contact):
    x, kind, n_rows, indptr, indices = pr.x, pr.kind, pr.n_rows, pr.indptr, pr.indices
    three = x.shape[1] == 3
    hits = 0
    rc2 = r_contact * r_contact
    near = np.empty(indptr[n_rows] + 1, dtype=np.int64)
    for i in range(n_rows):
        if kind[i] != FLUID:
            continue
        n_near = 0
        xi = tm.point(x, i, three)
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            r = tm.r_ij(xi, x, j, three)
            if kind[j] == WALL and r[0] * r[0] + r[1] * r[1] + r[2] * r[2] < rc2:
                near[n_near] = j
                n_near += 1
        hits += tm.wall_contact_row(x, u, i, near, n_near)
    return hits


def fluid_contact(nb, u, r_contact, restitution):
    """Velocity change of the fluid-fluid collision model of MPS codes (Lee et al. 2011;
    :func:`sph_petsc.sph.terms.collision_pair`) for each fluid pair closer than r_contact.
    The sum runs Jacobi-style over the velocities before the collision, so the result
    depends neither on the order of the pairs nor on the rank count.  It acts on u_{n+1},
    after the corrector (docs/alternatives.md).  Returns the velocity change of the owned
    rows (fluid rows only).
    """
    return _fluid_contact(nb.geo.pairs, u, r_contact, restitution)


@njit(cache=True, fastmath=True, error_model="numpy")
def _fluid_contact(pr, u, r_contact, restitution):
    x, kind, n_rows, indptr, indices = pr.x, pr.kind, pr.n_rows, pr.indptr, pr.indices
    dim = x.shape[1]
    three = dim == 3
    du = np.zeros((n_rows, dim))
    rc2 = r_contact * r_contact
    c_r = 0.5 * (1.0 + restitution)
    for i in range(n_rows):
        if kind[i] != FLUID:
            continue
        xi = tm.point(x, i, three)
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            if kind[j] != FLUID:
                continue
            r = tm.r_ij(xi, x, j, three)
            r2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2]
            if r2 >= rc2 or r2 == 0.0:
                continue
            approaching, s = tm.collision_pair(u, i, j, r, r2, c_r, three)
            if approaching:
                for d in range(dim):
                    du[i, d] += s * r[d]
    return du


def shifting(nb, u, surface, dt, coeff):
    """Particle shifting displacement dr_i = -A h |u_i| dt grad C_i, tangential on the free
    surface (Lind, Xu, Stansby & Rogers 2012; :func:`sph_petsc.sph.terms.shift_row`).  Fluid
    rows only; grad C is the Neighbourhood's ``grad_c``.
    """
    return _shifting(nb.geo.grad_c, u, nb.kind, surface, nb.n, nb.kernel.h, dt, coeff)


@njit(cache=True, fastmath=True, error_model="numpy")
def _shifting(grad_c, u, kind, surface, n_rows, h, dt, coeff):
    dr = np.zeros((n_rows, grad_c.shape[1]))
    for i in range(n_rows):
        if kind[i] == FLUID:
            tm.shift_row(grad_c, u, i, surface[i], h, dt, coeff, dr)
    return dr


@njit(cache=True, fastmath=True, error_model="numpy")
def _shift_correction(pr, lmat, u, p, dr, correct_p):
    x, kind, n_rows, indptr, indices, gk = pr.x, pr.kind, pr.n_rows, pr.indptr, pr.indices, pr.gk
    dim = x.shape[1]
    du = np.zeros((n_rows, dim))
    dp = np.zeros(n_rows)
    for i in range(n_rows):
        if kind[i] != FLUID:
            continue
        moved = 0.0
        for d in range(dim):
            moved += dr[i, d] * dr[i, d]
        if moved != 0.0:
            tm.shift_correction_row(x, indptr, indices, gk, lmat, u, p, dr, i, correct_p[i], du, dp)
    return du, dp


def shift_correction(nb, u, p, dr, correct_p):
    """First-order Taylor correction of the flow variables of shifted particles
    (:func:`sph_petsc.sph.terms.shift_correction_row`),

        u_i' = u_i + (dr_i . grad) u_i,     p_i' = p_i + dr_i . grad p_i.

    Shifting moves a particle without changing its velocity, i.e. it hands the particle's
    velocity to a place where the flow has another one: an error of |dr| |grad u| per step,
    largest in shear layers and at the corners of structures.  The correction removes its
    first-order part.  ``correct_p`` selects the rows whose pressure is corrected (not the
    free surface, whose p = 0 is a boundary condition).  Returns (du, dp) for the owned rows.
    Off by default (``physics.shifting_correction``; docs/alternatives.md).
    """
    return _shift_correction(nb.geo.pairs, nb.geo.lmat, u, p, dr, correct_p)


def touches(nb, flag):
    """out_i = True when a neighbour j of i (or i itself) has flag_j: e.g. the particles
    whose kernel support reaches a free-surface particle."""
    return _touches(*nb.csr, flag)


@njit(cache=True, fastmath=True, error_model="numpy")
def _touches(n_rows, indptr, indices, flag):
    out = np.zeros(n_rows, dtype=np.bool_)
    for i in range(n_rows):
        if flag[i]:
            out[i] = True
            continue
        for k in range(indptr[i], indptr[i + 1]):
            if flag[indices[k]]:
                out[i] = True
                break
    return out


@njit(cache=True, fastmath=True, error_model="numpy")
def _laplacian(pr, f):
    n_rows, indptr, indices, fk = pr.n_rows, pr.indptr, pr.indices, pr.fk
    out = np.zeros(n_rows)
    for i in range(n_rows):
        s = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            s = tm.laplacian_pair(s, fk[k], f[indices[k]] - f[i])
        out[i] = s
    return out


def laplacian(nb, f):
    """lap f_i = sum_j V_j F_ij (f_j - f_i) (:func:`sph_petsc.sph.terms.laplacian_pair`): the
    operator whose negative the PPE assembles."""
    return _laplacian(nb.geo.pairs, f)


@njit(cache=True, fastmath=True, error_model="numpy")
def _ppe_blocks(pr, lay, rhs_source, moment, grad_ref, with_moment):
    """The kernel of :func:`ppe_blocks` (see there): the writer of
    :mod:`sph_petsc.sph.blocks` fed with the pair coefficients, row by row."""
    kind, n_rows, indptr, indices, fk, vol = pr.kind, pr.n_rows, pr.indptr, pr.indices, pr.fk, pr.vol
    row, own_num, fixed_diag, dirichlet, first, last = lay
    full = fixed_diag > 0.0
    (di, dj, da), (oi, oj, oa), rhs = blocks.allocate(kind, row, full, first, last, n_rows, indptr, indices)
    r_i = 0
    for i in range(n_rows):
        own = own_num[i] - first
        if row[i] < 0:
            if full:
                blocks.identity_row(di, dj, da, rhs, r_i, own, fixed_diag, dirichlet[i])
                r_i += 1
            continue
        st = blocks.row_start(di, oi, r_i)
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            if tm.laplacian_couples(kind[i], kind[j]):
                st = blocks.row_entry(dj, da, oj, oa, st, own, first, last, row[j], tm.laplacian_coefficient(vol, fk[k]),
                                      dirichlet, j)
        known = blocks.row_end(di, dj, da, oi, oj, oa, st, r_i, own)
        fluid_moment = with_moment and kind[i] != WALL
        mg = tm.moment_term(moment, grad_ref, i) if fluid_moment else 0.0
        rhs[r_i] = tm.row_rhs(vol, rhs_source[i], known, mg, fluid_moment)
        r_i += 1
    return (di, dj, da), (oi, oj, oa), rhs


def ppe_blocks(nb, row, dirichlet, rhs_source, first, last, own_num=None, fixed_diag=0.0, grad_ref=None):
    """This rank's rows of A p' = b, A = -V_i lap, symmetric positive definite.

    ``row[j]`` is the global PPE unknown number of local particle j, -1 for a Dirichlet
    particle (free surface: p' = ``dirichlet[j]``) and -2 for a particle outside the
    system (a wall particle with no fluid neighbour), which contributes nothing (zero flux).
    For an unknown row i with pair weight a_ij = V_i V_j F_ij
    (:func:`sph_petsc.sph.terms.laplacian_coefficient`, no wall-wall pairs):

        A_ii = sum_{j unknown or Dirichlet} a_ij,   A_ij = -a_ij  (j unknown),
        b_i  = V_i rhs_source_i + sum_{j Dirichlet} a_ij dirichlet_j.

    ``grad_ref`` (owned rows, optional): the linear-consistency correction of the pair
    Laplacian on fluid rows, b_i -= V_i m_i . grad_ref_i (:func:`sph_petsc.sph.terms.moment_term`).

    ``fixed_diag`` > 0: a row for every owned particle, numbered ``own_num[i]``, the
    prescribed ones identity rows; the rows are returned split as PETSc's MPIAIJ stores
    them, ``(diag, offdiag, rhs)`` (:mod:`sph_petsc.sph.blocks`).
    """
    if own_num is None:
        own_num = row[:nb.n]
    with_moment = grad_ref is not None
    if grad_ref is None:
        grad_ref = np.zeros((nb.n, nb.x.shape[1]))
    lay = Layout(np.asarray(row, dtype=np.int64), np.asarray(own_num, dtype=np.int64), float(fixed_diag),
                 np.asarray(dirichlet, dtype=np.float64), int(first), int(last))
    return _ppe_blocks(nb.geo.pairs, lay, rhs_source, nb.geo.moment, grad_ref, with_moment)


def ppe_rows(nb, row, dirichlet, rhs_source, own_num=None, fixed_diag=0.0, grad_ref=None):
    """The rows of :func:`ppe_blocks` as one local CSR with global column numbers:
    (indptr, cols, vals, rhs), each row sorted by column."""
    (ptr, cols, vals), _, rhs = ppe_blocks(nb, row, dirichlet, rhs_source, 0, np.iinfo(np.int64).max, own_num,
                                           fixed_diag, grad_ref)
    return ptr, cols, vals, rhs

