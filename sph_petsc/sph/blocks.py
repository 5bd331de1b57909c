"""The PPE's rows as PETSc's MPIAIJ stores them: the row writer, no physics (no MPI, no PETSc).

A rank's rows are split into the "diagonal" block (columns this rank owns, [first, last),
numbered from 0) and the "off-diagonal" block (global columns), each as (indptr, cols,
vals) with int32 indices and every row sorted by column.  The functions take plain
arrays (the passes unpack :class:`Layout` once, see :mod:`sph_petsc.sph.terms`).  A row is written by
:func:`row_start`, one :func:`row_entry` per coefficient a_ij of the physics
(:func:`sph_petsc.sph.terms.laplacian_coefficient`), and :func:`row_end`:

* an unknown neighbour j (``row[j]`` >= 0) gets A_ij = -a_ij, in the block of its column;
* a Dirichlet neighbour (``row[j]`` = DIRICHLET) is eliminated: a_ij ``dirichlet[j]`` goes to
  the right-hand side (``row_end`` returns that sum);
* an excluded neighbour (a wall particle outside the system) contributes nothing (zero flux);
* the diagonal A_ii = sum of the a_ij of unknown and Dirichlet neighbours, in its sorted
  place.

With ``fixed_diag`` > 0 every owned particle gets a row, numbered ``own_num[i]``: a
Dirichlet or excluded particle the identity row ``fixed_diag * p_i = fixed_diag *
dirichlet[i]`` (:func:`identity_row`; still symmetric positive definite, and decoupled
from the rest).  The system then has one row per owned particle, so its size changes only
when particles migrate, and a preconditioner can be reused from step to step.
"""

from typing import NamedTuple

import numpy as np
from numba import njit

from .boundary import EXCLUDED
from ..core.csr import sort_segment
from ..core.threads import bundle
from .terms import laplacian_couples


@bundle
class Layout(NamedTuple):
    """Which particle is which PPE row, and this rank's columns."""
    row: np.ndarray         # per local particle: global unknown number, DIRICHLET or EXCLUDED (int64)
    own_num: np.ndarray     # per owned particle: its row number (-1: none)
    fixed_diag: float       # > 0: identity rows of this scale for the prescribed particles
    dirichlet: np.ndarray   # per local particle: the prescribed value
    first: int              # this rank's rows and diagonal-block columns [first, last)
    last: int


@njit(cache=True, inline="always")
def block_sizes(kind, row, full, first, last, n_rows, indptr, indices):
    """Row pointers of the diagonal and off-diagonal blocks (the exact sizes, from integers
    only): a row per unknown (per owned particle if ``full``, i.e. ``fixed_diag`` > 0), the
    diagonal and one entry per unknown neighbour that couples.  Returns (n_rows_of_A, di, oi)."""
    n_unknown = 0
    for i in range(n_rows):
        if row[i] >= 0 or full:
            n_unknown += 1
    di = np.zeros(n_unknown + 1, dtype=np.int32)
    oi = np.zeros(n_unknown + 1, dtype=np.int32)
    r_i = 0
    for i in range(n_rows):
        nd, no = 1, 0
        if row[i] >= 0:
            for k in range(indptr[i], indptr[i + 1]):
                j = indices[k]
                c = row[j]
                if c >= 0 and laplacian_couples(kind[i], kind[j]):
                    if first <= c < last:
                        nd += 1
                    else:
                        no += 1
        elif not full:
            continue
        di[r_i + 1] = di[r_i] + nd
        oi[r_i + 1] = oi[r_i] + no
        r_i += 1
    return n_unknown, di, oi


@njit(cache=True)   # a call: inlined, its nested tuple trips the threaded twin's array analysis
def allocate(kind, row, full, first, last, n_rows, indptr, indices):
    """The empty blocks ((di, dj, da), (oi, oj, oa)) and right-hand side of this rank's rows."""
    n_unknown, di, oi = block_sizes(kind, row, full, first, last, n_rows, indptr, indices)
    dj = np.empty(di[n_unknown], dtype=np.int32)
    da = np.empty(di[n_unknown])
    oj = np.empty(oi[n_unknown], dtype=np.int32)
    oa = np.empty(oi[n_unknown])
    return (di, dj, da), (oi, oj, oa), np.empty(n_unknown)


@njit(cache=True, inline="always")
def identity_row(di, dj, da, rhs, r_i, own, fixed_diag, value):
    """Row r_i of a prescribed particle: fixed_diag p = fixed_diag value (a prescribed value
    as an identity row scaled like the others)."""
    pd = di[r_i]
    dj[pd] = own
    da[pd] = fixed_diag
    rhs[r_i] = fixed_diag * value


@njit(cache=True, inline="always")
def row_start(di, oi, r_i):
    """The writer's state at the start of row r_i: (next diagonal-block slot, next
    off-diagonal slot, the diagonal's slot (-1: not yet), last columns seen in each block,
    whether each block's row needs sorting, A_ii, the Dirichlet sum)."""
    return np.int64(di[r_i]), np.int64(oi[r_i]), np.int64(-1), np.int64(-1), np.int64(-1), False, False, 0.0, 0.0


@njit(cache=True)   # a call, not inlined: its arrays stay borrowed (sph_petsc.sph.terms)
def row_entry(dj, da, oj, oa, st, own, first, last, c, a, dirichlet, j):
    """Write the coefficient ``a`` = a_ij of neighbour j, whose row code is ``c`` = row[j]
    (module docstring); returns the state."""
    md, mo, slot, prev_d, prev_o, unsorted_d, unsorted_o, diag, known = st
    if c == EXCLUDED:
        return st
    diag += a
    if c >= 0:
        if first <= c < last:
            cl = c - first
            if slot < 0 and cl > own:   # the diagonal goes here, among the sorted columns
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
        known += a * dirichlet[j]
    return md, mo, slot, prev_d, prev_o, unsorted_d, unsorted_o, diag, known


@njit(cache=True, inline="always")
def row_end(di, dj, da, oi, oj, oa, st, r_i, own):
    """Place the diagonal and sort the row where the neighbours were not in column order;
    returns the Dirichlet neighbours' sum a_ij dirichlet_j for the right-hand side."""
    md, mo, slot, prev_d, prev_o, unsorted_d, unsorted_o, diag, known = st
    if slot < 0:
        slot = md
        md += 1
    dj[slot] = own
    da[slot] = diag
    if unsorted_d:
        sort_segment(dj, da, di[r_i], md)
    if unsorted_o:
        sort_segment(oj, oa, oi[r_i], mo)
    return known
