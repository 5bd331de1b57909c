#!/usr/bin/env bash
# Run a case on N MPI ranks, installing whatever is missing first:
#   ./run_mpi.sh -n 2 cases/slosh.yaml [--out DIR] [--set key=value] [PETSc options]
#   ./run_mpi.sh -n 2 -m sph_petsc.tools.natural_period CASE.yaml    (another entry point)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
NP=1
if [ "${1:-}" = "-n" ] || [ "${1:-}" = "-np" ]; then NP="$2"; shift 2; fi
MODULE=sph_petsc
if [ "${1:-}" = "-m" ]; then MODULE="$2"; shift 2; fi
source "$ROOT/tools/ensure_env.sh"
# SIGTERM or SIGINT to this script goes straight to the ranks, which finish their step,
# write a checkpoint and summary.json and exit with 128 + the signal (sph_petsc.core.stop)
mpirun -n "$NP" --bind-to none --quiet "$PYTHON" -m "$MODULE" "$@" &
MPIRUN=$!
GOT=0
forward() { GOT=$1; pkill "-$2" -P "$MPIRUN" 2>/dev/null || true; }
trap 'forward 143 TERM' TERM
trap 'forward 130 INT' INT
set +e
while true; do
  wait "$MPIRUN"
  rc=$?
  kill -0 "$MPIRUN" 2>/dev/null || break   # wait returns early when a trapped signal arrives
done
if [ "$GOT" -ne 0 ] && [ "$rc" -ne 0 ]; then exit "$GOT"; fi
exit "$rc"
