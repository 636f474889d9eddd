#!/usr/bin/env bash
# Idempotent set-up: Debian packages (FEniCSx stack), a venv that sees them,
# pip extras pinned so that Debian's numpy/numba/petsc4py stay. A second run
# installs nothing. Serves Debian 12 (DOLFINx 0.5) and 13 (DOLFINx 0.9): the
# pins are read from what Debian installed, not hard-coded.
set -euo pipefail
cd "$(dirname "$0")/.."

APT_PACKAGES=(python3-dolfinx-real python3-petsc4py python3-gmsh python3-ufl
  python3-basix python3-ffcx python3-mpi4py python3-numba python3-meshio
  python3-scipy python3-venv python3-dev python3-setuptools python3-wheel libegl1
  openmpi-bin make git libopenblas0-serial)
# libopenblas0-serial: MUMPS's dense kernels on OpenBLAS instead of the reference BLAS
# (Debian's default): the 2-D dam break's 23k-dof factorisations take half the time.
# Serial, so that MPI ranks and test workers do not each start BLAS threads.

missing=()
for p in "${APT_PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing Debian packages: ${missing[*]}"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

PY=/usr/bin/python3
if [ ! -x .venv/bin/python ]; then
  echo "setup: creating .venv (system site packages visible)"
  "$PY" -m venv --system-site-packages .venv
fi

# Pins of the Debian-provided distributions, read from the system interpreter.
"$PY" - > .venv/constraints.txt <<'PYEOF'
from importlib import metadata
for name in ["numpy", "scipy", "mpi4py", "petsc4py", "fenics-dolfinx", "fenics-ffcx",
             "fenics-basix", "fenics-ufl", "numba", "llvmlite", "cffi", "meshio"]:
    try:
        print(f"{name}=={metadata.version(name)}")
    except metadata.PackageNotFoundError:
        pass
PYEOF
echo "vtk>=9.4.2,<9.6" >> .venv/constraints.txt

stamp=.venv/.fedem-setup
want=$(cat pyproject.toml scripts/setup.sh .venv/constraints.txt | sha256sum | cut -d' ' -f1)
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
  echo "setup: installing fedem and its Python extras into .venv"
  # no build isolation: Debian's setuptools builds the editable install, nothing to fetch
  PIP_CONSTRAINT="$PWD/.venv/constraints.txt" .venv/bin/pip install -q --no-build-isolation \
    --disable-pip-version-check -c .venv/constraints.txt -e ".[dev,viz]"
  echo "$want" > "$stamp"
fi
.venv/bin/python -c "import dolfinx, fedem; print('setup: ok, DOLFINx', dolfinx.__version__)"
