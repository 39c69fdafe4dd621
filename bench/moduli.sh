#!/usr/bin/env bash
# Elastic-moduli benchmarks for docs/benchmarks.md: `jampack moduli` (assembly + factorisation +
# six solves) on jammed Hertz packings, CHOLMOD against Eigen's SimplicialLDLT on the same
# matrix, and the brute-force alternative (strain + re-minimise) at N = 1e4.
#
# Usage: bench/moduli.sh [quick|full] [workdir] > results.md
#   quick: N = 1e4: CHOLMOD, Eigen SimplicialLDLT, brute force (one isotropic strain).
#   full:  also N = 1e5 (a 2x2x2 replica of a 12500-sphere packing, so in force balance), CHOLMOD.
# Packings (cached in workdir, default bench-out/): hard spheres to phi 0.60 (generate), then one
# affine step to phi 0.66 and one minimisation (compress --max-step 0.1).
# One core: OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 are set. CHOLMOD's supernodal factorisation
# runs on the system BLAS (OpenBLAS serial after scripts/setup.sh; Debian's default is the
# reference BLAS). BLAS_DIR=<directory holding a
# libblas.so.3 / liblapack.so.3> runs it on that BLAS instead (LD_LIBRARY_PATH), e.g. OpenBLAS
# unpacked without installing it:
#   apt-get download libopenblas0-pthread && dpkg -x libopenblas0-pthread_*.deb ob
#   BLAS_DIR=$PWD/ob/usr/lib/x86_64-linux-gnu/openblas-pthread bench/moduli.sh
# Columns: wall times of the library phases (from the JSON summary), CPU (user) seconds and peak
# RSS of the whole command (GNU time).
set -euo pipefail
cd "$(dirname "$0")/.."
MODE=${1:-quick}
WORK=${2:-bench-out}
J=$(realpath "${JAMPACK:-./build/jampack}")
PY=/usr/bin/python3
source bench/lib.sh  # replicate
mkdir -p "$WORK"
CORES=$(nproc)
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1
# The system BLAS as the alternatives system resolves it (scripts/setup.sh installs OpenBLAS
# serial, which becomes libblas.so.3; "blas" is Debian's reference BLAS).
BLAS_NAME=$(basename "$(dirname "$(readlink -f /usr/lib/x86_64-linux-gnu/libblas.so.3 2>/dev/null || echo /unknown/x)")")
if [ -n "${BLAS_DIR:-}" ]; then BLAS_NAME="$(basename "$BLAS_DIR")"; fi

packing() {  # n seed -> $WORK/c<n>.jpk (jammed, phi 0.66)
  local n=$1 seed=$2
  if [ ! -s "$WORK/c$n.jpk" ]; then
    "$J" -q generate --n "$n" --phi 0.60 --seed "$seed" -o "$WORK/hs$n.jpk"
    "$J" -q compress "$WORK/hs$n.jpk" --phi 0.66 --max-step 0.1 -o "$WORK/c$n.jpk"
  fi
}

row() {  # label file solver
  local label=$1 file=$2 solver=$3 env=()
  [ -n "${BLAS_DIR:-}" ] && env=(env "LD_LIBRARY_PATH=$BLAS_DIR")
  "${env[@]}" /usr/bin/time -f "%e %U %M" -o "$WORK/time" "$J" -q moduli "$file" --json --solver "$solver" > "$WORK/m.json"
  read -r wall user rss < "$WORK/time"
  $PY - "$label" "$solver" "$BLAS_NAME" "$wall" "$user" "$rss" "$WORK/m.json" <<'PY'
import json, sys
label, solver, blas, wall, user, rss, path = sys.argv[1:8]
d = json.load(open(path))
blas = blas if solver == "cholmod" else "-"
print(f"| {label} | {d['n']} | {d['solver']} | {blas} | {d['dofs']} | {d['hessian_nonzeros']:.3g} | {d['factor_nonzeros']:.3g} | "
      f"{d['assembly_seconds']:.2f} | {d['factor_seconds']:.2f} | {d['solve_seconds']:.2f} | {d['wall_seconds']:.2f} | "
      f"{float(user):.2f} | {int(rss)/1024:.0f} | {d['bulk']:.6g} | {d['shear']:.6g} |")
PY
}

echo "machine: $CORES cores, $(lscpu | sed -n 's/^Model name: *//p'), $(date -u +%Y-%m-%d), BLAS: $BLAS_NAME, one thread"
echo
echo "| packing | N | solver | BLAS | dofs | nnz(H) upper | nnz(L) | assembly s | factor s | 6 solves s | moduli wall s | CPU s (command) | peak RSS MiB | K Pa | G Pa |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
packing 10000 1
row "phi 0.66, seed 1" "$WORK/c10000.jpk" cholmod
row "phi 0.66, seed 1" "$WORK/c10000.jpk" eigen

# Brute force at N = 1e4: one isotropic strain (phi * (1 + 1e-6)), re-minimised by compress; the
# full tensor needs six such runs (shear strains need a triclinic box, which the minimiser does
# not support yet, so the six-run cost is extrapolated from this one).
phi=$($PY -c "import json,sys; d=json.load(open('$WORK/m.json')); print(repr(d['phi']*(1+1e-6)))")
/usr/bin/time -f "%e %U %M" -o "$WORK/time" "$J" -q compress "$WORK/c10000.jpk" --phi "$phi" --max-step 0.1 --json > "$WORK/bf.json"
read -r wall user rss < "$WORK/time"
$PY - "$WORK/m.json" "$WORK/bf.json" "$user" <<'PY'
import json, sys
m, b, user = json.load(open(sys.argv[1])), json.load(open(sys.argv[2])), float(sys.argv[3])
ev = 1e-6                      # volumetric compression strain: phi -> phi (1 + ev)
k = (b["pressure"] - m["pressure"]) / ev
print()
print(f"Brute force, N = {m['n']}: isotropic strain {ev:g}, re-minimised ({b['iterations']} L-BFGS iterations, "
      f"{user:.2f} CPU s): K = {k:.6g} Pa against {m['bulk']:.6g} Pa from the matrix ({k / m['bulk'] - 1:+.2e}); "
      f"six strains ~ {6 * user:.1f} CPU s")
PY

if [ "$MODE" = full ]; then
  packing 12500 2
  if [ ! -s "$WORK/r100000.xyz" ]; then
    "$J" -q convert "$WORK/c12500.jpk" -o "$WORK/c12500.xyz"
    replicate "$WORK/c12500.xyz" "$WORK/r100000.xyz"
  fi
  row "2x2x2 replica of 12500, phi 0.66" "$WORK/r100000.xyz" cholmod
fi
