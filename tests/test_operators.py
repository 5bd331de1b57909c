"""SPH operators against exact results on lattices: divergence, gradient, Laplacian, PPE."""

import numpy as np
import pytest

from sph_petsc.sph import operators as op
from sph_petsc.sph.neighbors import neighbour_lists

DX, H = 0.01, 0.012


def block(dim, n=12, jitter=0.0, seed=0):
    """A lattice block [0, n dx]^D (free surface all round), optionally jittered."""
    ax = (np.arange(n) + 0.5) * DX
    x = np.stack(np.meshgrid(*([ax] * dim), indexing="ij"), -1).reshape(-1, dim)
    if jitter:
        x = x + np.random.default_rng(seed).uniform(-jitter, jitter, x.shape) * DX
    return x


def build(x, kind=None):
    """The Neighbourhood of every particle of ``x`` (all rows, no ghosts); all fluid by default."""
    n = len(x)
    ip, ind = neighbour_lists(x, n, 2 * H, np.arange(n))
    kind = np.zeros(n, dtype=np.int8) if kind is None else kind
    return op.Neighbourhood(x, kind, n, ip, ind, op.Kernel(x.shape[1], DX, H))


def interior(x, n=12, margin=2.5):
    return np.all((x > margin * DX) & (x < (n - margin) * DX), axis=1)


def test_neighbour_lists_match_brute_force():
    x = block(2, 9, jitter=0.3)
    nb = build(x)
    n, ip, ind = nb.csr
    d = np.sqrt(((x[:, None] - x[None]) ** 2).sum(-1))
    for i in range(n):
        expect = set(np.nonzero((d[i] < 2 * H) & (np.arange(n) != i))[0])
        assert set(ind[ip[i]:ip[i + 1]]) == expect


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("jitter", [0.0, 0.2])
def test_divergence_of_linear_field_is_exact(dim, jitter):
    """Corrected divergence: exact for u = G x + c everywhere (interior and boundary rows)."""
    n_side = 12 if dim == 2 else 8
    x = block(dim, n_side, jitter)
    nb = build(x)
    g = np.random.default_rng(1).normal(size=(dim, dim))
    u = x @ g.T + 0.3
    div = op.divergence(nb, u)
    assert np.allclose(div, np.trace(g), atol=1e-9 * abs(np.trace(g)) + 1e-9)


@pytest.mark.parametrize("dim", [2, 3])
def test_pressure_gradient_of_linear_field_is_exact(dim):
    n_side = 12 if dim == 2 else 8
    x = block(dim, n_side, jitter=0.2)
    nb = build(x)
    grad = np.arange(1.0, dim + 1.0) * 1000.0
    p = x @ grad + 50.0
    acc = op.pressure_acceleration(nb, p, 1000.0)
    assert np.allclose(acc, -grad / 1000.0, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("dim", [2, 3])
def test_shift_correction_is_exact_for_linear_fields(dim):
    """The Taylor correction of shifted particles moves u and p along linear fields exactly:
    u(x + dr) = u(x) + G dr, on every row of a jittered block (the gradient is corrected);
    rows not flagged for pressure correction keep their pressure."""
    n_side = 12 if dim == 2 else 8
    x = block(dim, n_side, jitter=0.2)
    nb = build(x)
    n = nb.n
    rng = np.random.default_rng(4)
    g = rng.normal(size=(dim, dim))
    u = x @ g.T + 0.3
    grad = rng.normal(size=dim) * 1000.0
    p = x @ grad + 50.0
    dr = rng.uniform(-0.05, 0.05, (n, dim)) * DX
    dr[::7] = 0.0   # rows that did not shift
    correct_p = np.ones(n, dtype=np.bool_)
    correct_p[::3] = False
    du, dp = op.shift_correction(nb, u, p, dr, correct_p)
    assert np.allclose(du, dr @ g.T, rtol=0, atol=1e-9 * np.abs(g).max() * DX)
    assert np.allclose(dp[correct_p], (dr @ grad)[correct_p], rtol=0, atol=1e-9 * np.abs(grad).max() * DX)
    assert np.all(dp[~correct_p] == 0.0)


@pytest.mark.parametrize("dim", [2, 3])
def test_laplacian_of_quadratic_interior(dim):
    """Brookshaw/Cleary pair Laplacian (seed eq. 15) of |x|^2 is 2D within 3 % inside a lattice.

    Measured: 1.9 % low in 2D, 2.7 % low in 3D (h = 1.2 dx; the lattice second moment and
    the eta^2 = 0.01 h^2 guard); the error is a constant factor, so it only rescales p'.
    """
    n_side = 14 if dim == 2 else 10
    x = block(dim, n_side)
    nb = build(x)
    f = (x ** 2).sum(1)
    lap = op.laplacian(nb, f)
    inner = interior(x, n_side)
    assert np.all(np.abs(lap[inner] / (2 * dim) - 1) < 0.03)


def test_projection_does_not_amplify_divergence_at_free_surface():
    """The regression behind the choice of the corrected gradient: projecting a smooth field
    in a free-surface block reduces its divergence in every region, the surface rows too."""
    from sph_petsc.parallel.ppe import PPESolver

    x = block(2, 16)
    nb = build(x)
    n = nb.n
    from sph_petsc.sph import boundary

    geo = nb.geo
    n0 = boundary.full_lattice_density(2, DX, H, nb.kernel.alpha)
    code = boundary.classify(nb.kind, geo.density, geo.asymmetry, n0, 0.9, 0.2, geo.fluid_neighbours)
    unknown = code == 0
    row = np.where(unknown, np.cumsum(unknown) - 1, code).astype(np.int64)
    u = np.stack([np.sin(np.pi * x[:, 0] / 0.16), np.sin(np.pi * x[:, 1] / 0.2)], 1) * 0.01
    div0 = op.divergence(nb, u)
    rho, dt = 1000.0, 1e-3
    a, c, v, rhs = op.ppe_rows(nb, row, np.zeros(n), -(rho / dt) * div0)
    from mpi4py import MPI
    solver = PPESolver(MPI.COMM_SELF, rtol=1e-10)
    solver.assemble(a, c, v)
    sol, _ = solver.solve(rhs)
    pp = np.zeros(n)
    pp[unknown] = sol
    u1 = u + dt * op.pressure_acceleration(nb, pp, rho)
    div1 = op.divergence(nb, u1)
    near_surface = unknown & ~interior(x, 16, margin=3)
    assert np.abs(div1[near_surface]).mean() < np.abs(div0[near_surface]).mean()
    assert np.abs(div1[unknown & interior(x, 16, 4)]).mean() < 0.1 * np.abs(div0[unknown & interior(x, 16, 4)]).mean()
    solver.destroy()


def test_ppe_matrix_symmetric_positive_diagonal():
    x = block(2, 10, jitter=0.2)
    n = len(x)
    kind = np.zeros(n, dtype=np.int8)
    kind[x[:, 1] < 2 * DX] = op.WALL
    nb = build(x, kind)
    row = np.arange(n)
    row[x[:, 1] > 8 * DX] = -1
    unk = row >= 0
    row[unk] = np.arange(unk.sum())
    a, c, v, rhs = op.ppe_rows(nb, row, np.ones(n), np.zeros(n))
    m = len(a) - 1
    dense = np.zeros((m, m))
    for i in range(m):
        dense[i, c[a[i]:a[i + 1]]] += v[a[i]:a[i + 1]]
    assert np.allclose(dense, dense.T, rtol=0, atol=1e-15 * np.abs(dense).max())
    assert np.all(np.linalg.eigvalsh(dense) > 0)


@pytest.mark.parametrize("dim", [2, 3])
def test_fluid_contact_conserves_momentum_and_separates_close_pairs(dim):
    """The collision guard keeps total momentum, reverses approaching close pairs
    (scaled by the restitution e) and leaves a lattice at its spacing untouched."""
    x = block(dim, 6, jitter=0.45, seed=3)
    nb = build(x)
    u = np.random.default_rng(4).normal(size=(nb.n, dim))
    du = op.fluid_contact(nb, u, 0.8 * DX, 0.2)
    assert np.abs(du).max() > 0                      # the jittered block has close pairs
    np.testing.assert_allclose(du.sum(axis=0), 0.0, atol=1e-12)
    # a single approaching pair: normal relative velocity -> -e times itself
    x2 = np.zeros((2, dim))
    x2[1, 0] = 0.5 * DX
    u2 = np.zeros((2, dim))
    u2[0, 0], u2[1, 0], u2[:, -1] = 1.0, -1.0, 0.3
    v = u2 + op.fluid_contact(build(x2), u2, 0.8 * DX, 0.2)
    np.testing.assert_allclose(v[1, 0] - v[0, 0], -0.2 * (u2[1, 0] - u2[0, 0]))
    np.testing.assert_allclose(v[:, -1], 0.3)       # tangential velocity untouched
    lattice = block(dim, 6)
    assert not op.fluid_contact(build(lattice), u[:len(lattice)], 0.8 * DX, 0.2).any()
