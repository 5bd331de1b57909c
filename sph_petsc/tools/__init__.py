"""Command-line tools built on the solver (``python -m sph_petsc.tools.<name>``)."""
