"""The set-up's pre-compilation (sph_petsc.tools.precompile): the kernels a run needs are
in Numba's cache before the first run, each compiled by one process."""

import os
import subprocess
import sys

import pytest

from sph_petsc.tools import precompile


def test_the_groups_name_distinct_cached_kernels():
    names = [entry for group in precompile.GROUPS for entry in group]
    assert len(names) == len(set(names)) and len(precompile.GROUPS) >= 2
    for module, name in names:
        d = precompile._dispatcher(module, name)
        assert d.py_func.__name__ == name and d._cache is not None and type(d._cache).__name__ == "FunctionCache"


def test_a_python_stand_in_returns_what_the_kernel_returns():
    import numpy as np

    out = precompile._as_compiled((np.int64(3), (np.float64(0.5), np.zeros(2)), 7))
    assert type(out[0]) is int and type(out[1][0]) is float and isinstance(out[1][1], np.ndarray) and out[2] == 7


@pytest.mark.serial_only
def test_the_set_up_compiled_and_checked_the_kernels_of_a_run():
    """tools/ensure_env.sh pre-compiled this cache and checked it (its stamp, written for this
    kernel source: ``checked``): right after the groups' stand-in runs, on the cache they had
    just filled, a run of the case compiled none of the grouped kernels, so the stand-ins met
    a real run's argument types.  (The stamp records that check because only the set-up sees
    the fresh cache: by the time this test runs, other tests have filled it too.)  And a run
    now still finds every grouped kernel there (``--check-only``)."""
    stamp = os.path.join(os.environ["NUMBA_CACHE_DIR"], precompile.STAMP)
    assert precompile.stamped(stamp) == "checked", (stamp, open(stamp).read() if os.path.exists(stamp) else None)
    proc = subprocess.run([sys.executable, "-m", "sph_petsc.tools.precompile", "--check-only"], capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]


def test_a_stamp_of_other_kernel_sources_is_not_this_caches(tmp_path):
    import json

    path = tmp_path / "stamp"
    assert precompile.stamped(str(path)) is None
    path.write_text(json.dumps({"sources": "0" * 16, "outcome": "checked"}))
    assert precompile.stamped(str(path)) is None
    from sph_petsc import kernel_source_hash

    path.write_text(json.dumps({"sources": kernel_source_hash(), "outcome": "failed"}))
    assert precompile.stamped(str(path)) == "failed"
