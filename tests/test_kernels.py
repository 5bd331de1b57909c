"""Cubic spline (seed eq. 2): normalisation and gradient on a lattice, analytic derivative."""

import numpy as np
import pytest

from sph_petsc.sph.kernels import dwdr, normalisation, w


def lattice(dim, dx, m=4):
    ax = np.arange(-m, m + 1) * dx
    return np.stack(np.meshgrid(*([ax] * dim), indexing="ij"), -1).reshape(-1, dim)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("h_ratio", [1.2, 1.3])
def test_normalisation_on_lattice(dim, h_ratio):
    dx = 0.01
    h = h_ratio * dx
    alpha = normalisation(dim, h)
    r = np.sqrt((lattice(dim, dx) ** 2).sum(1))
    total = sum(w(ri, h, alpha) for ri in r) * dx ** dim
    assert abs(total - 1.0) < 5e-3  # a lattice sum: 0.27 % off at worst (3D, h = 1.3 dx)


@pytest.mark.parametrize("dim", [2, 3])
def test_normalisation_integral(dim):
    """int W dV = 1: radial quadrature, 2 pi r dr in 2D, 4 pi r^2 dr in 3D."""
    h = 0.012
    alpha = normalisation(dim, h)
    r = np.linspace(0, 2 * h, 20001)
    shell = 2 * np.pi * r if dim == 2 else 4 * np.pi * r ** 2
    vals = np.array([w(ri, h, alpha) for ri in r]) * shell
    assert abs(np.trapz(vals, r) - 1.0) < 1e-6


@pytest.mark.parametrize("dim", [2, 3])
def test_gradient_moment_is_identity(dim):
    """sum_j V_j (x_j - x_i) (x) grad_i W_ij = I: the kernel gradient reproduces a linear field."""
    dx, h = 0.01, 0.012
    alpha = normalisation(dim, h)
    x = lattice(dim, dx)
    x = x[np.any(x != 0, axis=1)]
    r = np.sqrt((x ** 2).sum(1))
    grad = np.array([dwdr(ri, h, alpha) for ri in r])[:, None] * (-x) / r[:, None]  # grad_i W_ij, x_i = 0
    moment = (x[:, :, None] * grad[:, None, :]).sum(0) * dx ** dim
    assert np.allclose(moment, np.eye(dim), atol=0.02)


@pytest.mark.parametrize("dim", [2, 3])
def test_derivative_matches_finite_difference(dim):
    h = 0.012
    alpha = normalisation(dim, h)
    for r in np.linspace(0.001, 0.0239, 25):
        fd = (w(r + 1e-8, h, alpha) - w(r - 1e-8, h, alpha)) / 2e-8
        assert abs(dwdr(r, h, alpha) - fd) <= 1e-5 * abs(alpha / h) + 1e-6 * abs(fd)
    assert w(2 * h, h, alpha) == 0.0 and dwdr(2 * h, h, alpha) == 0.0
