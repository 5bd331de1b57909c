"""sph_petsc: MPI-parallel incompressible SPH (SMAC-SPH projection) with a PETSc PPE solve.

Pipeline: cli -> simulation -> scheme (predictor -> PPE -> corrector) -> operators -> kernels,
with decomposition (MPI slabs), neighbors, boundary, output and probes beside it; ppe.py
turns local CSR arrays into a PETSc MPIAIJ system and knows nothing of SPH.
"""

__version__ = "0.1.0"
