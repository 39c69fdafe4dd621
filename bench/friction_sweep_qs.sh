#!/usr/bin/env bash
# phi_c(mu) and Z_c(mu) on the quasi-static path: a hard-sphere gas (generate --phi 0.55, no soft
# stage) compressed with friction by `compress --friction MU --pressure P` (default 1e4 Pa; the
# springs load from zero, every increment brought to force and torque balance) for each mu; the
# end state's phi, Z, Z' over the non-rattlers (fewer than 2 contacts), sliding contacts, and the
# first committed state that carries load (phi_c: the last increment with p below 1e-3 P).
# Usage: bench/friction_sweep_qs.sh [N] [MU,MU,...] [SEED] [P]   (default 200 0.01,0.1,0.3,1,10 4 1e4)
# About 2 minutes per coefficient at N = 200 on one core (most of it in the increments near jamming).
set -euo pipefail
cd "$(dirname "$0")/.."
N=${1:-200}
MUS=${2:-0.01,0.1,0.3,1,10}
SEED=${3:-4}
P=${4:-1e4}
J=${JAMPACK:-$PWD/build/jampack}
PY=/usr/bin/python3
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT
"$J" -q generate --n "$N" --seed "$SEED" --phi 0.55 -o "$OUT/gas.jpk"
echo "| mu | phi at $P Pa | phi_c (first p > 0) | Z | Z' | rattlers | sliding / contacts | increments | FIRE steps | seconds |"
echo "|---|---|---|---|---|---|---|---|---|---|"
for mu in ${MUS//,/ }; do
  "$J" compress "$OUT/gas.jpk" --friction "$mu" --pressure "$P" --max-step 2e-3 -o "$OUT/mu-$mu.jpk" --json \
    > "$OUT/mu-$mu.json" 2> "$OUT/mu-$mu.log" || { echo "| $mu | failed: $(tail -1 "$OUT/mu-$mu.log") |"; continue; }
  $PY - "$OUT/mu-$mu.json" "$OUT/mu-$mu.log" "$mu" <<'PY'
import json, re, sys
j = json.load(open(sys.argv[1]))
e = j["equilibrium"]
# phi of the first committed increment that carries load (the log's per-increment lines)
phic = next((float(m.group(1)) for m in (re.search(r"frictional: converged; .*phi ([0-9.]+), p = ([0-9.e+-]+) Pa", l)
             for l in open(sys.argv[2])) if m and float(m.group(2)) > 0), float("nan"))
print("| %s | %.5f | %.5f | %.4f | %.4f | %d | %d / %d | %d | %d | %.0f |" % (
    sys.argv[3], e["phi"], phic, e["z"], e["z_nonrattler"], e["rattlers"], e["sliding"], e["contacts"],
    j["increments"], j["fire_steps"], j["seconds"]))
PY
done
