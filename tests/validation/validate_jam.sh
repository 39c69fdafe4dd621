#!/usr/bin/env bash
# The README's main job makes a certified jammed packing (label `validate`): `jampack generate
# --n 1000 --jam --relax-cell shape --seed S` for seeds 1-4 (Lubachevsky-Stillinger to jamming,
# then the jamming point of the Hertz packing by bisection with the five shape strains of the
# cell relaxed at every trial, ending just above phi_c). Asserted, per seed:
#   exit status 0, "jammed": true and the verdict "JAMMED, shear-stable: isostatic with the cell
#   shape free (excess E)";
#   the certificate: the Hessian (rattlers removed, one grain pinned) positive definite, i.e. no
#   zero mode beyond the translations, and the relaxed C positive definite (shear-stable; at
#   fixed cell such small packings are often unstable to one shear: Dagois-Bohy et al. 2012);
#   isostatic excess N_c - [3 (N' - 1) + 1 + 5] in {0, 1, 2} (the five shape strains count as
#   degrees of freedom), phi_c in [0.63, 0.66] (random close packing),
#   the written phi above phi_c by at most the bisection tolerance 1e-6 (the bisection goes on,
#   to 1.6e-8, while the excess is above 2: at 5e-7 above phi_c one seed in four has excess 3);
#   the written state re-analysed without jampack code (scripts/hertz_analyze.py, brute-force
#   numpy): the same number of contacts, the same excess after recursive rattler removal
#   (fewer than 4 contacts), and force balance max|F|/<F_n> equal to ours and below the
#   verdict's tolerance, max(1e-6, 100 round-off floor estimates eps L k_max/<F_n>): within
#   1e-6 of phi_c the estimate is ~5e-8.
# And at fixed cell, `generate --n 2000 --jam --seed 2`: the jammed end of the bisection ends at
# the round-off floor, and its force balance is within the minimiser's floor band (10 floor
# estimates, plus 2 for the SI re-evaluation). Until session 22 the floor rule returned the
# current point when the best one had been in the band: 44 floors there (1.9e-6).
# ~70 s on the 2-core development machine (two runs at a time).
# Usage: validate_jam.sh <jampack binary> <scratch dir>
set -uo pipefail
JAMPACK=$(realpath "$1")
DIR=$2
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
mkdir -p "$DIR"
bad=0
for pair in "1 2" "3 4"; do
  declare -A pid=()
  for seed in $pair; do
    rm -f "$DIR/j$seed.jpk" "$DIR/j$seed.json"
    "$JAMPACK" -q generate --n 1000 --jam --relax-cell shape --seed "$seed" -o "$DIR/j$seed.jpk" --json > "$DIR/j$seed.json" 2> "$DIR/j$seed.err" &
    pid[$seed]=$!
  done
  for seed in $pair; do
    wait "${pid[$seed]}"; rc=$?
    if [ "$rc" -ne 0 ]; then echo "FAIL seed $seed: generate exited $rc: $(tail -1 "$DIR/j$seed.err")"; bad=1; fi
  done
done
rm -f "$DIR/f2.jpk" "$DIR/f2.json"
if ! "$JAMPACK" -q generate --n 2000 --jam --seed 2 -o "$DIR/f2.jpk" --json > "$DIR/f2.json" 2> "$DIR/f2.err"; then
  echo "FAIL fixed cell N = 2000 seed 2: generate exited: $(tail -1 "$DIR/f2.err")"; bad=1
else
  /usr/bin/python3 - "$DIR/f2.json" <<'PY' || bad=1
import json, sys
g = json.load(open(sys.argv[1]))
f = g["final_state"]
ratio = f["residual_force"] / f["roundoff_floor"]
ok = g["jammed"] is True and g["verdict"].startswith("JAMMED") and ratio <= 12.0
print("%s fixed cell N = 2000 seed 2: force balance %.3g = %.3g round-off floors (at most 12); %s" % (
    "ok  " if ok else "FAIL", f["residual_force"], ratio, g["verdict"]))
sys.exit(0 if ok else 1)
PY
fi
for seed in 1 2 3 4; do
  [ -s "$DIR/j$seed.json" ] || continue
  /usr/bin/python3 - "$DIR/j$seed.json" "$DIR/j$seed.jpk" "$seed" "$ROOT/scripts" <<'PY' || bad=1
import json, sys
import numpy as np
sys.path.insert(0, sys.argv[4])
import hertz_analyze as ha
g = json.load(open(sys.argv[1])); seed = sys.argv[3]
f = g["final_state"]
bad = 0
def check(name, ok, detail):
    global bad
    bad += not ok
    print("%s seed %s %s: %s" % ("ok  " if ok else "FAIL", seed, name, detail))
check("verdict JAMMED, shear-stable", g["jammed"] is True and
      g["verdict"].startswith("JAMMED, shear-stable: isostatic with the cell shape free (excess"), g["verdict"])
check("certificate: Hessian positive definite", f["stability_tested"] is True and f["hessian_positive_definite"] is True,
      "shear-stable %s, smallest eigenvalue of relaxed C %.3g Pa" % (f["shear_stable"], f["c_min_eigenvalue_pa"]))
check("shear-stable: relaxed C positive definite", f["shear_stable"] is True and f["c_min_eigenvalue_pa"] > 0,
      "smallest eigenvalue %.3g Pa" % f["c_min_eigenvalue_pa"])
check("isostatic excess in {0,1,2}", 0 <= f["isostatic_excess"] <= 2, "excess %d, Z' = %.4f" % (f["isostatic_excess"], f["z_nonrattler"]))
check("phi_c of random close packing", 0.63 <= g["phi_c"] <= 0.66, "phi_c = %.9f" % g["phi_c"])
check("written phi just above phi_c", 0 < g["phi"] - g["phi_c"] <= 1e-6, "phi - phi_c = %.3g" % (g["phi"] - g["phi_c"]))
a = ha.analyze(sys.argv[2])
check("independent contact count", a["contacts"] == f["contacts"], "%d vs %d" % (a["contacts"], f["contacts"]))
tol = max(1e-6, 100 * f["roundoff_floor"])
# (The two evaluations agree to 1e-3, or to round-off: two floor estimates, as near phi_c the
# residual is itself at the floor and the two codes round the branch vectors differently.)
check("independent force balance", a["residual"] <= tol and
      abs(a["residual"] - f["residual_force"]) <= 1e-3 * f["residual_force"] + 2 * f["roundoff_floor"],
      "max|F|/<F_n> = %.3g (jampack %.3g, tolerance %.3g)" % (a["residual"], f["residual_force"], tol))
# Rattler removal and the isostatic count, brute force.
h, r, x, _ = ha.read(sys.argv[2])  # (triclinic: images by rounding fractional coordinates)
n = len(r)
d = x[:, None, :] - x[None, :, :]
fr = d @ np.linalg.inv(h).T
d = (fr - np.round(fr)) @ h.T
dist = np.sqrt((d ** 2).sum(-1))
touch = (dist < r[:, None] + r[None, :]) & ~np.eye(n, dtype=bool)
alive = np.ones(n, dtype=bool)
while True:
    deg = (touch & alive[None, :]).sum(1)
    drop = alive & (deg < 4)
    if not drop.any():
        break
    alive &= ~drop
nc = int((touch & alive[:, None] & alive[None, :]).sum() // 2)
excess = nc - (3 * (int(alive.sum()) - 1) + 1 + 5)
check("independent isostatic excess", excess == f["isostatic_excess"], "%d vs %d (%d rattlers)" % (excess, f["isostatic_excess"], n - alive.sum()))
sys.exit(1 if bad else 0)
PY
done
exit $bad
