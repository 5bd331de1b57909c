"""The PPE's global row numbers: each rank's rows follow the lower ranks' (MPI Exscan)."""

from __future__ import annotations

import numpy as np


def exscan(comm, n):
    """The sum of ``n`` over the lower ranks (0 on rank 0), with buffers (no pickling)."""
    out = np.zeros(1, dtype=np.int64)
    comm.Exscan(np.array([n], dtype=np.int64), out)
    return int(out[0]) if comm.Get_rank() > 0 else 0


def ppe_numbering(comm, unknown, full_layout):
    """Global PPE numbers of this rank's owned particles (collective).

    ``unknown``: which owned particles are PPE unknowns.  With ``full_layout`` every owned
    particle has a row (a prescribed one an identity row), so that the matrix's size
    changes only when particles migrate (a reused preconditioner keeps its rows); else only
    the unknowns do.  Returns (own_num, first, count): each owned particle's row number
    (-1: none) and this rank's range of rows [first, first + count)."""
    n = len(unknown)
    if full_layout:
        first = exscan(comm, n)
        return first + np.arange(n, dtype=np.int64), first, n
    count = int(unknown.sum())
    first = exscan(comm, count)
    own_num = np.full(n, -1, dtype=np.int64)
    own_num[unknown] = first + np.arange(count)
    return own_num, first, count
