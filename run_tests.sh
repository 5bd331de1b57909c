#!/usr/bin/env bash
# Install whatever is missing, then run the test suite serially and again on 2 MPI ranks.
#   ./run_tests.sh            (extra arguments go to pytest, e.g. -k hydrostatic, or -m "not slow"
#                              to leave out the physics validation runs; CI runs everything)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
source "$ROOT/tools/ensure_env.sh"
cd "$ROOT"
# each test fails after 10 minutes (pytest-timeout, pyproject.toml), each pass after 25
# The serial pass in two shares (tests/conftest.py, SPH_PETSC_TEST_SHARE): the in-process
# tests on one pytest-xdist worker per core (at most 4; a file's tests stay on one worker,
# --dist loadfile, so a module's fixtures run once; Numba's cache is shared), then the tests
# that start their own jobs, also on a worker per core, each job holding as many cores as it
# has ranks (sph_petsc.run.runner.cores: beside another job a rank would share a core, and Open
# MPI's ranks spin while they wait).  pytest's exit code 5 (no test
# selected, as -k may leave a share) is not a failure.
# (the cores this process may run on; nproc would read OMP_NUM_THREADS=1 from ensure_env.sh)
WORKERS="${SPH_PETSC_TEST_WORKERS:-$("$PYTHON" -c "import os; print(min(4, len(os.sched_getaffinity(0))))")}"
XDIST=(-n "$WORKERS" --dist loadfile)
share() { local rc=0; "$@" || rc=$?; [ "$rc" -eq 0 ] || [ "$rc" -eq 5 ] || exit "$rc"; }
echo "== serial: in-process tests ($WORKERS workers) =="
SPH_PETSC_TEST_SHARE=in_process share timeout --kill-after=30 1500 "$PYTHON" -m pytest -q -p no:cacheprovider \
  "${XDIST[@]}" --durations=10 "$@" tests
echo "== serial: tests that start their own jobs ($WORKERS workers, a job holding its cores) =="
SLOTS="$(mktemp -d)"; trap 'rm -rf "$SLOTS"' EXIT
SPH_PETSC_TEST_SHARE=own_processes SPH_PETSC_CORE_SLOTS="$SLOTS" SPH_PETSC_CORE_COUNT="$WORKERS" share \
  timeout --kill-after=30 1500 "$PYTHON" -m pytest -q -p no:cacheprovider "${XDIST[@]}" --durations=10 "$@" tests
# NumPy dispatches some ufuncs (sin, exp, ...) to AVX-512 code where the CPU has it; that
# code rounds differently from the scalar path in the last bit.  Where the CPU has AVX-512,
# the in-process tests run once more with that dispatch off, as on a machine without it
# (conftest.py checks that it is off); tests compare two computations to a few ulp only.
AVX512_OFF="AVX512F AVX512CD AVX512_SKX AVX512_CLX AVX512_CNL AVX512_ICL"
if "$PYTHON" -c 'import sys; from numpy.core._multiarray_umath import __cpu_features__ as f; sys.exit(not f.get("AVX512F"))'; then
  echo "== serial, NumPy's AVX-512 dispatch off (in-process tests and a command-line run) =="
  NPY_DISABLE_CPU_FEATURES="$AVX512_OFF" SPH_PETSC_EXPECT_NO_AVX512=1 share timeout --kill-after=30 600 "$PYTHON" -m pytest \
    -q -p no:cacheprovider "${XDIST[@]}" -m "(not slow and not serial_only and not bench) or avx512_off" "$@" tests
fi
echo "== mpirun -n 2 =="
# python -m mpi4py aborts every rank on an uncaught exception instead of hanging
timeout --kill-after=30 1500 mpirun -n 2 --bind-to none --quiet "$PYTHON" -m mpi4py -m pytest -q -p no:cacheprovider --durations=10 "$@" tests
