#!/usr/bin/env bash
# `jampack analyze` with every option (forces, chains, g(r), S(k) direct + FFT, Q4/Q6) on a
# jammed Hertz packing of N = 1e5 on one core, for docs/benchmarks.md (issue target: < 30 s).
# The packing is the 2x2x2 periodic replica of a 12 500-sphere packing (hard spheres to phi 0.60,
# one affine step to 0.66 and a minimisation), cached in workdir.
# Usage: bench/analyze.sh [workdir] > results.md
set -euo pipefail
cd "$(dirname "$0")/.."
WORK=${1:-bench-out}
J=$(realpath "${JAMPACK:-./build/jampack}")
PY=/usr/bin/python3
source bench/lib.sh  # replicate
mkdir -p "$WORK"
CORES=$(nproc)
export OMP_NUM_THREADS=1
if [ ! -s "$WORK/c100000.jpk" ]; then
  if [ ! -s "$WORK/c12500.jpk" ]; then
    "$J" -q generate --n 12500 --phi 0.60 --seed 1 -o "$WORK/hs12500.jpk"
    "$J" -q compress "$WORK/hs12500.jpk" --phi 0.66 --max-step 0.1 -o "$WORK/c12500.jpk"
  fi
  "$J" -q convert "$WORK/c12500.jpk" -o "$WORK/c12500.xyz"
  replicate "$WORK/c12500.xyz" "$WORK/c100000.xyz"
  "$J" -q convert "$WORK/c100000.xyz" -o "$WORK/c100000.jpk"  # the replica is in force balance already
fi
echo "machine: $CORES cores, $(lscpu | sed -n 's/^Model name: *//p'), $(date -u +%Y-%m-%d), one thread"
echo
echo "| analysis | N | options | wall [s] | CPU user [s] | peak RSS [MiB] |"
echo "|---|---|---|---|---|---|"
run() {  # label args...
  local label=$1; shift
  /usr/bin/time -f "%e %U %M" -o "$WORK/time" "$J" -q analyze "$WORK/c100000.jpk" -o "$WORK/an" "$@" > /dev/null
  read -r wall user rss < "$WORK/time"
  echo "| $label | 100000 | \`$*\` | $wall | $user | $((rss / 1024)) |"
}
run "all (default)"
run "all, FFT grid 256^3" --sk-grid 256
run "forces + chains" --forces --chains
run "g(r)" --gr
run "S(k)" --sk --sk-grid 256
run "Q4/Q6 + coordination" --order
