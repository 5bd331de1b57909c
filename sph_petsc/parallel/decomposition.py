"""Slab decomposition along x: ownership, migration, halo exchange, rebalancing.

Rank r's slab is ``bounds[r] <= x < bounds[r+1]`` (``bounds[0] = -inf``, ``bounds[P] =
+inf``; a slab may be empty or even of zero width).  Ownership is lazy, as in the Verlet
skin of molecular dynamics: a rank keeps a particle while it stays within ``skin`` of its
slab, and only when some particle anywhere has gone further do all particles outside
their slab migrate, in one exchange.  The halo is widened by the skin to stay complete.
Between migrations the owned sets, hence the PETSc row layout of the PPE, do not change,
which is what lets a preconditioner be reused (``solver.pc_reuse``): with strict
ownership a particle crossed the middle of the sloshing tank almost every step, and half
of the 20 000 steps had to rebuild BoomerAMG for a new layout.  Two slabs are *partners*
when the gap between them is less than the support plus twice the skin: they exchange
halos, and a particle can only migrate between partners (it would have to move further
than that, which :class:`MigrationError` reports as a blow-up).
Partner traffic uses an MPI distributed-graph communicator and neighbourhood
collectives, so the cost per step does not grow with the total number of ranks; a
rebalance (rare) uses one global ``Alltoallv``.

The numerics only see :class:`Particles` with ghosts appended; nothing else depends on
the slab geometry, so a recursive bisection can replace this class behind the same
methods (``migrate``, ``exchange_halo``, ``update_ghosts``, ``maybe_rebalance``).
"""

from __future__ import annotations

import numpy as np
from mpi4py import MPI

from ..core.particles import Particles


class MigrationError(RuntimeError):
    """A particle jumped past the halo in one step (on some rank): the run has blown up."""


class SlabDecomposition:
    def __init__(self, comm, dim, support, x_lo, x_hi, imbalance_tol=0.10, skin=0.0, weight=None):
        self.comm = comm
        self.rank, self.size = comm.Get_rank(), comm.Get_size()
        self.dim = dim
        self.support = support * (1.0 + 1e-9)
        self.skin = float(skin)
        self.n_migrations = 0
        self.imbalance_tol = imbalance_tol
        # work per owned particle (an array from Particles), which the slabs balance; None = 1 each
        self.weight = weight
        self.n_rebalance = 0
        self._resolution = None   # the bin width of the last maybe_rebalance (moves_next's)
        edges = np.linspace(x_lo, x_hi, self.size + 1)
        edges[0], edges[-1] = -np.inf, np.inf
        self._set_bounds(edges)
        self._halo = None

    # -- geometry --------------------------------------------------------------------
    def _set_bounds(self, bounds):
        self.bounds = np.asarray(bounds, dtype=float)
        lo, hi = self.bounds[:-1], self.bounds[1:]
        me = self.rank
        gap = np.maximum(np.maximum(lo - hi[me], lo[me] - hi), 0.0)
        self.partners = [q for q in range(self.size) if q != me and gap[q] < self.support + 2 * self.skin]
        self._reachable = np.zeros(self.size, dtype=bool)   # ranks a particle may migrate to
        self._reachable[self.partners] = True
        if hasattr(self, "graph") and self.graph is not None:
            self.graph.Free()
        self.graph = None
        if self.size > 1:
            self.graph = self.comm.Create_dist_graph_adjacent(self.partners, self.partners, reorder=False)

    # -- the state interface (sph_petsc.core.state) ------------------------------------
    def state(self):
        """The slab bounds and the counts of rebalances and migrations."""
        return {"bounds": self.bounds.tolist(), "rebalances": self.n_rebalance, "migrations": self.n_migrations}

    def restore(self, state, same_ranks):
        """The bounds of the same rank count (bit for bit); the counts go on from the checkpoint's."""
        if same_ranks:
            self.set_bounds(state["bounds"])
        self.n_rebalance += state["rebalances"]
        self.n_migrations += state["migrations"]

    def summary(self):
        return {"rebalances": self.n_rebalance, "migrations": self.n_migrations}

    def set_bounds(self, bounds):
        """Restore slab bounds (from a checkpoint written on the same rank count)."""
        if len(bounds) != self.size + 1:
            raise ValueError(f"{len(bounds) - 1} slabs for {self.size} ranks")
        self._set_bounds(bounds)

    @property
    def slab(self):
        return self.bounds[self.rank], self.bounds[self.rank + 1]

    def owner(self, x0):
        return np.searchsorted(self.bounds, x0, side="right") - 1

    # -- neighbourhood exchange of float rows ----------------------------------------
    def _neighbour_exchange(self, chunks, ncols):
        """Send ``chunks[k]`` (rows of ``ncols`` floats) to partner k.

        Returns the received rows (partner order) and the row count from each partner.
        """
        send_n = np.array([len(c) for c in chunks], dtype=np.int64)
        recv_n = np.zeros(len(self.partners), dtype=np.int64)
        self.graph.Neighbor_alltoall([send_n, MPI.INT64_T], [recv_n, MPI.INT64_T])
        return self._neighbour_alltoallv(chunks, recv_n, ncols), recv_n

    def _neighbour_alltoallv(self, chunks, recv_n, ncols):
        send = np.ascontiguousarray(np.concatenate(chunks) if chunks else np.zeros((0, ncols)))
        recv = np.empty((int(recv_n.sum()), ncols))
        sc = np.array([len(c) for c in chunks], dtype=np.int64) * ncols
        rc = recv_n * ncols
        sd = np.cumsum(sc) - sc
        rd = np.cumsum(rc) - rc
        self.graph.Neighbor_alltoallv([send, (sc, sd), MPI.DOUBLE], [recv, (rc, rd), MPI.DOUBLE])
        return recv

    # -- migration ---------------------------------------------------------------------
    def migrate(self, parts: Particles) -> Particles:
        """If any particle (on any rank) is further than the skin outside its owner's slab,
        send every owned particle that is outside its slab to the slab's rank (a partner)."""
        parts.drop_ghosts()
        if self.size == 1:
            if not np.all(np.isfinite(parts.x)):
                raise MigrationError("a particle position is not finite: the run has blown up")
            return parts
        dest = self.owner(parts.x[:, 0])
        leaving = dest != self.rank
        lo, hi = self.slab
        x0 = parts.x[:, 0]
        reachable = self._reachable[np.clip(dest, 0, self.size - 1)]   # (a NaN position has no owner)
        flags = np.array([np.any(leaving & ~reachable) or not np.all(np.isfinite(parts.x)),
                          np.any((x0 < lo - self.skin) | (x0 >= hi + self.skin))], dtype=np.float64)
        self.comm.Allreduce(MPI.IN_PLACE, flags, op=MPI.MAX)   # one collective for both questions
        if flags[0]:
            raise MigrationError("a particle moved further than the kernel support in one step "
                                 "(or its position is not finite): the run has blown up")
        if not flags[1]:
            return parts
        self.n_migrations += 1
        chunks = [parts.pack(np.nonzero(dest == q)[0]) for q in self.partners]
        recv, _ = self._neighbour_exchange(chunks, parts.ncols())
        return Particles.concatenate([parts.select(np.nonzero(~leaving)[0]),
                                      Particles.unpack(recv, self.dim)], self.dim)

    def moves_next(self, parts: Particles) -> bool:
        """Whether the next step's :meth:`migrate` or :meth:`maybe_rebalance` will move
        particles (collective): the tests they make, on the owned particles as they are now.
        (Simulation._stop_here: such a step rebuilds the preconditioner in any run.)"""
        if self.size == 1:
            return False
        n = parts.n_owned
        x0 = parts.x[:n, 0]
        lo, hi = self.slab
        if self.comm.allreduce(bool(np.any((x0 < lo - self.skin) | (x0 >= hi + self.skin))), op=MPI.LOR):
            return True
        if self._resolution is None:   # no maybe_rebalance yet: the tolerance alone
            return self.imbalance(self._weights(parts).sum()) > self.imbalance_tol
        return self._new_bounds(parts, self._resolution) is not None

    # -- halo ------------------------------------------------------------------------
    def exchange_halo(self, parts: Particles) -> None:
        """Append as ghosts every partner particle within support + skin of this slab
        (a partner's owned particles reach up to the skin beyond its slab)."""
        parts.drop_ghosts()
        self._halo = None
        if self.size == 1:
            return
        x0 = parts.x[:, 0]
        rs = self.support + self.skin
        send_idx = []
        for q in self.partners:
            lo, hi = self.bounds[q], self.bounds[q + 1]
            send_idx.append(np.nonzero((x0 > lo - rs) & (x0 < hi + rs))[0])
        chunks = [parts.pack(i) for i in send_idx]
        recv, recv_n = self._neighbour_exchange(chunks, parts.ncols())
        send_n = np.array([len(i) for i in send_idx], dtype=np.int64)
        self._halo = (np.concatenate(send_idx) if send_idx else np.zeros(0, dtype=np.int64), send_n, recv_n)
        self._layouts = {}
        parts.append_ghosts(Particles.unpack(recv, self.dim))

    def update_ghosts(self, *fields):
        """Refresh per-particle fields on the ghosts of the last halo exchange.

        Each field is an array over local particles (owned, then ghosts; first axis); the
        owned part is sent, the ghost part is overwritten in place.  All fields travel in
        one message per partner, as float64 words: an int64 field (the PPE's row numbers)
        rides as its bits, exactly.
        """
        if self._halo is None:
            return
        send_all, send_n, recv_n = self._halo
        cols = [(f.view(np.float64) if f.dtype == np.int64 else f).reshape(len(f), -1) for f in fields]
        ncols = sum(c.shape[1] for c in cols)
        send = np.empty((len(send_all), ncols))
        off = 0
        for c in cols:
            send[:, off:off + c.shape[1]] = c[send_all]
            off += c.shape[1]
        recv = np.empty((int(recv_n.sum()), ncols))
        layout = self._layouts.get(ncols)
        if layout is None:   # counts and displacements of this width, kept until the next exchange
            sc, rc = send_n * ncols, recv_n * ncols
            layout = self._layouts[ncols] = ((sc, np.cumsum(sc) - sc), (rc, np.cumsum(rc) - rc))
        self.graph.Neighbor_alltoallv([send, layout[0], MPI.DOUBLE], [recv, layout[1], MPI.DOUBLE])
        off = 0
        for c in cols:
            w = c.shape[1]
            c[len(c) - len(recv):] = recv[:, off:off + w]
            off += w

    # -- load balance ------------------------------------------------------------------
    def _weights(self, parts):
        n = parts.n_owned
        return np.ones(n) if self.weight is None else np.asarray(self.weight(parts), dtype=float)[:n]

    def imbalance(self, work_local):
        """max / mean - 1 of the ranks' work (their weighted particle counts)."""
        counts = np.empty(self.size)
        self.comm.Allgather(np.array([float(work_local)]), counts)
        mean = counts.mean()
        return 0.0 if mean == 0 else counts.max() / mean - 1.0

    def _new_bounds(self, parts, resolution, force=False):
        """The slab bounds of equal work (weighted particle counts, ``weight``) when a
        rebalance is due (collective), else None.

        Due when the ranks' work differs from the mean by more than ``imbalance_tol`` and the
        new bounds would bring that down by at least half the tolerance.  A cut falls on a bin
        edge of the ``resolution`` (a column of particles is indivisible), so on a coarse case
        the best split may stay above the tolerance: without the second test such a case would
        move every particle and renumber the PPE's rows (a new preconditioner) at every step."""
        w = self._weights(parts)
        now = self.imbalance(w.sum())
        if not force and now <= self.imbalance_tol:
            return None
        n = parts.n_owned
        x0 = parts.x[:n, 0]
        lo = self.comm.allreduce(x0.min() if len(x0) else np.inf, op=MPI.MIN)
        hi = self.comm.allreduce(x0.max() if len(x0) else -np.inf, op=MPI.MAX)
        nbins = int(min(max(4 * self.size, np.ceil((hi - lo) / resolution) + 1), 1 << 20))
        edges = np.linspace(lo, hi + resolution * 1e-6, nbins + 1)
        hist = np.histogram(x0, bins=edges, weights=w)[0]   # w: the owned particles'
        self.comm.Allreduce(MPI.IN_PLACE, hist, op=MPI.SUM)
        cum = np.cumsum(hist)
        targets = cum[-1] * np.arange(1, self.size) / self.size
        cut = np.searchsorted(cum, targets, side="left")
        if not force:
            ends = np.concatenate((cum[np.minimum(cut, nbins - 1)], cum[-1:]))
            work = np.diff(np.concatenate(([0.0], np.maximum.accumulate(ends))))
            mean = work.mean()
            if mean > 0 and work.max() / mean - 1.0 > now - 0.5 * self.imbalance_tol:
                return None
        bounds = np.concatenate(([-np.inf], edges[cut + 1], [np.inf]))
        return np.maximum.accumulate(bounds)

    def maybe_rebalance(self, parts: Particles, resolution, force=False) -> Particles:
        """Move slab bounds to equal work (weighted particle counts, ``weight``) when the
        imbalance passes the limit and a new split lowers it (:meth:`_new_bounds`)."""
        if self.size == 1:
            return parts
        self._resolution = resolution
        bounds = self._new_bounds(parts, resolution, force)
        if bounds is None:
            return parts
        parts.drop_ghosts()
        x0 = parts.x[:, 0]
        # global move of everything to the new owners
        dest = np.searchsorted(bounds, x0, side="right") - 1
        order = np.argsort(dest, kind="stable")
        send_n = np.bincount(dest, minlength=self.size).astype(np.int64)
        recv_n = np.zeros(self.size, dtype=np.int64)
        self.comm.Alltoall([send_n, MPI.INT64_T], [recv_n, MPI.INT64_T])
        nc = parts.ncols()
        send = parts.pack(order)
        recv = np.empty((int(recv_n.sum()), nc))
        sc, rc = send_n * nc, recv_n * nc
        sd = np.cumsum(sc) - sc
        rd = np.cumsum(rc) - rc
        self.comm.Alltoallv([send, (sc, sd), MPI.DOUBLE], [recv, (rc, rd), MPI.DOUBLE])
        self._set_bounds(bounds)
        self.n_rebalance += 1
        return Particles.unpack(recv, self.dim)
