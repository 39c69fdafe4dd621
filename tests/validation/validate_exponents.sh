#!/usr/bin/env bash
# Validation of the frictionless quasi-static stage against the published jamming exponents
# (O'Hern, Silbert, Liu & Nagel, PRE 68, 011306 (2003); physics.md), through the command line:
# an ensemble of SEEDS monodisperse packings of N = 1000 from a fast hard-sphere start
# (Lubachevsky-Stillinger at rate 0.03; phi_c depends on the rate, docs/validation.md), phi_c
# located by bisection to 1e-6, then a ladder phi - phi_c = 1e-5 ... 1e-2 (13 log-spaced
# steps: the asymptotic range; towards 1e-1 the local slopes rise, e.g. harmonic from 1.03 to
# 1.18, see docs/validation.md), for the Hertz law (glass) and the harmonic law. Asserted:
#   phi_c in [0.634, 0.645] (every packing);
#   isostatic at phi_c: N_c - [3 (N' - 1) + 1] in {0, 1, 2} among non-rattlers (every packing);
#   p ~ (phi - phi_c)^beta:  beta = 1.50 +- 0.08 (Hertz), 1.00 +- 0.06 (harmonic);
#   Z' - Z_iso ~ (phi - phi_c)^theta: theta = 0.50 +- 0.06 (both laws).
# SEEDS (default 4) and N (default 1000) can be raised for a study (docs/validation.md).
# Usage: validate_exponents.sh <jampack binary> <scratch dir>
set -uo pipefail
JAMPACK=$(realpath "$1")
DIR=$2
SEEDS=${SEEDS:-4}
N=${N:-1000}
PY=/usr/bin/python3
rm -rf "$DIR"; mkdir -p "$DIR"; cd "$DIR" || exit 1
failures=0
fail() { echo "FAIL $*" >&2; failures=$((failures + 1)); }

run=(sweep --n "$N" --seeds "1..$SEEDS" --rate 0.03 --threads 2 --dphi 1e-5:1e-2:13 --no-states --bootstrap 100)
"$JAMPACK" -q "${run[@]}" -o hertz 2> hertz.err || fail "Hertz ensemble exited $? ($(tail -1 hertz.err))"
"$JAMPACK" -q "${run[@]}" --law harmonic --epsilon 1e-6 -o harmonic 2> harmonic.err || fail "harmonic ensemble exited $? ($(tail -1 harmonic.err))"

$PY - hertz/ensemble.json harmonic/ensemble.json <<'PY' || fail "exponents"
import json, sys
bad = 0
def check(name, value, lo, hi):
    global bad
    ok = lo <= value <= hi
    bad += not ok
    print("%s %s = %.6g (allowed [%g, %g])" % ("ok  " if ok else "FAIL", name, value, lo, hi))
for path, law, beta in ((sys.argv[1], "Hertz", 1.50), (sys.argv[2], "harmonic", 1.00)):
    e = json.load(open(path))
    assert e["failed"] == 0, e["per_seed"]
    for s in e["per_seed"]:
        print("     %s seed %d: phi_c %.6f  beta %.4f +- %.4f  theta %.4f +- %.4f  (free fit: phi_c %.6f, beta %.4f)" % (
            law, s["seed"], s["phi_c"], s["beta"], s["beta_error"], s["theta"], s["theta_error"],
            s["phi_c_free"], s["beta_free"]))
        check("%s seed %d phi_c" % (law, s["seed"]), s["phi_c"], 0.634, 0.645)
        jp = json.load(open(path.replace("ensemble.json", "seed-%04d/sweep.json" % s["seed"])))["jamming_point"]
        check("%s seed %d isostatic excess at phi_c" % (law, s["seed"]), jp["isostatic_excess"], 0, 2)
    print("     %s: beta %.4f +- %.4f, theta %.4f +- %.4f, phi_c %.6f +- %.6f (mean +- std error, %d packings)" % (
        law, e["beta"]["mean"], e["beta"]["std_error"], e["theta"]["mean"], e["theta"]["std_error"],
        e["phi_c"]["mean"], e["phi_c"]["std_error"], e["beta"]["n"]))
    check("%s beta" % law, e["beta"]["mean"], beta - (0.08 if law == "Hertz" else 0.06), beta + (0.08 if law == "Hertz" else 0.06))
    check("%s theta" % law, e["theta"]["mean"], 0.44, 0.56)
sys.exit(1 if bad else 0)
PY
[ $failures -eq 0 ] && echo "validate_exponents: all passed" || { echo "validate_exponents: $failures failure(s)"; exit 1; }
