"""Small compiled helpers on CSR rows, shared by the PPE's assembly (:mod:`sph_petsc.sph.operators`,
:mod:`sph_petsc.sph.fused`) and its solver (:mod:`sph_petsc.parallel.ppe`); no SPH, no MPI, no PETSc."""

from numba import njit


@njit(cache=True, inline="always")
def sort_segment(cols, vals, a, b):
    """Insertion sort of cols[a:b] (vals alongside).  Adaptive: O(b - a) on a sorted
    segment, which is what a row of particles stored in cell order gives
    (:func:`sph_petsc.sph.neighbors.cell_order`), plus one move per inversion."""
    for k in range(a + 1, b):
        c, v = cols[k], vals[k]
        m = k - 1
        while m >= a and cols[m] > c:
            cols[m + 1] = cols[m]
            vals[m + 1] = vals[m]
            m -= 1
        cols[m + 1] = c
        vals[m + 1] = v
