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
exec mpirun -n "$NP" --bind-to none --quiet "$PYTHON" -m "$MODULE" "$@"
