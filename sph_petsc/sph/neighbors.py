"""Cell-list neighbour search (no MPI): particles -> neighbour lists in CSR form.

The cell size equals the support radius, so the neighbours of a particle lie in the 3^D
cells around its own.  Cells are those of a grid anchored at the origin (not at the local
bounding box), and particles are bucketed by a stable counting sort of their persistent
ids.  So the neighbour order of a row - cell offsets in a fixed order, then increasing
pid within a cell - is the same on any number of ranks, which makes every SPH sum
bit-identical across decompositions (rank-independent results up to the PPE tolerance).

The result is a CSR structure ``(indptr, indices)`` over the query rows
``0 .. n_query-1`` listing every *other* local particle (owned or ghost) with
``|r_ij| < radius``; the self-pair is not listed.
"""

import numpy as np
from numba import njit, prange

from ..core import threads
from ..core.threads import chunk


@njit(cache=True)
def _bucket(x, by_pid, lo_cell, cell, ncell):
    """Counting sort of the particles into cells; returns (start, order, cell of each particle)."""
    n, dim = x.shape
    total = 1
    for d in range(dim):
        total *= ncell[d]
    key = np.empty(n, dtype=np.int64)
    for i in range(n):
        k = 0
        for d in range(dim):
            c = int(np.floor(x[i, d] / cell)) - lo_cell[d]
            c = min(max(c, 0), ncell[d] - 1)
            k = k * ncell[d] + c
        key[i] = k
    start = np.zeros(total + 1, dtype=np.int64)
    for i in range(n):
        start[key[i] + 1] += 1
    for c in range(total):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    order = np.empty(n, dtype=np.int64)
    for s in range(n):
        i = by_pid[s]
        order[fill[key[i]]] = i
        fill[key[i]] += 1
    return start, order


@njit(cache=True)
def _cell_sorted(x, order):
    n, dim = x.shape
    xs = np.empty((dim, n))            # positions in cell order, one row per axis
    for s in range(n):
        for d in range(dim):
            xs[d, s] = x[order[s], d]
    return xs


@njit(cache=True, inline="always")
def _row2(x, xs, i, lo_cell, cell, ncell, start, order, radius2, out, m, cap):
    """Scan of the 3x3 cells around particle i (2D): writes its neighbours at
    ``out[m:cap]``, returns m + their count (the count goes on past ``cap``)."""
    nx, nz = ncell[0], ncell[1]
    xi, zi = x[i, 0], x[i, 1]
    cx = min(max(int(np.floor(xi / cell)) - lo_cell[0], 0), nx - 1)
    cz = min(max(int(np.floor(zi / cell)) - lo_cell[1], 0), nz - 1)
    for a in range(max(cx - 1, 0), min(cx + 2, nx)):
        for b in range(max(cz - 1, 0), min(cz + 2, nz)):
            k = a * nz + b
            for s in range(start[k], start[k + 1]):
                t = xi - xs[0, s]
                u = zi - xs[1, s]
                if t * t + u * u < radius2:
                    j = order[s]
                    if j != i:
                        if m < cap:
                            out[m] = j
                        m += 1
    return m


@njit(cache=True, inline="always")
def _row3(x, xs, i, lo_cell, cell, ncell, start, order, radius2, out, m, cap):
    """Scan of the 3x3x3 cells around particle i (3D); see :func:`_row2`."""
    nx, ny, nz = ncell[0], ncell[1], ncell[2]
    xi, yi, zi = x[i, 0], x[i, 1], x[i, 2]
    cx = min(max(int(np.floor(xi / cell)) - lo_cell[0], 0), nx - 1)
    cy = min(max(int(np.floor(yi / cell)) - lo_cell[1], 0), ny - 1)
    cz = min(max(int(np.floor(zi / cell)) - lo_cell[2], 0), nz - 1)
    for a in range(max(cx - 1, 0), min(cx + 2, nx)):
        for b in range(max(cy - 1, 0), min(cy + 2, ny)):
            for c in range(max(cz - 1, 0), min(cz + 2, nz)):
                k = (a * ny + b) * nz + c
                for s in range(start[k], start[k + 1]):
                    t = xi - xs[0, s]
                    u = yi - xs[1, s]
                    v = zi - xs[2, s]
                    if t * t + u * u + v * v < radius2:
                        j = order[s]
                        if j != i:
                            if m < cap:
                                out[m] = j
                            m += 1
    return m


@njit(cache=True)
def _scan(x, xs, n_query, lo_cell, cell, ncell, start, order, radius2, indptr, indices):
    """Neighbour rows of the query particles in one pass; returns the pair count.

    Writes the first ``len(indices)`` pairs; the caller retries with a larger array when
    the returned count exceeds it.
    """
    cap = indices.shape[0]
    three = x.shape[1] == 3
    m = 0
    for i in range(n_query):
        if three:
            m = _row3(x, xs, i, lo_cell, cell, ncell, start, order, radius2, indices, m, cap)
        else:
            m = _row2(x, xs, i, lo_cell, cell, ncell, start, order, radius2, indices, m, cap)
        indptr[i + 1] = m
    return m


@njit(cache=True, parallel=True)
def _scan_threads(x, xs, n_query, lo_cell, cell, ncell, start, order, radius2, counts, buf, n_chunks):
    """:func:`_scan` on threads: chunk c of the rows writes into its share
    ``buf[b0:b1]`` of the buffer and the row lengths into ``counts``; returns the pairs
    each chunk found (more than its share: the caller retries with a larger buffer)."""
    three = x.shape[1] == 3
    cap = buf.shape[0]
    found = np.zeros(n_chunks, dtype=np.int64)
    for ch in prange(n_chunks):
        lo, hi = chunk(ch, n_chunks, n_query)
        b0, b1 = chunk(ch, n_chunks, cap)
        m = b0
        for i in range(lo, hi):
            m0 = m
            if three:
                m = _row3(x, xs, i, lo_cell, cell, ncell, start, order, radius2, buf, m, b1)
            else:
                m = _row2(x, xs, i, lo_cell, cell, ncell, start, order, radius2, buf, m, b1)
            counts[i] = m - m0
        found[ch] = m - b0
    return found


@njit(cache=True, parallel=True)
def _gather_chunks(buf, counts, n_query, indptr, indices, n_chunks):
    """The chunks' shares of ``buf`` packed into one CSR (``indptr`` from ``counts``)."""
    cap = buf.shape[0]
    for i in range(n_query):
        indptr[i + 1] = indptr[i] + counts[i]
    for ch in prange(n_chunks):
        lo, hi = chunk(ch, n_chunks, n_query)
        b0 = chunk(ch, n_chunks, cap)[0]
        m = indptr[hi] - indptr[lo]
        for k in range(m):
            indices[indptr[lo] + k] = buf[b0 + k]


@njit(cache=True)
def _prepare(x, pid, radius):
    n, dim = x.shape
    lo_cell = np.empty(dim, dtype=np.int64)
    ncell = np.empty(dim, dtype=np.int64)
    for d in range(dim):
        lo = np.floor(x[:, d].min() / radius)
        lo_cell[d] = int(lo)
        ncell[d] = int(np.floor(x[:, d].max() / radius) - lo) + 1
    by_pid = np.argsort(pid, kind="mergesort")
    start, order = _bucket(x, by_pid, lo_cell, radius, ncell)
    return lo_cell, ncell, start, order, _cell_sorted(x, order)


def cell_order(x, pid, radius):
    """The permutation that puts particles in the order of a neighbour scan: by cell of
    the grid of :class:`NeighbourSearch` (lexicographic in the cell indices along x, y,
    z), and by pid within a cell.

    Stored in this order, a rank's particles meet every scan of a neighbour row in
    increasing index, so the PPE rows built from the scan come out sorted by column (one
    adaptive insertion sort pass, :func:`sph_petsc.sph.operators.ppe_blocks`), and the
    neighbours of a particle lie close together in memory.  The SPH sums do not change:
    their order is the scan's, which depends on positions and pids only.
    """
    if len(x) == 0:
        return np.zeros(0, dtype=np.int64)
    return _prepare(x, pid, radius)[3]


class NeighbourSearch:
    """Builds neighbour CSR lists; remembers the last pair count to size the next one."""

    def __init__(self, radius):
        self.radius = radius
        self._capacity = 0

    def __call__(self, x, n_query, pid):
        """Neighbour CSR of rows ``0..n_query-1`` among all particles of ``x`` (shape (N, D)).

        Parameters
        ----------
        x : (N, D) float array, owned particles first then ghosts.
        n_query : number of leading rows to build lists for (the owned particles).
        pid : (N,) persistent particle ids, which fix the order within each row.

        Returns
        -------
        indptr : (n_query+1,) int64,  indices : (nnz,) int32 into ``x``; pairs with
        ``|r_ij| < radius``.
        """
        n, dim = x.shape
        indptr = np.zeros(n_query + 1, dtype=np.int64)
        if n == 0 or n_query == 0:
            return indptr, np.zeros(0, dtype=np.int32)
        lo_cell, ncell, start, order, xs = _prepare(x, pid, self.radius)
        args = (x, xs, n_query, lo_cell, self.radius, ncell, start, order, self.radius ** 2)
        if threads.count() > 1:
            return indptr, self._threaded(args, n_query, indptr)
        cap = max(self._capacity, 8 * n_query)
        indices = np.empty(cap, dtype=np.int32)   # local indices: int32 halves the largest array
        nnz = _scan(*args, indptr, indices)
        if nnz > cap:  # first call, or the flow compressed: once more with the exact size
            indices = np.empty(nnz, dtype=np.int32)
            _scan(*args, indptr, indices)
        self._capacity = int(1.1 * nnz) + 16
        return indptr, indices[:nnz]

    def _threaded(self, args, n_query, indptr, n_chunks=None):
        """The rows on threads: each chunk into its share of a buffer of twice the last
        pair count (chunks differ in pairs per row), then packed; a chunk that overflows
        its share doubles the buffer."""
        n_chunks = n_chunks or threads.n_chunks()
        counts = np.empty(n_query, dtype=np.int64)
        cap = max(2 * self._capacity, 16 * n_query)
        while True:
            buf = np.empty(cap, dtype=np.int32)
            found = _scan_threads(*args, counts, buf, n_chunks)
            share = np.diff(np.arange(n_chunks + 1) * cap // n_chunks)
            if np.all(found <= share):
                break
            cap = 2 * max(cap, int(found.max()) * n_chunks)
        nnz = int(found.sum())
        indices = np.empty(nnz, dtype=np.int32)
        _gather_chunks(buf, counts, n_query, indptr, indices, n_chunks)
        self._capacity = int(1.1 * nnz) + 16
        return indices


def neighbour_lists(x, n_query, radius, pid):
    """One-off neighbour CSR (see :class:`NeighbourSearch`)."""
    return NeighbourSearch(radius)(x, n_query, pid)
