"""Particle storage: a struct of arrays, owned particles first, then the halo (ghosts).

Two different numberings exist and are kept apart:

* ``pid`` - the *persistent* particle id, fixed at generation (see
  :mod:`sph_petsc.physics.geometry`), independent of the number of ranks; written to every
  snapshot as ``gid``;
* the PPE row number - contiguous per rank, offset by an exclusive scan, equal to PETSc's
  row ownership; recomputed every step (:mod:`sph_petsc.physics.scheme`).
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np


class Kind(IntEnum):
    """Particle kinds (``Particles.kind``)."""
    FLUID = 0
    WALL = 1      # tank walls and structures


# plain ints for the compiled kernels (Numba reads module globals as constants)
FLUID, WALL = int(Kind.FLUID), int(Kind.WALL)


class Particles:
    """x (N, D), u (N, D), p (N,), kind (N,) int8, pid (N,) int64, p_rate (N,); rows < n_owned
    are owned.  ``p_rate`` is the last step's pressure change per unit time,
    (p_n - p_{n-1}) / dt_{n-1}, from which the PPE's initial guess is extrapolated
    (:meth:`sph_petsc.physics.scheme.SMACScheme._guess`); 0 at the start."""

    FIELDS = ("x", "u", "p", "kind", "pid", "p_rate")

    def __init__(self, x, u, p, kind, pid, p_rate=None):
        self.x = np.ascontiguousarray(x, dtype=float)
        self.u = np.ascontiguousarray(u, dtype=float)
        self.p = np.ascontiguousarray(p, dtype=float)
        self.kind = np.ascontiguousarray(kind, dtype=np.int8)
        self.pid = np.ascontiguousarray(pid, dtype=np.int64)
        self.p_rate = np.zeros(len(self.p)) if p_rate is None else np.ascontiguousarray(p_rate, dtype=float)
        self.n_owned = len(self.p)

    @property
    def dim(self):
        return self.x.shape[1]

    @property
    def n_total(self):
        return len(self.p)

    # -- packing for MPI: one float64 row per particle (pids < 2^53 are exact) --------
    def ncols(self):
        return 2 * self.dim + 4

    def pack(self, idx):
        d = self.dim
        buf = np.empty((len(idx), 2 * d + 4))
        buf[:, :d] = self.x[idx]
        buf[:, d:2 * d] = self.u[idx]
        buf[:, 2 * d] = self.p[idx]
        buf[:, 2 * d + 1] = self.kind[idx]
        buf[:, 2 * d + 2] = self.pid[idx]
        buf[:, 2 * d + 3] = self.p_rate[idx]
        return buf

    @classmethod
    def unpack(cls, buf, dim):
        d = dim
        return cls(buf[:, :d], buf[:, d:2 * d], buf[:, 2 * d],
                   buf[:, 2 * d + 1].astype(np.int8), buf[:, 2 * d + 2].astype(np.int64), buf[:, 2 * d + 3])

    def select(self, idx):
        """A new set of owned particles made of rows ``idx``."""
        return Particles(*(getattr(self, f)[idx] for f in self.FIELDS))

    def drop_ghosts(self):
        n = self.n_owned
        for f in self.FIELDS:
            setattr(self, f, getattr(self, f)[:n])

    def append_ghosts(self, ghosts: "Particles"):
        n = self.n_owned
        for f in self.FIELDS:
            setattr(self, f, np.concatenate((getattr(self, f)[:n], getattr(ghosts, f))))

    @classmethod
    def concatenate(cls, parts, dim):
        parts = [q for q in parts if q.n_total] or [cls.empty(dim)]
        return cls(*(np.concatenate([getattr(q, f) for q in parts]) for f in cls.FIELDS))

    @classmethod
    def empty(cls, dim):
        return cls(np.zeros((0, dim)), np.zeros((0, dim)), np.zeros(0), np.zeros(0, np.int8), np.zeros(0, np.int64))


def per_particle(force, n):
    """A body force as one row per particle: a (dim,) vector repeated n times, or an (n, dim)
    array as it is."""
    f = np.asarray(force, dtype=np.float64)
    return np.ascontiguousarray(np.broadcast_to(f, (n, f.shape[-1]))) if f.ndim == 1 else np.ascontiguousarray(f)
