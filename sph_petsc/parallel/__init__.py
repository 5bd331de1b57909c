"""MPI and PETSc: slabs, halo and migration; the distributed PPE matrix and its KSP."""
