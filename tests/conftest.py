"""Test set-up: PETSc initialised once (without command-line options), helpers for MPI.

Tests pass at any rank count; run serially and as `mpirun -n 2 python -m mpi4py -m pytest`.
Assertions on distributed data are made collectively (reduce first, then assert on all
ranks).  Tests that start their own `mpirun` are marked `serial_only`, the benchmarks' smoke runs
`bench`; both run once, in the serial pass.
"""

import os
import subprocess

import pytest

os.environ.setdefault("OMP_NUM_THREADS", "1")

from sph_petsc.run.runner import ensure_petsc4py  # noqa: E402

ensure_petsc4py()
import petsc4py  # noqa: E402

petsc4py.init([])
from mpi4py import MPI  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CASES = os.path.join(ROOT, "cases")


def pytest_sessionstart(session):
    """With SPH_PETSC_EXPECT_NO_AVX512=1 (run_tests.sh's third pass) NumPy's AVX-512
    dispatch must really be off (NPY_DISABLE_CPU_FEATURES), or the pass tests nothing new."""
    if os.environ.get("SPH_PETSC_EXPECT_NO_AVX512") == "1":
        from numpy.core._multiarray_umath import __cpu_features__

        on = [k for k in ("AVX512F", "AVX512_SKX") if __cpu_features__.get(k)]
        if on:
            raise pytest.UsageError(f"NumPy's AVX-512 dispatch is still on ({', '.join(on)}): "
                                    f"NPY_DISABLE_CPU_FEATURES={os.environ.get('NPY_DISABLE_CPU_FEATURES')!r}")


@pytest.fixture
def comm():
    return MPI.COMM_WORLD


@pytest.fixture
def shared_tmp(tmp_path, comm):
    """A temporary directory that every rank agrees on (rank 0's)."""
    return comm.bcast(str(tmp_path), root=0)


def _own_processes(item):
    return "serial_only" in item.keywords or "bench" in item.keywords


def pytest_collection_modifyitems(config, items):
    """``serial_only`` (starts its own mpirun) and ``bench`` (a benchmark's smoke run, in
    its own processes) run once, in the serial pass.

    ``SPH_PETSC_TEST_SHARE=in_process`` keeps only the others and ``own_processes`` only
    these (run_tests.sh runs each on a worker per core; in the second each job holds as many
    cores as it has ranks, sph_petsc.run.runner.cores: a two-rank job beside another job
    would have three busy processes on two cores, and Open MPI's ranks spin while they wait)."""
    share = os.environ.get("SPH_PETSC_TEST_SHARE")
    if share in ("in_process", "own_processes"):
        keep = [it for it in items if _own_processes(it) == (share == "own_processes")]
        kept = {id(it) for it in keep}
        config.hook.pytest_deselected(items=[it for it in items if id(it) not in kept])
        items[:] = keep
    elif share:
        raise pytest.UsageError(f"SPH_PETSC_TEST_SHARE={share!r}: expected in_process or own_processes")
    if MPI.COMM_WORLD.Get_size() > 1:
        skip = pytest.mark.skip(reason="runs its own processes; runs once, in the serial pass")
        for item in items:
            if _own_processes(item):
                item.add_marker(skip)


def cli_command(args, ranks):
    from sph_petsc.run.runner import mpi_env, mpirun

    return mpirun(ranks, "-m", "sph_petsc", *args), mpi_env()


def run_cli(args, ranks=1, timeout=600):
    """Run `python -m sph_petsc ARGS` under mpirun with N ranks; return CompletedProcess."""
    from sph_petsc.run.runner import run_cli as run

    return run(args, ranks, timeout)


def run_cli_together(arg_lists, timeout=900):
    """Run several one-rank `python -m sph_petsc` commands at once (one per core); return
    their CompletedProcesses in order."""
    from sph_petsc.run.runner import cores, kill_group

    procs = []
    with cores(len(arg_lists)):
        for args in arg_lists:
            cmd, env = cli_command(args, 1)
            procs.append((cmd, subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE,
                                                stderr=subprocess.PIPE, text=True, start_new_session=True)))
        done = []
        try:
            for cmd, p in procs:
                out, err = p.communicate(timeout=timeout)
                done.append(subprocess.CompletedProcess(cmd, p.returncode, out, err))
        finally:   # past the timeout (or any error): no job is left running
            for _, p in procs:
                if p.poll() is None:
                    kill_group(p)
    return done
