#!/usr/bin/env bash
# Shear-stabilised packings (label `validate`; issue 13, item 4): `jampack generate --n 1000
# --seed S --pressure P --relax-cell all --pressure-tol 1e-9` for seeds 1-8 at P = 1 kPa and
# 100 kPa (the enthalpy U + PV minimised over positions and all six cell strains, Dagois-Bohy et
# al., PRL 109, 095703 (2012)). Asserted for every one of the 16 packings:
#   "jammed": true and the verdict "JAMMED, shear-stable" (the relaxed C positive definite, its
#   smallest eigenvalue > 0, the Hessian positive definite);
#   re-analysed without jampack code (scripts/hertz_analyze.py, brute-force numpy over the
#   triclinic cell): pressure = P to 1e-6, every shear stress below 1e-9 P, every normal stress
#   within 1e-6 P of P, force balance below 1e-8 of the mean contact force (the round-off floor
#   of max|F|/<F_n> is ~1e-9 at 1 kPa: the minimiser ends there);
#   the cell did shear (some tilt > 1e-9 of the box length), and the same packings at fixed cubic
#   cell include some unstable to shear (counted from the same seeds' fixed-cell runs at 1 kPa).
# ~105 s on the 2-core development machine (two runs at a time).
# Usage: validate_shear_stable.sh <jampack binary> <scratch dir>
set -uo pipefail
JAMPACK=$(realpath "$1")
DIR=$2
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
rm -rf "$DIR"
mkdir -p "$DIR"
bad=0
run() {  # name, then jampack arguments
  local name=$1
  shift
  "$JAMPACK" -q "$@" -o "$DIR/$name.jpk" --json > "$DIR/$name.json" 2> "$DIR/$name.err" ||
    { echo "FAIL $name: jampack exited $?: $(tail -1 "$DIR/$name.err")"; return 1; }
}
jobs_list=()
for seed in 1 2 3 4 5 6 7 8; do
  for P in 1e3 1e5; do jobs_list+=("s${seed}_$P generate --n 1000 --seed $seed --pressure $P --relax-cell all --pressure-tol 1e-9"); done
  jobs_list+=("f${seed} generate --n 1000 --seed $seed --pressure 1e3")
done
# Two runs at a time: a new one starts as soon as either finishes.
running=0
for job in "${jobs_list[@]}"; do
  if [ $running -ge 2 ]; then wait -n || bad=1; running=$((running - 1)); fi
  run $job &
  running=$((running + 1))
done
while [ $running -gt 0 ]; do wait -n || bad=1; running=$((running - 1)); done

/usr/bin/python3 - "$DIR" "$ROOT/scripts" "$JAMPACK" <<'PY' || bad=1
import json, os, subprocess, sys
d, scripts, jampack = sys.argv[1], sys.argv[2], sys.argv[3]
fails, unstable_fixed, rows = [], 0, []
for seed in range(1, 9):
    f = os.path.join(d, "f%d.json" % seed)
    if os.path.exists(f) and os.path.getsize(f) > 0:
        unstable_fixed += not json.load(open(f))["final_state"]["shear_stable"]
    for P in (1e3, 1e5):
        name = "s%d_%s" % (seed, "1e3" if P == 1e3 else "1e5")
        path = os.path.join(d, name + ".json")
        if not os.path.exists(path) or os.path.getsize(path) == 0:
            fails.append(name + ": no output"); continue
        g = json.load(open(path))
        v = g["final_state"]
        ok = g["jammed"] and g["verdict"].startswith("JAMMED, shear-stable") and v["hessian_positive_definite"] \
            and v["shear_stable"] and v["c_min_eigenvalue_pa"] > 0
        if not ok:
            fails.append("%s: %s" % (name, g["verdict"])); continue
        a = json.loads(subprocess.check_output(["/usr/bin/python3", os.path.join(scripts, "hertz_analyze.py"),
                                                os.path.join(d, name + ".jpk")]))
        s = a["stress"]
        shear = max(abs(s[0][1]), abs(s[0][2]), abs(s[1][2])) / P
        normal = max(abs(s[k][k] - P) for k in range(3)) / P
        if abs(a["pressure"] / P - 1) > 1e-6 or shear > 1e-9 or normal > 1e-6 or a["residual"] > 1e-8:
            fails.append("%s: p %.12g, shear %.2e P, normal %.2e P, residual %.2e" % (name, a["pressure"], shear, normal, a["residual"]))
        info = json.loads(subprocess.check_output([jampack, "info", os.path.join(d, name + ".jpk"), "--json"]))
        if max(abs(t) for t in info["box_tilts"]) <= 1e-9 * info["box"][0]:
            fails.append(name + ": the cell did not shear")
        rows.append("%s: C_min %.4g Pa, shear %.1e P, residual %.1e, %s" % (name, v["c_min_eigenvalue_pa"], shear, a["residual"], g["verdict"]))
print("\n".join(rows))
print("fixed cubic cell at 1 kPa, same seeds: %d of 8 unstable to shear" % unstable_fixed)
if unstable_fixed == 0:
    fails.append("no fixed-cell packing was unstable to shear: the comparison shows nothing")
if fails:
    print("FAIL\n" + "\n".join(fails)); sys.exit(1)
print("ok   16 shear-stabilised packings: relaxed C positive definite, stress p I")
PY
if [ "$bad" -ne 0 ]; then echo "validate_shear_stable: FAILED"; exit 1; fi
echo "validate_shear_stable: all ok"
