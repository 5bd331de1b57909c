"""The solver defaults that a case's ``auto`` stands for, by dimension.

The PETSc-side defaults (BoomerAMG's settings by dimension and size) are in
:mod:`sph_petsc.parallel.ppe`; this module needs no PETSc, so that the scheme can read it.
"""

from __future__ import annotations


def reuse_steps(pc_reuse, dim):
    """The preconditioner reuse in steps: ``pc_reuse``, or for ``auto`` 20 in 2D and 0
    in 3D.  A 2D PPE is cheap to solve and dear to set up (hypre's fixed costs), and
    its systems change little from step to step; a 3D hierarchy is stale within a step
    or two of a violent phase, and reuse needs a PPE row for every particle, dry walls
    included (measurements in docs/performance.md)."""
    if pc_reuse == "auto":
        return 20 if dim == 2 else 0
    return pc_reuse
