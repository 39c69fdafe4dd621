#!/usr/bin/env bash
# Frictional moduli (the 6N stiffness matrix, issue 15) against the frictionless moduli of the
# same packing, in one run: `jampack moduli P --friction 0.3` (springs zero, every contact
# sticking: 6 unknowns per grain; the default solver, GMRES preconditioned by the CHOLMOD factor
# of the symmetric part, and `--solver umfpack`, the direct sparse LU that was the only path
# before) and `jampack moduli P` (3 per grain, CHOLMOD).
# No peer computes frictional moduli (LAMMPS, Yade, LIGGGHTS: none), so the reference is our own
# frictionless path on the same input.
#
# Usage: bench/frictional_moduli.sh [N ...] > results.md   (default N = 1000 4000 10000)
# Packings (cached in bench-out/, as bench/moduli.sh): hard spheres to phi 0.60, one affine step
# to 0.66 and one minimisation. One core (OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1).
set -euo pipefail
cd "$(dirname "$0")/.."
WORK=${WORK:-bench-out}
J=$(realpath "${JAMPACK:-./build/jampack}")
PY=/usr/bin/python3
mkdir -p "$WORK"
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1
SIZES=("$@")
[ ${#SIZES[@]} -gt 0 ] || SIZES=(1000 4000 10000)

packing() {  # n seed -> $WORK/c<n>.jpk
  local n=$1 seed=$2
  if [ ! -s "$WORK/c$n.jpk" ]; then
    "$J" -q generate --n "$n" --phi 0.60 --seed "$seed" -o "$WORK/hs$n.jpk"
    "$J" -q compress "$WORK/hs$n.jpk" --phi 0.66 --max-step 0.1 -o "$WORK/c$n.jpk"
  fi
}

echo "| N | path | dofs | assembly s | factor s | solve s | total s (command, user CPU) | peak RSS MB | K [Pa] | G [Pa] | G/K |"
echo "|---|---|---|---|---|---|---|---|---|---|---|"
for n in "${SIZES[@]}"; do
  packing "$n" 3
  for path in frictionless frictional frictional-umfpack; do
    extra=()
    [ "$path" = frictional ] && extra=(--friction 0.3)
    [ "$path" = frictional-umfpack ] && extra=(--friction 0.3 --solver umfpack)
    /usr/bin/time -f "%U %M" -o "$WORK/t.txt" "$J" -q moduli "$WORK/c$n.jpk" --modes 0 "${extra[@]}" --json \
      > "$WORK/m.json"
    read -r user rss < "$WORK/t.txt"
    $PY - "$WORK/m.json" "$n" "$path" "$user" "$rss" <<'PY'
import json, sys
m = json.load(open(sys.argv[1]))
n, path, user, rss = sys.argv[2], sys.argv[3], float(sys.argv[4]), float(sys.argv[5])
print("| %s | %s | %d | %.3f | %.3f | %.3f | %.2f | %.0f | %.5g | %.5g | %.4f |" % (
    n, path, m["dofs"], m["assembly_seconds"], m["factor_seconds"], m["solve_seconds"], user, rss / 1024,
    m["bulk"], m["shear"], m["g_over_k"]))
PY
  done
done
echo
echo "Machine: $(nproc --all) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'); $(date -u +%F)"
