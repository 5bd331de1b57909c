"""SPH operators: pure Numba sums over a neighbour CSR (no MPI, no PETSc).

Notation: ``r_ij = x_i - x_j``, ``r = |r_ij|``, ``grad_i W_ij = dW/dr(r) r_ij / r``,
``V_j = m_j / rho_j`` the particle volume (``dx^D``: the fluid is incompressible and every
particle, fluid or wall, carries the same volume).  Rows ``i`` are the owned particles
``0 .. n_rows-1``; neighbours ``j`` are any local particle (owned or ghost).  Wall particles
take part in the sums with their own state (the wall velocity, and a pressure from the PPE
rows of :func:`wall_rhs`); see :mod:`sph_petsc.sph.boundary` for the wall treatment.

Each function states the discrete formula it evaluates.  The compiled kernels (``_name``)
take plain arrays; the functions that the scheme calls take a :class:`Neighbourhood` (the
positions, kinds and neighbour CSR of one step, with its :class:`Kernel` and the
position-only sums of :class:`Geometry`) and the fields they act on.
"""

from functools import cached_property
from typing import NamedTuple

import numpy as np
from numba import njit, prange

from .boundary import DIRICHLET, EXCLUDED, Row  # noqa: F401  (Row: re-exported)
from ..core.csr import sort_segment
from .kernels import Kernel, brookshaw_factor, dwdr, w, w_dwdr  # noqa: F401  (Kernel, brookshaw_factor: re-exported)
from ..core.particles import FLUID, WALL, Kind, per_particle  # noqa: F401  (Kind: re-exported)
from ..core.threads import chunk, kernel


@njit(cache=True, inline="always", fastmath=True, error_model="numpy")
def _dist2(x, i, j):
    """|x_i - x_j|^2."""
    r2 = 0.0
    for d in range(x.shape[1]):
        t = x[i, d] - x[j, d]
        r2 += t * t
    return r2


class Pairs(NamedTuple):
    """Per neighbour CSR entry k = (i, j), the kernel weights every operator reads."""
    wk: np.ndarray          # W_ij
    gk: np.ndarray          # V_j W'(r_ij) / r_ij: grad_i W_ij V_j = gk r_ij
    fk: np.ndarray          # V_j F_ij (brookshaw_factor), the Laplacian's pair weight


class Geometry(NamedTuple):
    """What the step needs from the positions alone (:func:`geometry`)."""
    pairs: Pairs            # the kernel weights of each pair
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

    * ``pairs``: (W_ij, V_j W'(r)/r, V_j F_ij) per CSR entry, read by every operator below;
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
        self.x, self.kind, self.n = x, kind, n
        self.indptr, self.indices, self.kernel = indptr, indices, kernel
        k = kernel
        wk, gk, fk, *rest = _geometry(x, kind, n, indptr, indices, k.h, k.alpha, k.vol, k.eta2, k.w_dx)
        self.geo = Geometry(Pairs(wk, gk, fk), *rest)

    @cached_property
    def fluid(self):
        """Owned rows that are fluid (computed once: every stage reads it)."""
        return self.kind[:self.n] == FLUID

    @property
    def csr(self):
        return self.n, self.indptr, self.indices


@njit(cache=True, inline="always", fastmath=True, error_model="numpy")
def pressure_acceleration_row(x, p, lmat, i, indptr, indices, gk, rho):
    """-(1/rho) L_i sum_j V_j (p_j - p_i) grad_i W_ij of row i (:func:`pressure_acceleration`),
    as an (x, y, z) tuple (z = 0 in 2D)."""
    three = x.shape[1] == 3
    xi, yi = x[i, 0], x[i, 1]
    zi = x[i, 2] if three else 0.0
    pi = p[i]
    gx = gy = gz = 0.0   # sum_j V_j (p_j - p_i) grad_i W_ij, then L_i times it once
    for k in range(indptr[i], indptr[i + 1]):
        j = indices[k]
        f = (p[j] - pi) * gk[k]
        gx += f * (xi - x[j, 0])
        gy += f * (yi - x[j, 1])
        if three:
            gz += f * (zi - x[j, 2])
    L = lmat[i]
    ax = -(L[0, 0] * gx + L[0, 1] * gy + (L[0, 2] * gz if three else 0.0)) / rho
    ay = -(L[1, 0] * gx + L[1, 1] * gy + (L[1, 2] * gz if three else 0.0)) / rho
    az = -(L[2, 0] * gx + L[2, 1] * gy + L[2, 2] * gz) / rho if three else 0.0
    return ax, ay, az


@njit(cache=True, fastmath=True, error_model="numpy")
def _pressure_acceleration(x, p, kind, lmat, n_rows, indptr, indices, gk, rho):
    dim = x.shape[1]
    out = np.zeros((n_rows, dim))
    for i in range(n_rows):
        if kind[i] == FLUID:
            acc = pressure_acceleration_row(x, p, lmat, i, indptr, indices, gk, rho)
            for a in range(dim):
                out[i, a] = acc[a]
    return out


def pressure_acceleration(nb, p, rho):
    """-(1/rho) grad p_i by the kernel-corrected difference form (Bonet & Lok 1999):

        -(1/rho) grad p_i = -(1/rho) sum_j V_j (p_j - p_i) L_i grad_i W_ij,

    exact for linear pressure fields wherever L_i exists (interior, walls and free
    surface alike), so a hydrostatic field is an exact equilibrium.  Not the seed's
    symmetric eq. (6) (p_i + p_j): where the support is truncated at the free surface that
    gradient does not match the PPE Laplacian, and the projection amplifies the divergence
    there (docs/alternatives.md; tests/test_operators.py).  ``L_i`` is the Neighbourhood's ``lmat``.  Evaluated on fluid rows only.
    """
    return _pressure_acceleration(nb.x, p, nb.kind, nb.geo.lmat, *nb.csr, nb.geo.pairs.gk, rho)


@njit(cache=True, fastmath=True, error_model="numpy")
def _viscous_acceleration(u, kind, n_rows, indptr, indices, fk, nu):
    dim = u.shape[1]
    three = dim == 3
    out = np.zeros((n_rows, dim))
    for i in range(n_rows):
        if kind[i] != FLUID:
            continue
        ux, uy = u[i, 0], u[i, 1]
        uz = u[i, 2] if three else 0.0
        ax = ay = az = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            f = fk[k]
            ax += f * (u[j, 0] - ux)
            ay += f * (u[j, 1] - uy)
            if three:
                az += f * (u[j, 2] - uz)
        out[i, 0] = nu * ax
        out[i, 1] = nu * ay
        if three:
            out[i, 2] = nu * az
    return out


def viscous_acceleration(nb, u, nu):
    """nu lap u_i by the laminar form of Morris, Fox & Zhu (1997):

        nu lap u_i = sum_j V_j nu F_ij (u_j - u_i),   F_ij from :func:`brookshaw_factor`.

    The physical kinematic viscosity enters directly; no artificial viscosity (seed eq. 9,
    DESIGN).  Wall particles enter with the velocity of :func:`wall_viscous_velocity`
    (no-slip or free-slip), which the caller puts into ``u``.
    """
    return _viscous_acceleration(u, nb.kind, *nb.csr, nb.geo.pairs.fk, nu)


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
def _divergence(x, u, lmat, n_rows, indptr, indices, gk):
    dim = x.shape[1]
    three = dim == 3
    out = np.zeros(n_rows)
    for i in range(n_rows):
        xi, yi = x[i, 0], x[i, 1]
        zi = x[i, 2] if three else 0.0
        ux, uy = u[i, 0], u[i, 1]
        uz = u[i, 2] if three else 0.0
        # M_ac = sum_j V_j (u_j - u_i)_a (grad_i W_ij)_c;  div = sum_ac L_ac M_ac
        mxx = mxy = mxz = myx = myy = myz = mzx = mzy = mzz = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            f = gk[k]
            gx = f * (xi - x[j, 0])
            gy = f * (yi - x[j, 1])
            dux = u[j, 0] - ux
            duy = u[j, 1] - uy
            mxx += dux * gx
            mxy += dux * gy
            myx += duy * gx
            myy += duy * gy
            if three:
                gz = f * (zi - x[j, 2])
                duz = u[j, 2] - uz
                mxz += dux * gz
                myz += duy * gz
                mzx += duz * gx
                mzy += duz * gy
                mzz += duz * gz
        L = lmat[i]
        d = L[0, 0] * mxx + L[0, 1] * mxy + L[1, 0] * myx + L[1, 1] * myy
        if three:
            d += L[0, 2] * mxz + L[1, 2] * myz + L[2, 0] * mzx + L[2, 1] * mzy + L[2, 2] * mzz
        out[i] = d
    return out


def divergence(nb, u):
    """Kernel-corrected divergence, exact for linear fields:

        div u_i = sum_j V_j (u_j - u_i) . (L_i grad_i W_ij).

    The seed's eq. (16) as printed is a gradient-type symmetric form; this one is
    consistent in the interior and next to walls and the free surface, and uses the same
    L_i as the pressure gradient, so that div(grad) matches the PPE Laplacian for smooth
    fields.
    """
    return _divergence(nb.x, u, nb.geo.lmat, *nb.csr, nb.geo.pairs.gk)


@njit(cache=True, fastmath=True, error_model="numpy")
def _wall_rhs(x, p, kind, n_rows, indptr, indices, fk, rho, force):
    dim = x.shape[1]
    out = np.zeros(n_rows)
    for i in range(n_rows):
        if kind[i] != WALL:
            continue
        s = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            if kind[j] != FLUID:
                continue
            fr = 0.0
            for d in range(dim):
                fr += force[j, d] * (x[i, d] - x[j, d])
            s += fk[k] * (rho * fr - p[i] + p[j])
        out[i] = s
    return out


def wall_rhs(nb, p, rho, force):
    """Right-hand side (per unit volume) of the wall rows of the PPE.

    A wall particle's pressure is the weighted mean of its fluid neighbours' pressure
    continued by the body force, as in the generalised wall condition of Adami, Hu &
    Adams (2012), but with the Laplacian pair weights a_wf = V^2 F_wf so that the rows are
    symmetric with the fluid rows:

        sum_f a_wf (p_w^{n+1} - p_f^{n+1}) = sum_f a_wf rho f . (x_w - x_f),

    i.e. for the unknown p' = p^{n+1} - p^n

        sum_f a_wf (p'_w - p'_f) = sum_f a_wf [rho f . (x_w - x_f) - p_w^n + p_f^n].

    Not clipped at zero: a wall above the water line takes the (negative) hydrostatic
    continuation, which the corrected gradient needs to see a linear field.

    f is the body force of the fluid particle f (``force``: one vector for all, or one row per
    particle): in a rotating tank it varies in space, and the fluid's own (with its Coriolis
    term) is the one its pressure gradient balances.

    Returns that sum divided by V (``ppe_rows`` multiplies by V) for wall rows, 0 else.
    """
    return _wall_rhs(nb.x, p, nb.kind, *nb.csr, nb.geo.pairs.fk, rho, per_particle(force, len(nb.x)))



def wall_contact(nb, u, r_contact):
    """Remove the velocity of fluid particles toward wall particles closer than r_contact.

    For each fluid-wall pair with r_ij < r_contact and (u_i . n) < 0, n = r_ij / r, the
    normal component is cancelled: u_i -= (u_i . n) n.  It is the collision model of MPS
    codes (e.g. Lee et al. 2011) used as a guard: a free-surface particle has p = 0 and
    cannot build the pressure that keeps other fluid away from a wall, so at the meniscus
    nothing else stops it.  At rest fluid-wall distances are >= dx, and r_contact (default
    0.9 dx) never acts there.  Modifies ``u`` (owned rows) in place; returns the number of
    contacts.
    """
    return _wall_contact(nb.x, u, nb.kind, *nb.csr, r_contact)


@njit(cache=True, fastmath=True, error_model="numpy")
def _wall_contact(x, u, kind, n_rows, indptr, indices, r_contact):
    dim = x.shape[1]
    hits = 0
    rc2 = r_contact * r_contact
    for i in range(n_rows):
        if kind[i] != FLUID:
            continue
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            if kind[j] != WALL:
                continue
            r2 = _dist2(x, i, j)
            if r2 >= rc2:
                continue
            r = np.sqrt(r2)
            un = 0.0
            for d in range(dim):
                un += u[i, d] * (x[i, d] - x[j, d]) / r
            if un < 0.0:
                for d in range(dim):
                    u[i, d] -= un * (x[i, d] - x[j, d]) / r
                hits += 1
    return hits


def fluid_contact(nb, u, r_contact, restitution):
    """Velocity change of the fluid-fluid collision model of MPS codes (Lee et al. 2011).

    For each fluid pair closer than r_contact that is approaching, (u_i - u_j) . n < 0
    with n = r_ij / r, particle i receives du_i = -(1 + e)/2 ((u_i - u_j) . n) n, e the
    restitution coefficient: the pair's normal relative velocity is reversed and scaled
    by e, and the pair's momentum is kept (particle j gets the opposite change on its
    own row).  The sum runs Jacobi-style over the velocities before the collision, so
    the result depends neither on the order of the pairs nor on the rank count.

    Why: a free-surface particle carries the Dirichlet value p = 0, so no pressure keeps
    two surface particles apart, and where the surface climbs a wall they pile up; this
    guard is what stops that.  At rest no pair is closer than dx, and it never acts.
    It acts on u_{n+1}, after the corrector (docs/alternatives.md).
    Returns the velocity change of the owned rows (fluid rows only).
    """
    return _fluid_contact(nb.x, u, nb.kind, *nb.csr, r_contact, restitution)


@njit(cache=True, fastmath=True, error_model="numpy")
def _fluid_contact(x, u, kind, n_rows, indptr, indices, r_contact, restitution):
    dim = x.shape[1]
    du = np.zeros((n_rows, dim))
    rc2 = r_contact * r_contact
    c = 0.5 * (1.0 + restitution)
    for i in range(n_rows):
        if kind[i] != FLUID:
            continue
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            if kind[j] != FLUID:
                continue
            r2 = _dist2(x, i, j)
            if r2 >= rc2 or r2 == 0.0:
                continue
            r = np.sqrt(r2)
            vn = 0.0
            for d in range(dim):
                vn += (u[i, d] - u[j, d]) * (x[i, d] - x[j, d]) / r
            if vn < 0.0:
                for d in range(dim):
                    du[i, d] -= c * vn * (x[i, d] - x[j, d]) / r
    return du


def shifting(nb, u, surface, dt, coeff):
    """Particle shifting displacement (Lind, Xu, Stansby & Rogers 2012):

        dr_i = -D grad C_i,   D = A h |u_i| dt,

    which moves particles down the gradient of the particle concentration C and so keeps
    the distribution regular (the divergence-free projection alone lets it cluster).  On
    free-surface particles only the tangential part is kept, dr -= (dr . n) n with
    n = -grad C / |grad C|, so the surface does not diffuse.  Fluid rows only; grad C is the
    Neighbourhood's ``grad_c``.
    """
    return _shifting(nb.geo.grad_c, u, nb.kind, surface, nb.n, nb.kernel.h, dt, coeff)


@njit(cache=True, inline="always", fastmath=True, error_model="numpy")
def shift_row(grad_c, u, i, surface_i, h, dt, coeff, dr):
    """dr_i of :func:`shifting` for one fluid row i (written into ``dr[i]``)."""
    dim = grad_c.shape[1]
    speed = 0.0
    g2 = 0.0
    for d in range(dim):
        speed += u[i, d] * u[i, d]
        g2 += grad_c[i, d] * grad_c[i, d]
    diff = coeff * h * np.sqrt(speed) * dt
    for d in range(dim):
        dr[i, d] = -diff * grad_c[i, d]
    if surface_i and g2 > 0.0:
        dn = 0.0
        for d in range(dim):
            dn += dr[i, d] * grad_c[i, d]
        for d in range(dim):
            dr[i, d] -= dn * grad_c[i, d] / g2


@njit(cache=True, fastmath=True, error_model="numpy")
def _shifting(grad_c, u, kind, surface, n_rows, h, dt, coeff):
    dr = np.zeros((n_rows, grad_c.shape[1]))
    for i in range(n_rows):
        if kind[i] == FLUID:
            shift_row(grad_c, u, i, surface[i], h, dt, coeff, dr)
    return dr


@njit(cache=True, fastmath=True, error_model="numpy")
def _shift_correction(x, u, p, kind, lmat, dr, correct_p, n_rows, indptr, indices, gk):
    dim = x.shape[1]
    du = np.zeros((n_rows, dim))
    dp = np.zeros(n_rows)
    gu = np.zeros((dim, dim))
    gp = np.zeros(dim)
    for i in range(n_rows):
        if kind[i] != FLUID:
            continue
        moved = 0.0
        for d in range(dim):
            moved += dr[i, d] * dr[i, d]
        if moved == 0.0:
            continue
        gu[:] = 0.0   # G_ac = sum_j V_j (u_j - u_i)_a (grad_i W_ij)_c, likewise for p
        gp[:] = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            f = gk[k]
            dpj = p[j] - p[i]
            for c in range(dim):
                t = f * (x[i, c] - x[j, c])
                gp[c] += dpj * t
                for a in range(dim):
                    gu[a, c] += (u[j, a] - u[i, a]) * t
        for c in range(dim):   # (L_i^T dr)_e = sum_c dr_c L_ce, then dot with G rows
            s = 0.0
            for e in range(dim):
                s += dr[i, e] * lmat[i, e, c]
            if correct_p[i]:
                dp[i] += s * gp[c]
            for a in range(dim):
                du[i, a] += s * gu[a, c]
    return du, dp


def shift_correction(nb, u, p, dr, correct_p):
    """First-order Taylor correction of the flow variables of shifted particles
    (Lind, Xu, Stansby & Rogers 2012, eq. 23; Xu, Stansby & Laurence 2009):

        u_i' = u_i + (dr_i . grad) u_i,     p_i' = p_i + dr_i . grad p_i,

    with the kernel-corrected gradients of :func:`pressure_acceleration`
    (grad f_i = L_i sum_j V_j (f_j - f_i) grad_i W_ij, over fluid and wall neighbours).
    Shifting moves a particle without changing its velocity, i.e. it hands the particle's
    velocity to a place where the flow has another one: an error of |dr| |grad u| per step,
    largest in shear layers and at the corners of structures.  The correction removes its
    first-order part.  ``correct_p`` selects the rows whose pressure is corrected (not the
    free surface, whose p = 0 is a boundary condition).  Returns (du, dp) for the owned rows.
    Off by default (``physics.shifting_correction``; docs/alternatives.md).
    """
    return _shift_correction(nb.x, u, p, nb.kind, nb.geo.lmat, dr, correct_p, *nb.csr, nb.geo.pairs.gk)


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
def _laplacian(f, n_rows, indptr, indices, fk):
    out = np.zeros(n_rows)
    for i in range(n_rows):
        s = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            s += fk[k] * (f[indices[k]] - f[i])
        out[i] = s
    return out


def laplacian(nb, f):
    """lap f_i = sum_j V_j F_ij (f_j - f_i): the operator whose negative the PPE assembles."""
    return _laplacian(f, *nb.csr, nb.geo.pairs.fk)


@njit(cache=True, inline="always")
def _block_sizes(kind, row, n_rows, indptr, indices, full, first, last):
    """Row pointers of the PPE's diagonal and off-diagonal blocks (the exact sizes, from
    integers only): a row per unknown (per owned particle if ``full``), the diagonal and
    one entry per unknown neighbour, no wall-wall pairs.  Returns (n_rows_of_A, di, oi)."""
    n_unknown = 0
    for i in range(n_rows):
        if row[i] >= 0 or full:
            n_unknown += 1
    di = np.zeros(n_unknown + 1, dtype=np.int32)
    oi = np.zeros(n_unknown + 1, dtype=np.int32)
    r_i = 0
    for i in range(n_rows):
        nd, no = 1, 0
        if row[i] >= 0:
            wall_i = kind[i] == WALL
            for k in range(indptr[i], indptr[i + 1]):
                j = indices[k]
                c = row[j]
                if c >= 0 and not (wall_i and kind[j] == WALL):
                    if first <= c < last:
                        nd += 1
                    else:
                        no += 1
        elif not full:
            continue
        di[r_i + 1] = di[r_i] + nd
        oi[r_i + 1] = oi[r_i] + no
        r_i += 1
    return n_unknown, di, oi


@njit(cache=True, fastmath=True, error_model="numpy")
def _ppe_blocks(x, kind, row, own_num, fixed_diag, dirichlet, rhs_source, n_rows, indptr, indices, fk, vol,
                grad_ref, first, last):
    """The kernel of :func:`ppe_blocks` (see there): a counting pass (integers only) for
    the exact sizes, then one pass that writes both blocks and the right-hand side."""
    dim = x.shape[1]
    consistent = grad_ref.shape[0] == n_rows
    full = fixed_diag > 0.0
    n_unknown, di, oi = _block_sizes(kind, row, n_rows, indptr, indices, full, first, last)
    dj = np.empty(di[n_unknown], dtype=np.int32)
    da = np.empty(di[n_unknown])
    oj = np.empty(oi[n_unknown], dtype=np.int32)
    oa = np.empty(oi[n_unknown])
    rhs = np.empty(n_unknown)
    r_i = 0
    for i in range(n_rows):
        pd = di[r_i]
        if row[i] < 0:
            if full:   # a prescribed value as an identity row scaled like the others
                dj[pd] = own_num[i] - first
                da[pd] = fixed_diag
                rhs[r_i] = fixed_diag * dirichlet[i]
                r_i += 1
            continue
        dj[pd] = own_num[i] - first
        md, mo = pd + 1, oi[r_i]
        wall_i = kind[i] == WALL
        diag = 0.0
        b = vol * rhs_source[i]
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            c = row[j]
            if c == EXCLUDED or (wall_i and kind[j] == WALL):
                continue
            a = vol * fk[k]
            diag += a
            if consistent and not wall_i:   # - a_ij (x_j - x_i) . grad p_i
                for d in range(dim):
                    b -= a * (x[j, d] - x[i, d]) * grad_ref[i, d]
            if c >= 0:
                if first <= c < last:
                    dj[md] = c - first
                    da[md] = -a
                    md += 1
                else:
                    oj[mo] = c
                    oa[mo] = -a
                    mo += 1
            else:
                b += a * dirichlet[j]
        da[pd] = diag
        rhs[r_i] = b
        sort_segment(dj, da, pd, md)
        sort_segment(oj, oa, oi[r_i], mo)
        r_i += 1
    return (di, dj, da), (oi, oj, oa), rhs


def ppe_blocks(nb, row, dirichlet, rhs_source, first, last, own_num=None, fixed_diag=0.0, grad_ref=None):
    """This rank's rows of A p' = b, A = -V_i lap, symmetric positive definite.

    ``row[j]`` is the global PPE unknown number of local particle j, -1 for a Dirichlet
    particle (free surface: p' = ``dirichlet[j]``) and -2 for a particle outside the
    system (a wall particle with no fluid neighbour), which contributes nothing (zero flux).
    For an unknown row i with pair weight a_ij = V_i V_j F_ij:

        A_ii = sum_{j unknown or Dirichlet} a_ij,   A_ij = -a_ij  (j unknown),
        b_i  = V_i rhs_source_i + sum_{j Dirichlet} a_ij dirichlet_j.

    a_ij = a_ji bit for bit (it depends on |r_ij| and the product V_i V_j only), so A is
    symmetric across ranks; every row with a Dirichlet neighbour is strictly diagonally
    dominant, which makes A positive definite on every component that touches the surface.
    Each row is sorted by column.

    ``grad_ref`` (fluid rows, optional): the linear-consistency correction of the pair
    Laplacian, b_i -= sum_j a_ij (x_j - x_i) . grad_ref_i.  For a linear field
    sum_j a_ij (p_i - p_j) = -m_i . grad p with the first moment m_i = sum_j a_ij (x_j - x_i),
    which vanishes only where the support is full and symmetric; at the free surface and
    next to walls it does not, and the pair Laplacian of a hydrostatic field is not zero
    there.  With the gradient of the last pressure as grad_ref, A p = b is satisfied by
    that pressure whenever it is linear: a hydrostatic field is an exact solution (a
    deferred correction: the implicit part stays the symmetric pair form, so CG applies).
    Schwaiger (2008, Int. J. Numer. Meth. Eng. 75:647) and Fatehi & Manzari (2011, Comput.
    Math. Appl. 61:482) derive the corrected Laplacian with the same moment term.

    With ``fixed_diag`` > 0 every owned particle gets a row, numbered ``own_num[i]``: a
    Dirichlet or excluded particle the identity row ``fixed_diag * p'_i = fixed_diag *
    dirichlet[i]`` (still symmetric positive definite, and decoupled from the rest).  The
    system then has one row per owned particle, so its size changes only when particles
    migrate, and a preconditioner can be reused from step to step.  A wall row couples to fluid particles only
    (no wall-wall pairs): it is the symmetric, implicit form of a wall pressure
    extrapolated from the fluid, see :func:`wall_rhs`.

    The rows are returned split as PETSc's MPIAIJ stores them: the "diagonal" block
    (columns this rank owns, [first, last), numbered from 0) and the "off-diagonal"
    block (global columns), each as (indptr, cols, vals) with int32 indices, every row
    sorted by column, and the right-hand side: ``(diag, offdiag, rhs)``.
    """
    if own_num is None:
        own_num = row[:nb.n]
    if grad_ref is None:
        grad_ref = np.zeros((0, nb.x.shape[1]))
    return _ppe_blocks(nb.x, nb.kind, row, own_num, float(fixed_diag), dirichlet, rhs_source, *nb.csr,
                       nb.geo.pairs.fk, nb.kernel.vol, grad_ref, int(first), int(last))


def ppe_rows(nb, row, dirichlet, rhs_source, own_num=None, fixed_diag=0.0, grad_ref=None):
    """The rows of :func:`ppe_blocks` as one local CSR with global column numbers:
    (indptr, cols, vals, rhs), each row sorted by column."""
    (ptr, cols, vals), _, rhs = ppe_blocks(nb, row, dirichlet, rhs_source, 0, np.iinfo(np.int64).max, own_num,
                                           fixed_diag, grad_ref)
    return ptr, cols, vals, rhs

