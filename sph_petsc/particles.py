"""Particle storage: a struct of arrays, owned particles first, then the halo (ghosts).

Two different numberings exist and are kept apart:

* ``pid`` - the *persistent* particle id, fixed at generation (see
  :mod:`sph_petsc.geometry`), independent of the number of ranks; written to every
  snapshot as ``gid``;
* the PPE row number - contiguous per rank, offset by an exclusive scan, equal to PETSc's
  row ownership; recomputed every step (:mod:`sph_petsc.scheme`).
"""

from __future__ import annotations

import numpy as np


class Particles:
    """x (N, D), u (N, D), p (N,), kind (N,) int8, pid (N,) int64; rows < n_owned are owned."""

    def __init__(self, x, u, p, kind, pid):
        self.x = np.ascontiguousarray(x, dtype=float)
        self.u = np.ascontiguousarray(u, dtype=float)
        self.p = np.ascontiguousarray(p, dtype=float)
        self.kind = np.ascontiguousarray(kind, dtype=np.int8)
        self.pid = np.ascontiguousarray(pid, dtype=np.int64)
        self.n_owned = len(self.p)

    @property
    def dim(self):
        return self.x.shape[1]

    @property
    def n_total(self):
        return len(self.p)

    @property
    def n_ghost(self):
        return self.n_total - self.n_owned

    # -- packing for MPI: one float64 row per particle (pids < 2^53 are exact) --------
    def ncols(self):
        return 2 * self.dim + 3

    def pack(self, idx):
        d = self.dim
        buf = np.empty((len(idx), 2 * d + 3))
        buf[:, :d] = self.x[idx]
        buf[:, d:2 * d] = self.u[idx]
        buf[:, 2 * d] = self.p[idx]
        buf[:, 2 * d + 1] = self.kind[idx]
        buf[:, 2 * d + 2] = self.pid[idx]
        return buf

    @classmethod
    def unpack(cls, buf, dim):
        d = dim
        return cls(buf[:, :d], buf[:, d:2 * d], buf[:, 2 * d],
                   buf[:, 2 * d + 1].astype(np.int8), buf[:, 2 * d + 2].astype(np.int64))

    def select(self, idx):
        """A new set of owned particles made of rows ``idx``."""
        return Particles(self.x[idx], self.u[idx], self.p[idx], self.kind[idx], self.pid[idx])

    def drop_ghosts(self):
        n = self.n_owned
        self.x, self.u, self.p = self.x[:n], self.u[:n], self.p[:n]
        self.kind, self.pid = self.kind[:n], self.pid[:n]

    def append_ghosts(self, ghosts: "Particles"):
        n = self.n_owned
        self.x = np.concatenate((self.x[:n], ghosts.x))
        self.u = np.concatenate((self.u[:n], ghosts.u))
        self.p = np.concatenate((self.p[:n], ghosts.p))
        self.kind = np.concatenate((self.kind[:n], ghosts.kind))
        self.pid = np.concatenate((self.pid[:n], ghosts.pid))

    @classmethod
    def concatenate(cls, parts, dim):
        parts = [q for q in parts if q.n_total] or [cls.empty(dim)]
        return cls(np.concatenate([q.x for q in parts]), np.concatenate([q.u for q in parts]),
                   np.concatenate([q.p for q in parts]), np.concatenate([q.kind for q in parts]),
                   np.concatenate([q.pid for q in parts]))

    @classmethod
    def empty(cls, dim):
        return cls(np.zeros((0, dim)), np.zeros((0, dim)), np.zeros(0), np.zeros(0, np.int8), np.zeros(0, np.int64))
