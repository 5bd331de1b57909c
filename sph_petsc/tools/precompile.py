"""Compile the solver's kernels into Numba's on-disk cache once, split over the cores.

    python -m sph_petsc.tools.precompile [--jobs N] [--check] [--if-needed]

A fresh checkout (or an edit of a kernel's sources) starts with an empty cache
(``sph_petsc/__pycache__/numba-<hash of the kernel sources>``, :mod:`sph_petsc`), and every
process of the first run compiles the same kernels before its first step: each of the two
ranks of ``run_mpi.sh -n 2 cases/slosh.yaml`` spends the same 50 s or so compiling.  This
tool compiles each of the kernels a run needs once, by one of ``N`` processes at once
(``N`` the cores, at most :data:`GROUPS`'s length), so that the first run only loads them.
``tools/ensure_env.sh`` runs it as ``--if-needed --check``: once per kernel-source hash (the
stamp file :data:`STAMP` in the cache's directory records the hash and the check's outcome, or
that the compilation failed, in which case set-up goes on and runs compile for themselves), so
the README's commands pay it at set-up, once.

How a kernel is compiled without writing its argument types down: a group's process runs a
small case (the seed's tank at 5 cm, two steps) through the command line's own entry point,
with the kernels of the *other* groups replaced by their Python functions (``py_func``, which
take and return the same NumPy arrays and Python scalars, so every compiled kernel meets the
argument types of a real run and Numba caches the same specialisations).  Each kernel is thus
compiled by the one process whose group holds it; the functions a replaced kernel calls compile
on their own in the others (most in fractions of a second; ``blocks.allocate``, which the Python
``ppe_system`` calls, 4 s in both).  The groups are balanced by
the kernels' measured compile times (docs/performance.md, "The kernels' compile").

``--check`` then runs the same case with every kernel compiled and fails (exit 1) naming any
kernel that still had to compile: the test that the groups' runs meet the real argument types.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import subprocess
import sys
import tempfile
import time

# (module, attribute) of each kernel a run of the seed's case compiles (its nested callees
# compile with it), in groups of about equal compile time (seconds on this project's
# reference machine, Numba 0.56: docs/performance.md, "The kernels' compile").
GROUPS = (
    (("sph_petsc.sph.fused", "correct"),           # 18.6
     ("sph_petsc.sph.neighbors", "_prepare"),      # 2.3
     ("sph_petsc.sph.neighbors", "_scan"),         # 5.2
     ("sph_petsc.sph.loads", "_row"),              # 1.1
     ("sph_petsc.sph.probes", "surface_sums"),     # 1.0
     ("sph_petsc.sph.probes", "_vertical_sums")),  # 0.5
    (("sph_petsc.sph.fused", "ppe_system"),        # 10.6 (with blocks.allocate, 4.4)
     ("sph_petsc.sph.operators", "_geometry"),     # 6.4
     ("sph_petsc.sph.fused", "guards_and_shift"),  # 6.1
     ("sph_petsc.sph.fused", "predict"),           # 2.8
     ("sph_petsc.sph.loads", "_integrate"),        # 0.3
     ("sph_petsc.sph.operators", "_wall_viscous_velocity")),
)
STAMP = "precompiled"
CASE = "slosh.yaml"
SETS = ("particles.spacing=0.05", "time.t_end=0.002", "output.snapshots=false", "time.dt=0.001")


def _as_compiled(value):
    """A Python function's result as the compiled kernel returns it: NumPy scalars as
    Python scalars (a compiled kernel returns ``int``, its Python function ``np.int64``)."""
    import numpy as np

    if isinstance(value, tuple):
        return tuple(_as_compiled(v) for v in value)
    return value.item() if isinstance(value, np.generic) else value


def _dispatcher(module, name):
    """Kernel ``module.name``'s cached Numba dispatcher: a serial/threaded twin's
    (:func:`sph_petsc.core.threads.kernel`) serial one, which a one-thread run calls."""
    obj = getattr(importlib.import_module(module), name)
    return obj.serial if hasattr(obj, "serial") else obj


def _python_in_place_of(module, name):
    """Replace kernel ``module.name`` by its Python function for this process."""
    obj = getattr(importlib.import_module(module), name)
    fn = _dispatcher(module, name).py_func

    def python(*args):
        return _as_compiled(fn(*args))

    if hasattr(obj, "serial"):
        obj.serial = python
    else:
        setattr(importlib.import_module(module), name, python)


def _run_case(out):
    from ..cli import main
    from ..run.runner import CASES

    args = [os.path.join(CASES, CASE), "--out", out, "--quiet", "--force"]
    for s in SETS:
        args += ["--set", s]
    try:
        code = main(args)
    except SystemExit as e:
        code = e.code
    return code or 0


def _compiled_kernels():
    """The groups' kernels' dispatchers by name."""
    return {f"{module}.{name}": _dispatcher(module, name) for group in GROUPS for module, name in group}


def _group(k, out):
    for j, group in enumerate(GROUPS):
        if j != k:
            for module, name in group:
                _python_in_place_of(module, name)
    return _run_case(out)


def _check(out):
    kernels = _compiled_kernels()
    code = _run_case(out)
    if code:
        return code
    missed = [n for n, d in kernels.items() if d.stats.cache_misses]
    if missed:
        print("sph_petsc.tools.precompile: compiled again in the check run: " + ", ".join(missed),
              file=sys.stderr)
        return 1
    return 0


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m sph_petsc.tools.precompile", description=__doc__.split("\n\n")[0])
    ap.add_argument("--jobs", type=int, default=None, help="processes at once (default: the cores, at most "
                    f"{len(GROUPS)})")
    ap.add_argument("--check", action="store_true", help="then check that a run compiles none of the kernels")
    ap.add_argument("--if-needed", action="store_true", help="do nothing when this cache has been filled before")
    ap.add_argument("--group", type=int, default=None, help=argparse.SUPPRESS)   # one group's process
    ap.add_argument("--check-only", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    stamp = os.path.join(os.environ["NUMBA_CACHE_DIR"], STAMP)   # set by sph_petsc's import
    if a.if_needed and stamped(stamp) is not None:
        return 0
    with tempfile.TemporaryDirectory(prefix="sph_petsc_precompile_") as tmp:
        if a.group is not None:
            return _group(a.group, os.path.join(tmp, "run"))
        if a.check_only:
            return _check(os.path.join(tmp, "run"))
        jobs = a.jobs or min(len(GROUPS), len(os.sched_getaffinity(0)))
        t0 = time.perf_counter()
        cmd = [sys.executable, "-m", "sph_petsc.tools.precompile"]
        pending = list(range(len(GROUPS)))
        running = []
        code = 0
        while pending or running:
            while pending and len(running) < jobs:
                k = pending.pop(0)
                running.append(subprocess.Popen(cmd + ["--group", str(k)]))
            p = running.pop(0)
            code = code or p.wait()
        seconds = time.perf_counter() - t0
        if code:
            print(f"sph_petsc.tools.precompile: a group's run failed (exit {code})", file=sys.stderr)
            _stamp(stamp, "failed", seconds, jobs)
            return 1
        print(f"sph_petsc: kernels compiled in {seconds:.0f} s ({jobs} processes)", file=sys.stderr)
        outcome = "compiled"
        if a.check:
            outcome = "checked" if subprocess.call(cmd + ["--check-only"]) == 0 else "check failed"
        _stamp(stamp, outcome, seconds, jobs)
        return 0 if outcome != "check failed" else 1
    return 0


def _stamp(path, outcome, seconds, jobs):
    from .. import kernel_source_hash

    with open(path, "w") as fh:
        json.dump({"sources": kernel_source_hash(), "outcome": outcome, "seconds": round(seconds, 1),
                   "processes": jobs, "time": time.strftime("%Y-%m-%dT%H:%M:%S")}, fh)


def stamped(path):
    """The stamp's outcome (``compiled``, ``checked``, ``check failed``, ``failed``) when it
    is this source's, else None (no stamp, or one of other kernel sources: a user's own
    ``NUMBA_CACHE_DIR`` is not named by the hash)."""
    from .. import kernel_source_hash

    try:
        with open(path) as fh:
            st = json.load(fh)
    except (OSError, ValueError):
        return None
    return st.get("outcome") if st.get("sources") == kernel_source_hash() else None


if __name__ == "__main__":
    sys.exit(main())
