"""The step's passes over the pairs, one compiled pass per stage (no MPI, no PETSc).

A stage of :class:`sph_petsc.physics.scheme.SMACScheme` needs several sums over the same
neighbour rows: the predictor the viscous term and the gradient of p_n, the PPE the
divergence of u*, the wall rows' right-hand side, the surface test of the density
relaxation and the matrix entries, the guards the collision, the wall contact and the
shift.  Each sum is defined, with its formula and reference, by one reference operator
of :mod:`sph_petsc.sph.operators`; here each stage evaluates its sums in **one** loop over a
row's neighbours, so that the pairs' data are read once per stage instead of once per
operator.  The formulas are the operators' own, term for term; ``tests/test_fused.py``
checks every stage against the composition of the reference operators.

Between two stages there is a halo update (the next stage reads the previous one's
result on the ghosts), so this is the fewest passes the data dependencies allow:
geometry (:func:`sph_petsc.sph.operators.geometry`), the wall velocity, the predictor, the PPE
system, the corrector, the guards.
"""

import numpy as np
from numba import njit, prange

from .boundary import DIRICHLET, EXCLUDED
from ..core.csr import sort_segment
from .operators import _block_sizes, pressure_acceleration_row, shift_row
from ..core.particles import FLUID, WALL
from ..core.threads import chunk, kernel


@kernel(cache=True, fastmath=True, error_model="numpy")
def predict(x, u, u_visc, p, kind, lmat, n_rows, indptr, indices, gk, fk, nu, rho, force, dt, consistent, n_chunks):
    """u* and G p_n on the owned rows, one pass:

    * ``nu lap u_i``: :func:`~sph_petsc.sph.operators.viscous_acceleration` on ``u_visc``
      (the walls carrying the velocity of
      :func:`~sph_petsc.sph.operators.wall_viscous_velocity`); skipped when ``nu`` = 0;
    * ``G p_i = L_i sum_j V_j (p_j - p_i) grad_i W_ij``:
      :func:`~sph_petsc.sph.operators.pressure_acceleration` times -rho;
    * fluid: u*_i = u_i + dt (nu lap u_i + f_i), and - dt G p_i / rho in the increment form;
      walls: u*_i = u_i + dt f_i in the consistent form (the body force in the source,
      :mod:`sph_petsc.physics.scheme`), else u_i.

    ``force``: the body force per particle, (len(x), dim) (:mod:`sph_petsc.physics.motion`).

    Returns (u*, G p): u* with room for the ghost rows (``len(x)`` rows; the ghosts are the
    halo's to fill), G p on the owned rows (zero on walls).
    """
    dim = x.shape[1]
    three = dim == 3
    u_star = np.empty((x.shape[0], dim))
    grad_p = np.zeros((n_rows, dim))
    viscous = nu > 0.0
    for ch in prange(n_chunks):
        lo, hi = chunk(ch, n_chunks, n_rows)
        for i in range(lo, hi):
            if kind[i] != FLUID:
                for a in range(dim):
                    u_star[i, a] = u[i, a] + dt * force[i, a] if consistent else u[i, a]
                continue
            xi, yi = x[i, 0], x[i, 1]
            zi = x[i, 2] if three else 0.0
            pi = p[i]
            vx, vy = u_visc[i, 0], u_visc[i, 1]
            vz = u_visc[i, 2] if three else 0.0
            gx = gy = gz = 0.0   # sum_j V_j (p_j - p_i) grad_i W_ij
            ax = ay = az = 0.0   # sum_j V_j F_ij (u_j - u_i)
            for k in range(indptr[i], indptr[i + 1]):
                j = indices[k]
                g = (p[j] - pi) * gk[k]
                gx += g * (xi - x[j, 0])
                gy += g * (yi - x[j, 1])
                if three:
                    gz += g * (zi - x[j, 2])
                if viscous:
                    f = fk[k]
                    ax += f * (u_visc[j, 0] - vx)
                    ay += f * (u_visc[j, 1] - vy)
                    if three:
                        az += f * (u_visc[j, 2] - vz)
            acc = (ax, ay, az)
            for a in range(dim):
                gp = lmat[i, a, 0] * gx + lmat[i, a, 1] * gy + (lmat[i, a, 2] * gz if three else 0.0)
                grad_p[i, a] = gp
                s = (nu * acc[a] if viscous else 0.0) + force[i, a]
                if not consistent:
                    s = -gp / rho + s
                u_star[i, a] = u[i, a] + dt * s
    return u_star, grad_p


@kernel(cache=True, fastmath=True, error_model="numpy")
def ppe_system(x, u_star, p_ref, kind, row, own_num, fixed_diag, dirichlet, lmat, density, moment, grad_p,
               n_rows, indptr, indices, gk, fk, vol, rho, dt, relax_rate, band, n0, force, first, last, n_chunks):
    """The PPE's rows, split as MPIAIJ stores them, and their right-hand side, in one pass.

    The matrix and the Dirichlet and moment terms are those of
    :func:`sph_petsc.sph.operators.ppe_blocks`; the source of an unknown row i is

    * fluid: -(rho/dt) div u*_i (:func:`~sph_petsc.sph.operators.divergence`), less
      (rho/dt) r (1 - n_i/n_0)_band for the density relaxation at ``relax_rate`` r = 1/tau
      where no neighbour (nor i) is a free-surface particle (``physics.density_relaxation_time``);
    * wall: :func:`~sph_petsc.sph.operators.wall_rhs` with the wall pressure ``p_ref`` and each
      fluid neighbour's body force ``force[j]`` ((len(x), dim)).

    ``grad_p`` (fluid rows, or 0 rows): the moment correction -V_i m_i . grad_p_i.
    Returns ((di, dj, da), (oi, oj, oa), rhs).
    """
    dim = x.shape[1]
    three = dim == 3
    consistent = grad_p.shape[0] == n_rows
    full = fixed_diag > 0.0
    relax = relax_rate > 0.0
    n_unknown, di, oi = _block_sizes(kind, row, n_rows, indptr, indices, full, first, last)
    dj = np.empty(di[n_unknown], dtype=np.int32)
    da = np.empty(di[n_unknown])
    oj = np.empty(oi[n_unknown], dtype=np.int32)
    oa = np.empty(oi[n_unknown])
    rhs = np.empty(n_unknown)
    r_first = np.zeros(n_chunks + 1, dtype=np.int64)   # the first unknown row of each chunk
    for ch in range(n_chunks):
        lo, hi = chunk(ch, n_chunks, n_rows)
        r_first[ch + 1] = r_first[ch]
        for i in range(lo, hi):
            if row[i] >= 0 or full:
                r_first[ch + 1] += 1
    for ch in prange(n_chunks):
        lo, hi = chunk(ch, n_chunks, n_rows)
        r_i = r_first[ch]
        for i in range(lo, hi):
            pd = di[r_i]
            own = own_num[i] - first
            if row[i] < 0:
                if full:   # a prescribed value as an identity row scaled like the others
                    dj[pd] = own
                    da[pd] = fixed_diag
                    rhs[r_i] = fixed_diag * dirichlet[i]
                    r_i += 1
                continue
            wall_i = kind[i] == WALL
            xi, yi = x[i, 0], x[i, 1]
            zi = x[i, 2] if three else 0.0
            ux, uy = u_star[i, 0], u_star[i, 1]
            uz = u_star[i, 2] if three else 0.0
            mxx = mxy = mxz = myx = myy = myz = mzx = mzy = mzz = 0.0   # divergence tensor
            wsum = 0.0          # the wall row's source
            bd = 0.0            # sum over Dirichlet neighbours of a_ij dirichlet_j
            touches = False     # a free-surface neighbour
            diag = 0.0
            slot = -1           # where the diagonal goes among the diagonal block's columns
            md, mo = pd, oi[r_i]
            prev_d, prev_o = -1, -1
            unsorted_d = unsorted_o = False
            for k in range(indptr[i], indptr[i + 1]):
                j = indices[k]
                c = row[j]
                rx = xi - x[j, 0]
                ry = yi - x[j, 1]
                rz = zi - x[j, 2] if three else 0.0
                if wall_i:
                    if kind[j] != FLUID:
                        continue   # no wall-wall coupling, and excluded walls are dry
                    fr = force[j, 0] * rx + force[j, 1] * ry + (force[j, 2] * rz if three else 0.0)
                    wsum += fk[k] * (rho * fr - p_ref[i] + p_ref[j])
                else:
                    g = gk[k]
                    gx, gy = g * rx, g * ry
                    dux = u_star[j, 0] - ux
                    duy = u_star[j, 1] - uy
                    mxx += dux * gx
                    mxy += dux * gy
                    myx += duy * gx
                    myy += duy * gy
                    if three:
                        gz = g * rz
                        duz = u_star[j, 2] - uz
                        mxz += dux * gz
                        myz += duy * gz
                        mzx += duz * gx
                        mzy += duz * gy
                        mzz += duz * gz
                    touches = touches or c == DIRICHLET
                    if c == EXCLUDED:
                        continue
                a = vol * fk[k]
                diag += a
                if c >= 0:
                    if first <= c < last:
                        cl = c - first
                        if slot < 0 and cl > own:
                            slot = md
                            md += 1
                        unsorted_d = unsorted_d or cl < prev_d
                        prev_d = cl
                        dj[md] = cl
                        da[md] = -a
                        md += 1
                    else:
                        unsorted_o = unsorted_o or c < prev_o
                        prev_o = c
                        oj[mo] = c
                        oa[mo] = -a
                        mo += 1
                else:
                    bd += a * dirichlet[j]
            if slot < 0:
                slot = md
                md += 1
            dj[slot] = own
            da[slot] = diag
            if unsorted_d:
                sort_segment(dj, da, pd, md)
            if unsorted_o:
                sort_segment(oj, oa, oi[r_i], mo)
            if wall_i:
                src = wsum
            else:
                L = lmat[i]
                div = L[0, 0] * mxx + L[0, 1] * mxy + L[1, 0] * myx + L[1, 1] * myy
                if three:
                    div += L[0, 2] * mxz + L[1, 2] * myz + L[2, 0] * mzx + L[2, 1] * mzy + L[2, 2] * mzz
                src = -(rho / dt) * div
                if relax and not touches:
                    dev = 1.0 - density[i] / n0
                    dev = np.sign(dev) * max(abs(dev) - band, 0.0)
                    src -= rho * relax_rate / dt * dev   # alpha = dt / tau (sph_petsc.physics.scheme)
            b = vol * src + bd
            if consistent and not wall_i:
                mg = 0.0
                for d in range(dim):
                    mg += moment[i, d] * grad_p[i, d]
                b -= vol * mg
            rhs[r_i] = b
            r_i += 1
    return (di, dj, da), (oi, oj, oa), rhs


@kernel(cache=True, fastmath=True, error_model="numpy")
def correct(x, p, kind, lmat, n_rows, indptr, indices, gk, rho, dt, u_star, n_chunks):
    """u_{n+1} = u*_i - (dt/rho) G p_i on fluid rows (G of
    :func:`~sph_petsc.sph.operators.pressure_acceleration`), 0 on walls (at rest); with room
    for the ghost rows (the halo's to fill)."""
    dim = x.shape[1]
    out = np.empty((x.shape[0], dim))
    for ch in prange(n_chunks):
        lo, hi = chunk(ch, n_chunks, n_rows)
        for i in range(lo, hi):
            if kind[i] != FLUID:
                for a in range(dim):
                    out[i, a] = 0.0
                continue
            acc = pressure_acceleration_row(x, p, lmat, i, indptr, indices, gk, rho)
            for a in range(dim):
                out[i, a] = u_star[i, a] + dt * acc[a]
    return out


@njit(cache=True, inline="always", fastmath=True, error_model="numpy")
def _wall_contact_row(x, v, i, near, n_near):
    """:func:`~sph_petsc.sph.operators.wall_contact` on row i of ``v``, over the wall
    particles ``near[:n_near]`` closer than the contact radius; returns the contacts."""
    dim = x.shape[1]
    hits = 0
    for m in range(n_near):
        j = near[m]
        r2 = 0.0
        for d in range(dim):
            t = x[i, d] - x[j, d]
            r2 += t * t
        r = np.sqrt(r2)
        un = 0.0
        for d in range(dim):
            un += v[i, d] * (x[i, d] - x[j, d]) / r
        if un < 0.0:
            for d in range(dim):
                v[i, d] -= un * (x[i, d] - x[j, d]) / r
            hits += 1
    return hits


@kernel(cache=True, fastmath=True, error_model="numpy")
def guards_and_shift(x, u, kind, surface, grad_c, n_rows, indptr, indices, r_fluid, restitution, r_wall, h, dt,
                     shifting, n_chunks):
    """The guards on u_{n+1} and the shift, row by row, in the order of the reference
    operators: the fluid-fluid collision (:func:`~sph_petsc.sph.operators.fluid_contact`, on
    the velocities before any collision, ``r_fluid`` > 0), the wall contact on the velocity
    (:func:`~sph_petsc.sph.operators.wall_contact`, ``r_wall`` > 0), the shift
    (:func:`~sph_petsc.sph.operators.shifting` with the guarded velocity, ``shifting`` > 0) and
    the wall contact on the shift.  One pass over a row's neighbours finds the close
    fluid pairs and the close walls; the wall contacts then visit those walls only.

    Returns (u, dr, collisions, wall contacts): u and dr on the owned rows (dr has 0 rows
    without shifting), the rows the collision changed, and the velocity's wall contacts.
    """
    dim = x.shape[1]
    three = dim == 3
    out = np.empty((n_rows, dim))
    dr = np.zeros((n_rows if shifting > 0.0 else 0, dim))
    rf2 = r_fluid * r_fluid
    rw2 = r_wall * r_wall
    r_max2 = max(rf2, rw2)
    c_r = 0.5 * (1.0 + restitution)   # the collision's momentum factor
    collisions = np.zeros(n_chunks, dtype=np.int64)
    contacts = np.zeros(n_chunks, dtype=np.int64)
    for ch in prange(n_chunks):
        lo, hi = chunk(ch, n_chunks, n_rows)
        near = np.empty(64, dtype=np.int64)   # the close walls of one row (grown if needed)
        for i in range(lo, hi):
            for a in range(dim):
                out[i, a] = u[i, a]
            if kind[i] != FLUID:
                continue
            xi, yi = x[i, 0], x[i, 1]
            zi = x[i, 2] if three else 0.0
            n_near = 0
            hit = False
            for k in range(indptr[i], indptr[i + 1]):
                j = indices[k]
                rx = xi - x[j, 0]
                ry = yi - x[j, 1]
                rz = zi - x[j, 2] if three else 0.0
                r2 = rx * rx + ry * ry + rz * rz
                if r2 >= r_max2:
                    continue
                if kind[j] == FLUID:
                    if r2 >= rf2 or r2 == 0.0:
                        continue
                    r = np.sqrt(r2)
                    vn = ((u[i, 0] - u[j, 0]) * rx + (u[i, 1] - u[j, 1]) * ry) / r
                    if three:
                        vn += (u[i, 2] - u[j, 2]) * rz / r
                    if vn < 0.0:
                        s = -c_r * vn / r
                        out[i, 0] += s * rx
                        out[i, 1] += s * ry
                        if three:
                            out[i, 2] += s * rz
                        hit = True
                elif r2 < rw2:
                    if n_near == len(near):
                        grown = np.empty(2 * len(near), dtype=np.int64)
                        grown[:n_near] = near
                        near = grown
                    near[n_near] = j
                    n_near += 1
            if hit:
                collisions[ch] += 1
            if r_wall > 0.0:
                contacts[ch] += _wall_contact_row(x, out, i, near, n_near)
            if shifting > 0.0:
                shift_row(grad_c, out, i, surface[i], h, dt, shifting, dr)
                if r_wall > 0.0:
                    _wall_contact_row(x, dr, i, near, n_near)
    return out, dr, collisions.sum(), contacts.sum()
