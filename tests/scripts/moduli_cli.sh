#!/usr/bin/env bash
# `jampack moduli` from the command line: a jammed Hertz packing gives relaxed moduli below the
# affine ones (K, G), G/G_aff small and K/K_aff of order one, the law is taken from the file's
# provenance, text and JSON outputs agree; a state out of force balance is refused with a
# message that says so (and names --force), and --force computes it with a warning; --modes:
# the 20 lowest Hessian eigenvalues ascending and positive, no zero mode (jammed), in JSON and
# text, --modes 0 turns them off, --modes -1 is refused.
# Usage: moduli_cli.sh <jampack binary> <scratch dir>
set -uo pipefail
source "$(dirname "$0")/../support/cli.sh" "$1" "$2"  # JAMPACK, DIR, PY, cd "$DIR"; fail, expect_failure, finish

"$JAMPACK" -q generate --n 300 --pressure 1e5 --seed 5 -o p.jpk || fail "generate exited $?"
"$JAMPACK" -q moduli p.jpk --json > m.json || fail "moduli --json exited $?"
$PY - m.json <<'PY' || fail "moduli --json: summary"
import json, sys
d = json.load(open(sys.argv[1]))
assert d["n"] == 300
assert abs(d["pressure"] / 1e5 - 1) < 1e-5, d["pressure"]
assert d["residual_force"] < 1e-9, d["residual_force"]
assert "from the file's law line" in d["law"], d["law"]
assert d["bulk"] <= d["bulk_affine"] * (1 + 1e-9) and d["shear"] <= d["shear_affine"] * (1 + 1e-9)
assert 0.5 < d["bulk"] / d["bulk_affine"] <= 1.0, d["bulk"] / d["bulk_affine"]
assert d["shear"] / d["shear_affine"] < 0.2, d["shear"] / d["shear_affine"]
assert abs(d["g_over_k_affine"] - 0.6) < 0.1, d["g_over_k_affine"]   # isotropic affine frictionless: 3/5
assert d["positive_definite"] and not d["regularized"]
assert d["emt"]["bulk"] > 0 and abs(d["emt"]["shear_frictionless"] / d["emt"]["bulk"] - 0.6) < 1e-12
assert len(d["c_relaxed"]) == 6 and len(d["c_relaxed"][0]) == 6
assert d["dofs"] == 3 * (d["n_nonrattlers"] - 1)
m = d["modes"]
ev = m["eigenvalues_n_per_m"]
assert m["termination"] == "converged" and len(ev) == 20, m
assert all(a <= b for a, b in zip(ev, ev[1:])) and ev[0] > m["zero_threshold_n_per_m"] > 0, ev
assert m["zero_modes"] == 0 and m["negative_modes"] == 0 and m["jammed"], m
# The modes reuse the moduli's CHOLMOD factor (one grain pinned): shift-invert at sigma = 0.
assert m["factor_reused"] and m["sigma_n_per_m"] == 0 and m["factor_seconds"] == 0, m
assert m["dofs"] == 3 * d["n_nonrattlers"], m["dofs"]
print("ok   moduli --json: K = %.4g Pa (K/K_aff %.3f), G = %.4g Pa (G/G_aff %.4f), %s" % (
    d["bulk"], d["bulk"] / d["bulk_affine"], d["shear"], d["shear"] / d["shear_affine"], d["solver"]))
PY
"$JAMPACK" -q moduli p.jpk > m.txt || fail "moduli (text) exited $?"
for key in "K  " "G  " "C relaxed" "verdict" "EMT" "lowest modes" "zero modes       0 beyond" "certificate      jammed"; do grep -q "$key" m.txt || fail "text output has no '$key'"; done
"$JAMPACK" -q moduli p.jpk --solver eigen --json > e.json || fail "moduli --solver eigen exited $?"
$PY - m.json e.json <<'PY' || fail "cholmod and eigen disagree"
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
for k in ("bulk", "shear"):
    assert abs(a[k] / b[k] - 1) < 1e-9, (k, a[k], b[k])
# With the eigen solver there is no CHOLMOD factor to reuse: the modes factorise H - sigma I
# themselves (sigma < 0), and give the same eigenvalues as the reused factor at sigma = 0.
ma, mb = a["modes"], b["modes"]
assert not mb["factor_reused"] and mb["sigma_n_per_m"] < 0, mb
ea, eb = ma["eigenvalues_n_per_m"], mb["eigenvalues_n_per_m"]
assert len(ea) == len(eb) == 20 and max(abs(x / y - 1) for x, y in zip(ea, eb)) < 1e-10, (ea, eb)
print("ok   cholmod and eigen-ldlt agree: G %.12g / %.12g; lowest modes, reused factor and own: %.2e apart" % (
    a["shear"], b["shear"], max(abs(x / y - 1) for x, y in zip(ea, eb))))
PY

# Out of force balance: move one particle by 1e-3 of a radius (extended XYZ keeps 17 digits).
"$JAMPACK" -q convert p.jpk -o p.xyz || fail "convert exited $?"
$PY - p.xyz q.xyz <<'PY' || fail "perturbing the state"
import sys
lines = open(sys.argv[1]).read().splitlines()
f = lines[2].split()
f[1] = repr(float(f[1]) + 1e-3 * float(f[4]))
lines[2] = " ".join(f)
open(sys.argv[2], "w").write("\n".join(lines) + "\n")
PY
"$JAMPACK" moduli q.xyz > q.out 2> q.err; rc=$?
if [ "$rc" -eq 0 ] || ! grep -q "^jampack: error: .*not in force balance.*--force" q.err || [ -s q.out ]; then
  fail "unbalanced state accepted or unclear message: rc=$rc $(cat q.err)"
else
  echo "ok   unbalanced state refused: $(cat q.err)"
fi
"$JAMPACK" moduli q.xyz --force --json > f.json 2> f.err || fail "moduli --force exited $?"
grep -q "WARNING" f.err || fail "--force gave no warning"
$PY - f.json <<'PY' || fail "--force summary"
import json, sys
d = json.load(open(sys.argv[1]))
assert d["forced"] and d["residual_force"] > 1e-6 and "WARNING" in d["message"], d["message"]
print("ok   --force: residual %.3g, %s" % (d["residual_force"], d["message"]))
PY
"$JAMPACK" -q moduli p.jpk --modes 0 --json > m0.json || fail "moduli --modes 0 exited $?"
$PY -c 'import json, sys; assert json.load(open(sys.argv[1]))["modes"] is None' m0.json || fail "--modes 0 still computed modes"
# Bad options: one error line.
"$JAMPACK" moduli p.jpk --modes -1 > /dev/null 2> k.err; rc=$?
{ [ "$rc" -ne 0 ] && [ "$(wc -l < k.err)" -eq 1 ] && grep -q -- "--modes" k.err; } || fail "bad --modes: rc=$rc $(cat k.err)"
"$JAMPACK" moduli p.jpk --solver nope > /dev/null 2> s.err; rc=$?
{ [ "$rc" -ne 0 ] && [ "$(wc -l < s.err)" -eq 1 ] && grep -q "solver" s.err; } || fail "bad --solver: rc=$rc $(cat s.err)"

if [ "$failures" -ne 0 ]; then echo "$failures failure(s)"; exit 1; fi
echo "all moduli CLI checks passed"
