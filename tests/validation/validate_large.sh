#!/usr/bin/env bash
# The paper's system size from hard-sphere starts (label `validate`): N = 10^4 equal glass
# spheres, `jampack generate --n 10000 --seed S --pressure 1e5` for seeds 1 and 3, i.e.
# Lubachevsky-Stillinger to jamming (a hypostatic packing at this size: ~1200 missing contacts)
# and then the quasi-static soft stage, which must rearrange it (~5*10^4 evaluations) and
# converge without a stall. Asserted, per seed:
#   exit status 0 and soft-stage termination "converged";
#   |p / 1e5 Pa - 1| <= 1e-6 (the protocol's pressure tolerance);
#   a jammed final state: isostatic excess N_c - [3 (N' - 1) + 1] >= 0 among the non-rattlers,
#   and Z' > 6 (a frictionless packing above jamming is hyperstatic);
#   the written state re-analysed by scripts/hertz_analyze.py (brute-force numpy, no jampack
#   code): virial pressure equal to the reported one to 1e-9 relative, and force balance
#   max|F|/<F_n> < 1e-9 (the round-off floor here is ~1e-10).
# ~5-6 min on the 2-core development machine (LS ~50 s + soft stage per seed).
# Usage: validate_large.sh <jampack binary> <scratch dir>
set -uo pipefail
JAMPACK=$(realpath "$1")
DIR=$2
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
mkdir -p "$DIR"
bad=0
# Both seeds at once (one core each: the test holds 2 processors).
start=$(date +%s)
declare -A pid
for seed in 1 3; do
  rm -f "$DIR/g$seed.jpk" "$DIR/g$seed.json"
  "$JAMPACK" -q generate --n 10000 --seed "$seed" --pressure 1e5 -o "$DIR/g$seed.jpk" --json > "$DIR/g$seed.json" 2> "$DIR/g$seed.err" &
  pid[$seed]=$!
done
for seed in 1 3; do
  wait "${pid[$seed]}"
  rc=$?
  echo "seed $seed: generate exit $rc, $(( $(date +%s) - start )) s (both seeds at once)"
  if [ $rc -ne 0 ]; then
    echo "FAIL seed $seed: generate exited $rc: $(tail -1 "$DIR/g$seed.err")"
    bad=1
    continue
  fi
  /usr/bin/python3 "$ROOT/scripts/hertz_analyze.py" "$DIR/g$seed.jpk" > "$DIR/g$seed.an.json" || { echo "FAIL seed $seed: analysis"; bad=1; continue; }
  /usr/bin/python3 - "$DIR/g$seed.json" "$DIR/g$seed.an.json" "$seed" <<'PY' || bad=1
import json, sys
g = json.load(open(sys.argv[1])); a = json.load(open(sys.argv[2])); seed = sys.argv[3]
s = g["soft"]
bad = 0
def check(name, ok, detail):
    global bad
    bad += not ok
    print("%s seed %s %s: %s" % ("ok  " if ok else "FAIL", seed, name, detail))
check("soft stage converged", s["termination"] == "converged", "%s, %d minimisations, %d iterations" % (s["termination"], s["minimizations"], s["iterations"]))
check("pressure at target", abs(s["pressure"] / 1e5 - 1) <= 1e-6, "%.9g Pa" % s["pressure"])
check("jammed (isostatic excess >= 0)", s["isostatic_excess"] >= 0, "excess %d, rattlers %.2f %%" % (s["isostatic_excess"], 100 * s["rattler_fraction"]))
check("hyperstatic Z' > 6", s["z_nonrattler"] > 6.0, "Z' = %.4f" % s["z_nonrattler"])
check("independent pressure", abs(a["pressure"] / s["pressure"] - 1) < 1e-9, "%.12g vs %.12g Pa" % (a["pressure"], s["pressure"]))
check("independent force balance", a["residual"] < 1e-9, "max|F|/<F_n> = %.3g" % a["residual"])
sys.exit(1 if bad else 0)
PY
done
exit $bad
