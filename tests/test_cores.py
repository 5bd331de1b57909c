"""sph_petsc.run.runner.cores: jobs started by tests that share the cores never put two
ranks on one core, and never wait on each other."""

import threading
import time

from sph_petsc.run import runner


def test_jobs_take_free_cores_and_a_two_core_job_waits_for_both(tmp_path, monkeypatch):
    monkeypatch.setenv("SPH_PETSC_CORE_SLOTS", str(tmp_path))
    monkeypatch.setenv("SPH_PETSC_CORE_COUNT", "2")
    a, b = runner.cores(1), runner.cores(1)
    with a, b:
        assert len(a.fds) == len(b.fds) == 1
        taken = sorted(p.name for p in tmp_path.iterdir())
        assert taken == ["core0", "core1"]   # two one-core jobs run at once, on different cores
        order = []

        def two():
            with runner.cores(2) as c:
                order.append(("two", len(c.fds)))

        t = threading.Thread(target=two)
        t.start()
        time.sleep(0.3)
        assert t.is_alive() and not order   # both cores busy: the two-core job waits
        order.append("released")
    t.join(timeout=10)
    assert order == ["released", ("two", 2)]


def test_without_the_variable_nothing_is_held(monkeypatch):
    monkeypatch.delenv("SPH_PETSC_CORE_SLOTS", raising=False)
    with runner.cores(2) as c:
        assert c.fds == []
    assert runner.job_cores(["x.yaml", "--threads", "2"], 2) == 4 and runner.job_cores(["--threads=3"], 1) == 3
