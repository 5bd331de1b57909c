"""sph_petsc: MPI-parallel incompressible SPH (SMAC-SPH projection) with a PETSc PPE solve.

Layers (docs/architecture.md): core/ and config/; sph/ (kernels, neighbours, the SPH terms
and the compiled passes), parallel/ (slabs, halo, the PETSc PPE), io/; physics/ (the SMAC
scheme, the time stepper, tank motion); run/ (the time loop) and post/; cli.
"""

import hashlib
import os
import sys

__version__ = "0.3.1"


def kernel_source_hash():
    """16 hex digits of a SHA-1 over every module that holds or feeds a kernel (sph/, core/)."""
    here = os.path.dirname(os.path.abspath(__file__))
    h = hashlib.sha1()
    for sub in ("sph", "core"):
        d = os.path.join(here, sub)
        for name in sorted(os.listdir(d)):
            if name.endswith(".py"):
                with open(os.path.join(d, name), "rb") as fh:
                    h.update(name.encode() + fh.read())
    return h.hexdigest()[:16]


def _numba_cache_dir():
    """Numba's on-disk cache in a directory named by a hash of the compiled sources.

    Numba keys a cached kernel by its own file's modification time only, so a kernel that
    inlines a term from another module (``sph/fused.py`` from ``sph/terms.py``) would load
    stale machine code after an edit of that module alone (a ``git pull`` that changes only
    it).  A directory per hash of every module that holds or feeds a kernel makes any edit
    start a fresh cache.  A ``NUMBA_CACHE_DIR`` set by the user is kept; one this function
    set in a parent process (of another checkout, say) is recomputed."""
    ours = os.environ.get("SPH_PETSC_NUMBA_CACHE_DIR")
    if "NUMBA_CACHE_DIR" in os.environ and os.environ["NUMBA_CACHE_DIR"] != ours:
        return
    here = os.path.dirname(os.path.abspath(__file__))
    path = os.path.join(here, "__pycache__", "numba-" + kernel_source_hash())
    os.environ["NUMBA_CACHE_DIR"] = os.environ["SPH_PETSC_NUMBA_CACHE_DIR"] = path
    config = sys.modules.get("numba.core.config")
    if config is not None:   # numba imported first: it has read the environment already
        config.CACHE_DIR = path


_numba_cache_dir()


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
