#!/usr/bin/env bash
# DEM speed: jampack dem vs LAMMPS (lmp on the deck of `jampack convert --to lammps`, dumps
# removed) on one core, dense frictional packing (generate --pressure 1e6: phi ~ 0.64), mu = 0.3,
# e = 0.7, dt = 1e-8 s, same skin (0.2 R). Prints atom-steps per second of both and the ratio.
# Usage: bench/dem_vs_lammps.sh [N] [STEPS]   (default 1000 2000; needs ./build/jampack, lmp)
set -euo pipefail
cd "$(dirname "$0")/.."
N=${1:-1000}
STEPS=${2:-2000}
J=${JAMPACK:-$PWD/build/jampack}
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT
cd "$OUT"
ARGS=(--steps "$STEPS" --dt 1e-8 --restitution 0.7 --friction 0.3)
# INPUT=state.jpk skips the generation (N = 1e4: `generate --pressure 1e6` stalls in the soft
# stage; `jampack generate --n 10000 --seed 3 --phi 0.645 -o p.jpk` works, ~3 min). THREADS=T
# runs ours on T threads (LAMMPS stays on one).
if [ -n "${INPUT:-}" ]; then cp "$INPUT" p.jpk; else "$J" -q generate --n "$N" --seed 3 --pressure 1e6 -o p.jpk; fi
ours=$("$J" -q dem p.jpk "${ARGS[@]}" --threads "${THREADS:-1}" --json | /usr/bin/python3 -c "import json,sys; print(json.load(sys.stdin)['atom_steps_per_second'])")
"$J" -q convert p.jpk --to lammps -o deck "${ARGS[@]}"
sed -i 's/^dump .*$//; s/^dump_modify.*$//; s/^thermo .*/thermo 100000/' deck/in.jampack
loop=$(cd deck && OMP_NUM_THREADS=1 lmp -in in.jampack -log none | awk '/^Loop time/ {print $4}')
lmps=$(/usr/bin/python3 -c "print($N * $STEPS / $loop)")
echo "| $N | $STEPS | $ours | $lmps | $(/usr/bin/python3 -c "print(round($ours / $lmps, 2))") |"
