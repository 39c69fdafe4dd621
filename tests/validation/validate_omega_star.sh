#!/usr/bin/env bash
# The characteristic frequency of the vibrational density of states along a sweep (label
# `validate`; issue 13, item 5): Silbert, Liu & Nagel, PRL 95, 098301 (2005) find that the
# frequency omega* below which D(omega) falls off its plateau scales as omega* ~ Delta z, the
# excess coordination above isostaticity, for harmonic spheres near jamming.
# `jampack sweep --n 1000 --law harmonic --seeds 2..3 --dphi 1e-3:1e-1:6` (jamming point by
# bisection, then 6 states at phi - phi_c = 1e-3 ... 1e-1), then `jampack moduli STATE --dos`
# (every eigenvalue of M^-1/2 H M^-1/2, D on 100 bins, omega* where D first reaches half its
# maximum) on every state. Asserted:
#   the sum rule sum omega^2 = tr(M^-1 H) to 1e-10 and no negative mode (each state a minimum);
#   omega* increases with Delta z = Z' - 6 along each sweep (physics: more constraints, stiffer);
#   the fitted exponent a of omega* = A Delta z^a is 1.0 +- 0.15 for each seed and for both
#   seeds pooled (measured: 1.055 and 1.009; 50 bins give 0.97 and 0.96, 25 bins 0.89 and 0.85:
#   the bin width omega_max/bins must resolve the lowest omega*, ~0.02 omega_max here).
# ~40 s on the 2-core development machine.
# Usage: validate_omega_star.sh <jampack binary> <scratch dir>
set -uo pipefail
JAMPACK=$(realpath "$1")
DIR=$2
rm -rf "$DIR"
mkdir -p "$DIR"
# (the test holds 2 processors: one seed per thread, and one seed's spectra on each core)
if ! "$JAMPACK" -q sweep --n 1000 --law harmonic --seeds 2..3 --threads 2 --dphi 1e-3:1e-1:6 -o "$DIR/sweep" 2> "$DIR/sweep.err"; then
  echo "FAIL sweep exited non-zero: $(tail -1 "$DIR/sweep.err")"
  exit 1
fi
spectra() {  # seed: moduli --dos of its 6 states
  local seed=$1 k st ok=0
  for k in 0 1 2 3 4 5; do
    st="$DIR/sweep/seed-000$seed/step-0$k.jpk"
    "$JAMPACK" -q moduli "$st" --dos "$DIR/s$seed-$k.csv" --json > "$DIR/s$seed-$k.json" 2> "$DIR/s$seed-$k.err" ||
      { echo "FAIL moduli --dos $st: $(tail -1 "$DIR/s$seed-$k.err")"; ok=1; }
  done
  return $ok
}
spectra 2 & p2=$!
spectra 3 & p3=$!
bad=0
wait $p2 || bad=1
wait $p3 || bad=1
[ "$bad" -eq 0 ] || { echo "validate_omega_star: FAILED"; exit 1; }

/usr/bin/python3 - "$DIR" <<'PY' || bad=1
import json, os, sys
import numpy as np
d = sys.argv[1]
fails, pooled = [], ([], [])
def exponent(x, y):
    return np.polyfit(np.log(x), np.log(y), 1)[0]
for seed in (2, 3):
    dz, ws = [], []
    for k in range(6):
        j = json.load(open(os.path.join(d, "s%d-%d.json" % (seed, k))))
        s = j["dos"]
        if s["negative_modes"] != 0 or s["sum_rule_error"] > 1e-10:
            fails.append("seed %d step %d: %d negative modes, sum rule %.2e" % (seed, k, s["negative_modes"], s["sum_rule_error"]))
        dz.append(j["z_nonrattler"] - 6.0)
        ws.append(s["omega_star_rad_s"])
    print("seed %d: Delta z %s" % (seed, " ".join("%.4f" % x for x in dz)))
    print("        omega*  %s rad/s" % " ".join("%.1f" % w for w in ws))
    if min(dz) <= 0:
        fails.append("seed %d: a state at or below isostaticity (Delta z %.4g)" % (seed, min(dz))); continue
    if any(b <= a for a, b in zip(ws, ws[1:])) or any(b <= a for a, b in zip(dz, dz[1:])):
        fails.append("seed %d: omega* or Delta z not increasing along the sweep" % seed)
    a = exponent(dz, ws)
    print("        omega* ~ Delta z^%.3f" % a)
    if abs(a - 1.0) > 0.15:
        fails.append("seed %d: exponent %.3f not 1.0 +- 0.15" % (seed, a))
    pooled[0].extend(dz); pooled[1].extend(ws)
if len(pooled[0]) == 12:
    a = exponent(*pooled)
    print("pooled: omega* ~ Delta z^%.3f" % a)
    if abs(a - 1.0) > 0.15:
        fails.append("pooled exponent %.3f not 1.0 +- 0.15" % a)
if fails:
    print("FAIL\n" + "\n".join(fails)); sys.exit(1)
print("ok   omega* ~ Delta z with exponent 1.0 +- 0.15 (Silbert, Liu & Nagel 2005)")
PY
if [ "$bad" -ne 0 ]; then echo "validate_omega_star: FAILED"; exit 1; fi
echo "validate_omega_star: all ok"
