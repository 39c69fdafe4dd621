#!/usr/bin/env bash
# Frictional quasi-static stage against the DEM on the same work: a frictional packing
# (generate --pressure 1e5, then compress --friction 0.3 --pressure 1e6) compressed by a further
# 0.2 % in phi to a new equilibrium,
#   ours, quasi-static    compress --friction 0.3 --phi PHI1 (increments of 1e-3 in phi);
#   ours, DEM             dem --strain-rate over 50 000 steps + 20 000 damped steps at fixed cell
#                         (dt 1e-8 s, e = 0.5, global damping 2e4 /s): the settings of
#                         tests/scripts/frictional_cli.sh, where the two agree in p to 0.1 %,
#                         except the lever arm (LAMMPS's R - delta/2, which LAMMPS can express)
#                         and the spin damping ratio 10/3 (fix langevin omega yes);
#   LAMMPS                the same DEM (deck of convert --to lammps, same options, both stages).
# Prints the wall times, the end pressures and residual forces, and the ratios. One core.
# Usage: bench/frictional_vs_dem.sh [N]   (default 1000; needs ./build/jampack, lmp)
set -euo pipefail
cd "$(dirname "$0")/.."
N=${1:-1000}
J=${JAMPACK:-$PWD/build/jampack}
PY=/usr/bin/python3
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT
cd "$OUT"
"$J" -q generate --n "$N" --seed 3 --pressure 1e5 -o p.jpk
"$J" -q compress p.jpk --friction 0.3 --pressure 1e6 -o f.jpk
PHI0=$("$J" info f.jpk --json | $PY -c "import json,sys; print(repr(json.load(sys.stdin)['phi']))")
PHI1=$($PY -c "print(repr($PHI0 * 1.002))")
DT=1e-8
RATE=$($PY -c "import math; print(repr(math.log($PHI1 / $PHI0) / (3 * 50000 * $DT)))")
DEM=(--friction 0.3 --restitution 0.5 --global-damping 2e4 --spin-damping-ratio 3.3333333333333335 --dt $DT)
now() { date +%s.%N; }
t0=$(now)
"$J" -q compress f.jpk --friction 0.3 --phi "$PHI1" -o q.jpk
t1=$(now)
"$J" -q dem f.jpk "${DEM[@]}" --strain-rate -"$RATE" -"$RATE" -"$RATE" --steps 50000 -o d1.jpk
"$J" -q dem d1.jpk "${DEM[@]}" --steps 20000 -o d2.jpk
t2=$(now)
# LAMMPS: the two stages as two decks (the second from our DEM's end of stage one, so that both
# relax from the same state), dumps removed; its loop times summed.
"$J" -q convert f.jpk --to lammps -o deck1 "${DEM[@]}" --strain-rate -"$RATE" -"$RATE" -"$RATE" --steps 50000
"$J" -q convert d1.jpk --to lammps -o deck2 "${DEM[@]}" --steps 20000
lt=0
for d in deck1 deck2; do
  sed -i 's/^dump .*$//; s/^dump_modify.*$//; s/^thermo .*/thermo 1000000/' $d/in.jampack
  l=$(cd $d && OMP_NUM_THREADS=1 lmp -in in.jampack -log none | awk '/^Loop time/ {print $4}')
  lt=$($PY -c "print($lt + $l)")
done
for s in q d2; do "$J" analyze $s.jpk --json > $s.json 2>/dev/null; done
$PY - "$N" "$t0" "$t1" "$t2" "$lt" <<'PY'
import json, sys
n, t0, t1, t2, lt = int(sys.argv[1]), *map(float, sys.argv[2:])
q, d = json.load(open("q.json")), json.load(open("d2.json"))
qs, dem = t1 - t0, t2 - t1
print("| N | QS [s] | DEM [s] | LAMMPS loop [s] | DEM/QS | LAMMPS/QS | p QS [Pa] | p DEM [Pa] | residual QS | residual DEM |")
print("| %d | %.2f | %.2f | %.2f | %.1f | %.1f | %.6g | %.6g | %.1e | %.1e |" % (
    n, qs, dem, lt, dem / qs, lt / qs, q["pressure_pa"], d["pressure_pa"], max(q["residual_force"], q["residual_torque"]),
    max(d["residual_force"], d["residual_torque"])))
PY
