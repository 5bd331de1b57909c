"""Tests that cannot hang: pytest-timeout fails a stuck test, named, and a job that
``runner.run_cli`` starts is killed whole (mpirun and every rank) at its timeout."""

import os
import subprocess
import sys
import time

import pytest

from conftest import CASES, ROOT


def test_the_suite_has_a_timeout(request):
    assert request.config.pluginmanager.hasplugin("timeout")
    assert float(request.config.getini("timeout")) == 600 and request.config.getini("timeout_method") == "thread"


@pytest.mark.serial_only
def test_a_hung_test_fails_named_within_its_timeout(tmp_path):
    (tmp_path / "test_stuck.py").write_text("import time\n\ndef test_stuck_forever():\n    time.sleep(600)\n")
    t0 = time.monotonic()
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "--timeout", "3",
                           str(tmp_path / "test_stuck.py")], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    elapsed = time.monotonic() - t0
    assert proc.returncode != 0 and elapsed < 60, (proc.returncode, elapsed)
    text = proc.stdout + proc.stderr
    assert "Timeout" in text and "test_stuck_forever" in text


@pytest.mark.serial_only
def test_a_job_past_its_timeout_is_killed_whole(tmp_path):
    from sph_petsc.run.runner import run_cli

    out = tmp_path / "slow"
    with pytest.raises(subprocess.TimeoutExpired):
        run_cli([os.path.join(CASES, "slosh.yaml"), "--out", str(out), "--quiet"], 2, timeout=8)
    time.sleep(1)
    left = subprocess.run(["pgrep", "-f", str(out)], capture_output=True, text=True).stdout.split()
    assert not left, left
