#!/usr/bin/env bash
# phi_c(mu) and Z_c(mu) by the DEM path (`dem --protocol paper`: isotropic compression of a
# hard-sphere gas at phi 0.55 to jamming at 0.1 x the first target, here 1 kPa), one run per
# friction coefficient, same seed: the jammed state's phi, its Z over all grains and Z' over the
# non-rattlers by the frictional rule (fewer than 2 contacts, `info`), and its verdict.
# Usage: bench/friction_sweep_dem.sh [N] [MU,MU,...] [SEED]   (default 1000 0.01,0.1,0.3,1,10 1)
# About 2.3 min per coefficient at N = 1000 on one core.
set -euo pipefail
cd "$(dirname "$0")/.."
N=${1:-1000}
MUS=${2:-0.01,0.1,0.3,1,10}
SEED=${3:-1}
J=${JAMPACK:-$PWD/build/jampack}
PY=/usr/bin/python3
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT
echo "| mu | phi_c | Z (all grains) | Z' (non-rattlers) | rattlers | sliding / contacts | seconds |"
echo "|---|---|---|---|---|---|---|"
for mu in ${MUS//,/ }; do
  t0=$(date +%s.%N)
  "$J" -q dem --protocol paper --n "$N" --seed "$SEED" --friction "$mu" --restitution 0.7 --stress 1e4 -o "$OUT/mu-$mu"
  t1=$(date +%s.%N)
  "$J" info "$OUT/mu-$mu/jammed.jpk" --json > "$OUT/info-$mu.json"
  $PY - "$OUT/mu-$mu/dem.csv" "$OUT/info-$mu.json" "$mu" "$t0" "$t1" <<'PY'
import csv, json, sys
rows = [r for r in csv.reader(l for l in open(sys.argv[1]) if not l.startswith("#"))]
c = {name.split(" ")[0]: k for k, name in enumerate(rows[0])}
j = next(r for r in rows[1:] if r[0] == "jammed")
info = json.load(open(sys.argv[2]))
print("| %s | %.5f | %.4f | %.4f | %d | %s / %s | %.0f |" % (
    sys.argv[3], float(j[c["phi"]]), float(j[c["z_mean"]]), info["contacts"]["z_nonrattler"],
    info["contacts"]["n_rattlers"], j[c["sliding"]], j[c["contacts"]], float(sys.argv[5]) - float(sys.argv[4])))
PY
done
