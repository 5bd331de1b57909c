"""Smoothing kernel: the cubic spline of the seed paper, eq. (2).

    W(r, h) = C/h^D (1 - 3/2 z^2 + 3/4 z^3)     0 <= z < 1
            = C/(4 h^D) (2 - z)^3               1 <= z < 2
            = 0                                 z >= 2,        z = r/h

with C = 10/(7 pi) in 2D and C = 1/pi in 3D (Monaghan & Lattanzio 1985, the M4 B-spline).
The support radius is 2h.  These are Numba scalar functions so that every operator in
:mod:`sph_petsc.sph.operators` inlines them; nothing here knows about particles or MPI.
"""

import math

from numba import njit

SUPPORT = 2.0  # support radius in units of h


def normalisation(dim, h):
    """Return alpha_D = C / h^D for the cubic spline in ``dim`` dimensions."""
    if dim == 2:
        return 10.0 / (7.0 * math.pi * h * h)
    if dim == 3:
        return 1.0 / (math.pi * h ** 3)
    raise ValueError(f"cubic spline defined for dim 2 or 3, not {dim}")


@njit(cache=True, inline="always", fastmath=True, error_model="numpy")
def w(r, h, alpha):
    """Kernel value W(r) for distance ``r``; ``alpha`` = C/h^D from :func:`normalisation`."""
    z = r / h
    if z < 1.0:
        return alpha * (1.0 - 1.5 * z * z + 0.75 * z * z * z)
    if z < 2.0:
        t = 2.0 - z
        return alpha * 0.25 * t * t * t
    return 0.0


@njit(cache=True, inline="always", fastmath=True, error_model="numpy")
def dwdr(r, h, alpha):
    """Radial derivative dW/dr (<= 0).  The gradient is grad_i W_ij = dW/dr * r_ij / |r_ij|."""
    z = r / h
    if z < 1.0:
        return alpha / h * (-3.0 * z + 2.25 * z * z)
    if z < 2.0:
        t = 2.0 - z
        return -alpha / h * 0.75 * t * t
    return 0.0


@njit(cache=True, inline="always", fastmath=True, error_model="numpy")
def w_dwdr(z, alpha, inv_h):
    """(W, dW/dr) at z = r/h in one evaluation, without branches (the pair loops need both,
    and a branch on z < 1 is mispredicted for about a third of the pairs):

        W = alpha (a^3 / 4 - b^3),   dW/dr = (alpha / h) (3 b^2 - 3 a^2 / 4),
        a = max(2 - z, 0),  b = max(1 - z, 0),

    which expands to the two pieces of :func:`w` and :func:`dwdr` on z < 1 and 1 <= z < 2.
    """
    a = max(2.0 - z, 0.0)
    b = max(1.0 - z, 0.0)
    a2 = a * a
    b2 = b * b
    return alpha * (0.25 * a2 * a - b2 * b), alpha * inv_h * (3.0 * b2 - 0.75 * a2)


@njit(cache=True, inline="always", fastmath=True, error_model="numpy")
def brookshaw_factor(r, h, alpha, eta2):
    """F_ij = -2 r dW/dr / (r^2 + eta^2) >= 0, the pair weight of the Laplacian.

    Cleary & Monaghan (1999) / Brookshaw (1985) form, the seed's eq. (15) for constant
    density:  lap f_i = sum_j V_j F_ij (f_j - f_i).  ``eta2`` (= 0.01 h^2) only guards r -> 0.
    """
    return -2.0 * r * dwdr(r, h, alpha) / (r * r + eta2)


class Kernel:
    """The cubic spline (:mod:`sph_petsc.sph.kernels`) at smoothing length h on particles of
    spacing dx: alpha_D, the particle volume V = dx^D, the Laplacian's guard
    eta^2 = 0.01 h^2 (:func:`brookshaw_factor`), W(dx) (the anti-clustering factor of
    :class:`sph_petsc.sph.operators.Neighbourhood`'s ``grad_c``) and the support radius 2h."""

    def __init__(self, dim, dx, h):
        self.dim, self.dx, self.h = dim, dx, h
        self.alpha = normalisation(dim, h)
        self.vol = dx ** dim
        self.eta2 = 0.01 * h * h
        self.w_dx = w(dx, h, self.alpha)
        self.support = SUPPORT * h
