#!/usr/bin/env bash
# Idempotent set-up for a Debian 12 machine: installs (apt-get) only the packages that are
# missing, then configures and builds jampack in ./build (Release). Safe to run repeatedly.
set -euo pipefail
cd "$(dirname "$0")/.."

PACKAGES=(
  build-essential cmake ninja-build pkg-config git clang libclang-rt-14-dev   # clang: sanitizer + fuzz build
  libeigen3-dev libnlopt-cxx-dev libnlopt-dev libsuitesparse-dev libfftw3-dev
  libgtest-dev libbenchmark-dev libcli11-dev nlohmann-json3-dev
  libtomlplusplus-dev                             # run files (jampack run RUN.toml)
  libspectra-dev                                  # header-only Lanczos (Spectra) for the lowest Hessian modes
  libopenblas0-serial                             # optimised single-thread BLAS for CHOLMOD (moduli)
  python3-numpy python3-matplotlib python3-ase   # independent readers, plots
  python3-dev pybind11-dev python3-pytest         # the Python module (python/) and its tests
  lammps                                          # peer for cross-checks and benchmarks
)
missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}" >&2
  SUDO=""
  [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >&2
else
  echo "setup: all packages present" >&2
fi

JOBS=${JOBS:-$(nproc)}
# The Python module is built for Debian's python3 (the one with python3-numpy and pytest), not
# whichever python3 comes first on PATH (pyenv, conda).
PYTHON_FLAG=()
[ -x /usr/bin/python3 ] && PYTHON_FLAG=(-DPython3_EXECUTABLE=/usr/bin/python3)
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release "${PYTHON_FLAG[@]}" >/dev/null
cmake --build build -j "$JOBS" >&2
echo "setup: built build/jampack" >&2
