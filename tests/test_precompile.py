"""The set-up's pre-compilation (sph_petsc.tools.precompile): the kernels a run needs are
in Numba's cache before the first run, each compiled by one process."""

import importlib
import os
import subprocess
import sys

import pytest

from sph_petsc.tools import precompile


def test_the_groups_name_distinct_cached_kernels():
    names = [entry for group in precompile.GROUPS for entry in group]
    assert len(names) == len(set(names)) and len(precompile.GROUPS) >= 2
    for module, name in names:
        obj = getattr(importlib.import_module(module), name)
        d = obj.serial if hasattr(obj, "serial") else obj
        assert d.py_func.__name__ == name and d._cache is not None and type(d._cache).__name__ == "FunctionCache"


def test_a_python_stand_in_returns_what_the_kernel_returns():
    import numpy as np

    out = precompile._as_compiled((np.int64(3), (np.float64(0.5), np.zeros(2)), 7))
    assert type(out[0]) is int and type(out[1][0]) is float and isinstance(out[1][1], np.ndarray) and out[2] == 7


@pytest.mark.serial_only
def test_the_set_up_compiled_the_kernels_of_a_run():
    """tools/ensure_env.sh pre-compiled this cache (its stamp), and a run of the groups'
    case finds every grouped kernel there (``--check-only`` fails naming any kernel that
    compiled).  That the groups' stand-in runs meet a real run's argument types shows on a
    fresh cache only (CI's: the set-up runs before any test); on a developer's cache earlier
    runs may have filled it too."""
    stamp = os.path.join(os.environ["NUMBA_CACHE_DIR"], precompile.STAMP)
    assert os.path.exists(stamp), f"no {stamp}: tools/ensure_env.sh did not pre-compile this cache"
    proc = subprocess.run([sys.executable, "-m", "sph_petsc.tools.precompile", "--check-only"], capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
