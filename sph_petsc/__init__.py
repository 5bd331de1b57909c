"""sph_petsc: MPI-parallel incompressible SPH (SMAC-SPH projection) with a PETSc PPE solve.

Pipeline: cli -> simulation -> scheme (predictor -> PPE -> corrector) -> operators -> kernels,
with decomposition (MPI slabs), neighbors, boundary, output and probes beside it; ppe.py
turns local CSR arrays into a PETSc MPIAIJ system and knows nothing of SPH.
"""

__version__ = "0.3.1"


def version():
    """The package version, with the git commit when run from a checkout:
    ``0.2.0+g1a2b3c4`` (``.dirty`` appended when the checkout has uncommitted changes)."""
    import os
    import subprocess

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    if not os.path.exists(os.path.join(root, ".git")):
        return __version__
    try:
        commit = subprocess.run(["git", "-C", root, "rev-parse", "--short", "HEAD"], capture_output=True,
                                text=True, timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "-C", root, "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return __version__
    return f"{__version__}+g{commit}{'.dirty' if dirty else ''}" if commit else __version__
