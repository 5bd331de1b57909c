#!/usr/bin/env bash
# Install what sph_petsc needs on Debian 12, once; later calls only check and return.
#   - Debian packages: the PETSc/hypre stack (python3-petsc4py), Open MPI, mpi4py, Numba,
#     parallel h5py, PyYAML, matplotlib, SciPy, pytest (with pytest-timeout and pytest-xdist), Hypothesis, venv;
#   - a venv in .venv on /usr/bin/python3 with --system-site-packages (Debian's NumPy,
#     which petsc4py and h5py are built against), petsc4py made visible through a .pth;
#   - trimesh (TRIMESH below, pure Python) into the venv with --no-deps, keeping Debian's NumPy;
#   - this package in it, editable.
# Sourced by run_mpi.sh and run_tests.sh; exports what MPI/PETSc need so users set nothing.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$ROOT/.venv"
TRIMESH=5.2.0   # the STL reader of sph_petsc.solids.mesh; pyproject.toml's dependency
PKGS="python3-petsc4py python3-mpi4py python3-numba python3-h5py-mpi python3-yaml python3-matplotlib python3-scipy python3-pytest python3-pytest-timeout python3-pytest-xdist python3-hypothesis python3-venv openmpi-bin"

missing=""
for p in $PKGS; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
if [ -n "$missing" ]; then
  echo "sph_petsc: installing Debian packages:$missing" >&2
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends $missing >&2
fi

PETSC_DIR_DEFAULT=$(ls -d /usr/lib/petscdir/petsc3.*/x86_64-linux-gnu-real 2>/dev/null | sort -V | tail -n 1)
if [ -d /usr/lib/petsc/lib/python3/dist-packages/petsc4py ]; then
  PETSC_DIR_DEFAULT=/usr/lib/petsc
fi
export PETSC_DIR="${PETSC_DIR:-$PETSC_DIR_DEFAULT}"

stamp="$VENV/.sph_petsc_installed"
if [ ! -f "$stamp" ] || [ "$ROOT/pyproject.toml" -nt "$stamp" ]; then
  echo "sph_petsc: setting up $VENV" >&2
  [ -x "$VENV/bin/python" ] || /usr/bin/python3 -m venv --system-site-packages "$VENV"
  site=$("$VENV/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
  echo "$PETSC_DIR/lib/python3/dist-packages" > "$site/sph_petsc_petsc4py.pth"
  "$VENV/bin/python" -c "import sys, trimesh; sys.exit(trimesh.__version__ != '$TRIMESH')" 2>/dev/null \
    || "$VENV/bin/python" -m pip install -q --no-deps "trimesh==$TRIMESH" >&2
  "$VENV/bin/python" -m pip install -q --no-deps --no-build-isolation --no-index -e "$ROOT" >&2
  "$VENV/bin/python" -c "import petsc4py, mpi4py, numba, h5py, yaml, trimesh" >&2
  touch "$stamp"
fi

export PATH="$VENV/bin:$PATH"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 NUMBA_NUM_THREADS=1
# Open MPI on a container: no InfiniBand warnings, shared memory + loopback TCP
export OMPI_MCA_btl="${OMPI_MCA_btl:-self,vader,tcp}" OMPI_MCA_btl_tcp_if_include="${OMPI_MCA_btl_tcp_if_include:-lo}"
export OMPI_MCA_oob_tcp_if_include="${OMPI_MCA_oob_tcp_if_include:-lo}"
export OMPI_MCA_rmaps_base_oversubscribe="${OMPI_MCA_rmaps_base_oversubscribe:-1}"
export PYTHON="$VENV/bin/python"
# The Numba kernels compiled once into the package's cache, split over the cores, and checked,
# unless this source's cache has been filled (or failed to) before (sph_petsc.tools.precompile,
# its stamp); a failure or a time-out here only warns: the run then compiles what it needs itself.
timeout --kill-after=10 900 "$PYTHON" -m sph_petsc.tools.precompile --if-needed --check \
  || echo "sph_petsc: warning: the kernels' pre-compilation failed; the first run compiles them" >&2
