#!/usr/bin/env bash
# The main job and the one verdict from the command line:
#  - `generate --jam` (the default) ends at the jamming point of the soft packing: verdict JAMMED,
#    "jammed": true, isostatic excess 0..2 (a periodic packing at phi_c has at most two contacts
#    beyond 3(N'-1)+1), force balance within the verdict's 1e-6, the written phi is the bisection's
#    phi_hi and within its tolerance (1e-6) of phi_c (50:50 bidisperse 1:1.4, which does not
#    crystallise at this size as equal spheres can);
#  - `info` on the written file prints the same verdict line as `generate` (same words and
#    figures from two commands), and `info --json` the same "jammed" and excess;
#  - the hard spheres hand over at reduced pressure 1e6 (1e12 asked: the same phi_c);
#  - `--hard-sphere-only` keeps the Lubachevsky-Stillinger end at 1e12: NOT JAMMED for a
#    hypostatic network, with the hard-sphere stage's own isostatic excess;
#  - `compress --phi-c` from a dilute gas (phi 0.3) ends JAMMED with phi_c of random close packing;
#  - bad combinations fail with one error line and no output.
# Usage: jam_cli.sh <jampack binary> <scratch dir>
set -uo pipefail
source "$(dirname "$0")/../support/cli.sh" "$1" "$2"  # JAMPACK, DIR, PY, cd "$DIR"; fail, expect_failure, finish

"$JAMPACK" generate --n 200 --seed 2 --size-dist bi:0.5:1.4 -o j.jpk --json > j.json 2> j.err || fail "generate --jam exited $?"
"$JAMPACK" info j.jpk > info.txt || fail "info exited $?"
"$JAMPACK" info j.jpk --json > info.json || fail "info --json exited $?"
$PY - j.json j.err info.txt info.json <<'PY' || fail "generate --jam: verdict"
import json, sys
g = json.load(open(sys.argv[1]))
assert g["jammed"] is True and g["verdict"].startswith("JAMMED") and "isostatic (excess" in g["verdict"], g["verdict"]
assert g["final_state"]["hessian_positive_definite"] is True, g["final_state"]
f = g["final_state"]
assert 0 <= f["isostatic_excess"] <= 2, f
assert f["residual_force"] <= 1e-6, f
assert f["soft"] is True, f
jp = g["jamming_point"]
assert jp["termination"] == "converged", jp
assert g["phi"] == jp["phi_hi"], (g["phi"], jp["phi_hi"])
assert 0 < g["phi"] - g["phi_c"] <= 1e-6, (g["phi"], g["phi_c"])
assert 0.62 < g["phi_c"] < 0.66, g["phi_c"]
assert g["hard_sphere"]["termination"] == "converged", g["hard_sphere"]
# The same verdict line in generate's log and in info's text and JSON.
log = open(sys.argv[2]).read()
assert g["verdict"] in log, "generate's log lacks its verdict"
info = open(sys.argv[3]).read()
assert ("verdict         " + g["verdict"]) in info, info
i = json.load(open(sys.argv[4]))
assert i["verdict"] == g["verdict"] and i["jammed"] is True, (i["verdict"], g["verdict"])
assert i["final_state"]["isostatic_excess"] == f["isostatic_excess"]
print("ok   generate --jam: %s (phi_c %.9f)" % (g["verdict"], g["phi_c"]))
PY

# Where the hard spheres hand over: at reduced pressure 1e6 by default when the soft stage follows,
# 1e12 when asked. The jamming point of the soft packing must not depend on it: the same basin,
# phi_c within the brackets (each <= --phi-tol 1e-6; measured 1.3e-9 apart).
"$JAMPACK" -q generate --n 200 --seed 2 --size-dist bi:0.5:1.4 --jam-pressure 1e12 --gap-tol 1e-9 -o j12.jpk --json > j12.json ||
  fail "generate --jam --jam-pressure 1e12 exited $?"
$PY - j.json j12.json <<'PY' || fail "generate --jam: the hand-over pressure"
import json, sys
a, b = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
pa, pb = a["hard_sphere"]["reduced_pressure"], b["hard_sphere"]["reduced_pressure"]
assert 1e6 <= pa < 1e7, pa
assert 1e12 <= pb < 1e13, pb
wa = a["jamming_point"]["phi_hi"] - a["jamming_point"]["phi_lo"]
wb = b["jamming_point"]["phi_hi"] - b["jamming_point"]["phi_lo"]
assert abs(a["phi_c"] - b["phi_c"]) <= max(wa, wb), (a["phi_c"], b["phi_c"], wa, wb)
assert a["final_state"]["isostatic_excess"] == b["final_state"]["isostatic_excess"]
print("ok   hand-over at p %.3g and %.3g: phi_c %.10f and %.10f" % (pa, pb, a["phi_c"], b["phi_c"]))
PY

"$JAMPACK" -q generate --n 200 --seed 2 --hard-sphere-only -o h.jpk --json > h.json || fail "--hard-sphere-only exited $?"
$PY - h.json <<'PY' || fail "generate --hard-sphere-only: verdict"
import json, sys
g = json.load(open(sys.argv[1]))
hs = g["hard_sphere"]
assert "jamming_point" not in g and "soft" not in g, list(g)
e = g["final_state"]["isostatic_excess"]
assert e == hs["isostatic_excess"], (e, hs["isostatic_excess"])
assert g["jammed"] == (e >= 0), (g["jammed"], e)
head = "JAMMED (hard spheres at reduced pressure" if e >= 0 else "NOT JAMMED: hard spheres at reduced pressure"
assert g["verdict"].startswith(head), g["verdict"]
assert g["final_state"]["soft"] is False
assert hs["reduced_pressure"] >= 1e12, hs["reduced_pressure"]  # the hard-sphere packing is the output
print("ok   generate --hard-sphere-only: %s" % g["verdict"])
PY

"$JAMPACK" -q generate --n 150 --phi 0.3 --seed 4 -o gas.jpk || fail "gas exited $?"
"$JAMPACK" -q compress gas.jpk --phi-c -o gasc.jpk --json > gasc.json || fail "compress --phi-c from a gas exited $?"
$PY - gasc.json <<'PY' || fail "compress --phi-c from a gas"
import json, sys
c = json.load(open(sys.argv[1]))
assert c["jammed"] is True and c["verdict"].startswith("JAMMED"), c["verdict"]
assert 0.62 < c["phi_c"] < 0.66, c["phi_c"]
assert 0 <= c["final_state"]["isostatic_excess"] <= 2, c["final_state"]
# The top-level figures describe the whole run: from the input's phi, with the bisection's
# trials counted (plus the zero-step minimisation that measures the returned packing).
assert abs(c["phi_initial"] - 0.3) < 1e-3 and c["phi"] == c["jamming_point"]["phi_hi"], (c["phi_initial"], c["phi"])
assert c["minimizations"] == c["jamming_point"]["minimizations"] + 1, (c["minimizations"], c["jamming_point"])
print("ok   compress --phi-c from phi 0.3: phi_c %.6f, %s" % (c["phi_c"], c["verdict"]))
PY

expect_failure hard_only_pressure x1.jpk "hard-sphere-only" generate --n 50 --hard-sphere-only --pressure 1e4 -o x1.jpk
expect_failure phi_tol_zero x2.jpk "phi-tol" generate --n 50 --phi-tol 0 -o x2.jpk
expect_failure phi_tol_big x3.jpk "phi-tol" generate --n 50 --phi-tol 0.5 -o x3.jpk
if [ "$failures" -ne 0 ]; then echo "jam_cli: $failures case(s) failed" >&2; exit 1; fi
echo "jam_cli: all cases ok"
