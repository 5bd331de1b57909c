"""Initial particle sets: the fluid fill, the wall layers of a rectangular tank, structures.

Everything is built from lattice *blocks*: an axis-aligned box of ``counts`` particles at
spacing dx, centres at ``lo + (i + 1/2) dx``.  A block numbers its particles x-major
(x slowest), so that the particles of an x-interval form one contiguous range of
persistent ids.  Each rank generates only the lattice columns of its own slab: generation
is O(N / ranks) in memory and time, and the persistent ids do not depend on the number of
ranks (which the rank-independence test relies on).

Internal structures (``case.structures``: boxes, plates and polylines with a thickness)
are made of wall particles on the same lattice as the fluid: every lattice site of the
inner tank whose centre lies inside a structure becomes a wall particle, and the fluid
particle that would sit there is not generated, so nothing overlaps.  They get the same
boundary treatment as the tank walls (:mod:`sph_petsc.boundary`) and, like the walls, are
at rest in the tank frame, i.e. they move with the tank.  A structure at least 2 spacings
thick keeps fluid particles on its two sides out of each other's support (2h = 2.4 dx).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .operators import FLUID, WALL


@dataclass(frozen=True)
class Block:
    lo: tuple[float, ...]
    counts: tuple[int, ...]
    kind: int
    pid0: int = 0

    @property
    def size(self):
        return int(np.prod(self.counts))

    def generate(self, dx, x_lo=-np.inf, x_hi=np.inf):
        """Positions and ids of the particles whose centre x lies in [x_lo, x_hi)."""
        lo = np.asarray(self.lo, dtype=float)
        nx = self.counts[0]
        cx = lo[0] + (np.arange(nx) + 0.5) * dx
        cols = np.nonzero((cx >= x_lo) & (cx < x_hi))[0]
        dim = len(self.counts)
        if cols.size == 0:
            return np.zeros((0, dim)), np.zeros(0, dtype=np.int64)
        axes = [cols] + [np.arange(n) for n in self.counts[1:]]
        idx = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, dim)
        x = lo + (idx + 0.5) * dx
        lin = np.zeros(len(idx), dtype=np.int64)
        for d in range(dim):
            lin = lin * self.counts[d] + idx[:, d]
        return x, self.pid0 + lin


def tank_blocks(case):
    """Fluid block first (ids 0 .. n_fluid-1), then the wall blocks of the tank.

    The inner tank is [0, L] x [0, W] x [0, H]; walls are ``case.particles.layers`` layers
    thick on the bottom and the sides (open top).  The bottom spans the full outer width so
    that the corners are filled.
    """
    dx = case.particles.spacing
    n = case.particles.layers
    size = case.tank.size
    cells = [int(round(s / dx)) for s in size]
    dim = case.dim
    fill = [int(round(case.fill_length / dx))] + cells[1:-1] + [int(round(case.fill.depth / dx))]
    blocks = [Block((0.0,) * dim, tuple(fill), FLUID)]
    outer = [c + 2 * n for c in cells[:-1]]
    o = -n * dx
    # bottom: full outer footprint, n layers below z = 0
    walls = [Block((o,) * (dim - 1) + (o,), tuple(outer) + (n,), WALL)]
    # x-walls (left/right): n thick in x, full outer extent in y, up to the tank height
    for x0 in (o, size[0]):
        walls.append(Block((x0,) + (o,) * (dim - 2) + (0.0,), (n,) + tuple(outer[1:]) + (cells[-1],), WALL))
    if dim == 3:  # y-walls (front/back) between the x-walls
        for y0 in (o, size[1]):
            walls.append(Block((0.0, y0, 0.0), (cells[0], n, cells[-1]), WALL))
    pid = blocks[0].size
    for b in walls:
        blocks.append(Block(b.lo, b.counts, b.kind, pid))
        pid += b.size
    return blocks


def _segment_distance(px, pz, a, b):
    """Distance of points (px, pz) from the segment a-b in the x-z plane."""
    ax, az = a
    bx, bz = b
    vx, vz = bx - ax, bz - az
    ll = vx * vx + vz * vz
    t = np.clip(((px - ax) * vx + (pz - az) * vz) / ll, 0.0, 1.0) if ll > 0 else np.zeros_like(px)
    return np.hypot(px - ax - t * vx, pz - az - t * vz)


def inside_structures(case, x, shrink=0.0):
    """True where a point lies inside a structure (the solid the wall particles fill).

    ``shrink`` moves every face inward by that distance (a tolerance for the tests).
    Boxes are [lo, hi]; plates and polylines are the points within thickness/2 of the
    line in the x-z plane (and within ``span`` in y, 3D).
    """
    inside = np.zeros(len(x), dtype=bool)
    if not case.structures or len(x) == 0:
        return inside
    eps = 1e-9 * case.particles.spacing
    px, pz = x[:, 0], x[:, -1]
    for st in case.structures:
        if st.type == "box":
            lo = np.asarray(st.lo) + shrink - eps
            hi = np.asarray(st.hi) - shrink + eps
            inside |= np.all((x >= lo) & (x <= hi), axis=1)
            continue
        half = 0.5 * st.thickness - shrink + eps
        near = np.zeros(len(x), dtype=bool)
        for a, b in zip(st.points[:-1], st.points[1:]):
            near |= _segment_distance(px, pz, a, b) <= half
        if case.dim == 3:
            y0, y1 = st.span or (0.0, case.tank.size[1])
            near &= (x[:, 1] >= y0 + shrink - eps) & (x[:, 1] <= y1 - shrink + eps)
        inside |= near
    return inside


def _structure_sites(case, x_lo, x_hi, pid0):
    """Wall particles of the structures: lattice sites of the inner tank inside one."""
    dx = case.particles.spacing
    cells = tuple(int(round(s / dx)) for s in case.tank.size)
    grid = Block((0.0,) * case.dim, cells, WALL, pid0)
    x, pid = grid.generate(dx, x_lo, x_hi)
    keep = inside_structures(case, x)
    return x[keep], pid[keep]


def generate(case, x_lo=-np.inf, x_hi=np.inf):
    """Generate (x, kind, pid) of the tank case restricted to centres in [x_lo, x_hi)."""
    dx = case.particles.spacing
    xs, kinds, pids = [], [], []
    blocks = tank_blocks(case)
    for b in blocks:
        x, pid = b.generate(dx, x_lo, x_hi)
        if b.kind == FLUID and case.structures:
            keep = ~inside_structures(case, x)
            x, pid = x[keep], pid[keep]
        xs.append(x)
        pids.append(pid)
        kinds.append(np.full(len(pid), b.kind, dtype=np.int8))
    if case.structures:
        last = blocks[-1]
        x, pid = _structure_sites(case, x_lo, x_hi, last.pid0 + last.size)
        xs.append(x)
        pids.append(pid)
        kinds.append(np.full(len(pid), WALL, dtype=np.int8))
    return np.concatenate(xs), np.concatenate(kinds), np.concatenate(pids)


def counts(case):
    """(n_fluid, n_wall) of the full case: from the block sizes alone, or with structures by
    generating it (a run counts its own particles instead, see simulation.py)."""
    blocks = tank_blocks(case)
    if not case.structures:
        return blocks[0].size, sum(b.size for b in blocks[1:])
    _, kind, _ = generate(case)
    n_fluid = int((kind == FLUID).sum())
    return n_fluid, len(kind) - n_fluid


def initial_velocity(case, x):
    """Initial fluid velocity: at rest, or the linear standing wave of mode n.

    For k = n pi / L and depth h the linear mode with surface elevation
    eta = a cos(kx) sin(omega t), omega^2 = g k tanh(kh) (Lamb 1932, sec. 227), has the
    potential phi = (a omega / k) cosh(kz)/sinh(kh) cos(kx) cos(omega t).  We start at
    t = 0: a flat surface and the velocity grad phi, so the wall elevation grows as a sin.
    """
    u = np.zeros_like(x)
    if case.initial.velocity == "standing_wave":
        a, hd = case.initial.amplitude, case.fill.depth
        k = case.initial.mode * np.pi / case.tank.size[0]
        omega = np.sqrt(case.fluid.gravity * k * np.tanh(k * hd))
        z = x[:, -1]
        u[:, 0] = -a * omega * np.cosh(k * z) / np.sinh(k * hd) * np.sin(k * x[:, 0])
        u[:, -1] = a * omega * np.sinh(k * z) / np.sinh(k * hd) * np.cos(k * x[:, 0])
    return u


def linear_period(case, mode=1):
    """First-mode (or mode n) natural period of the tank by linear theory, 2 pi / omega."""
    k = mode * np.pi / case.tank.size[0]
    return 2 * np.pi / np.sqrt(case.fluid.gravity * k * np.tanh(k * case.fill.depth))
