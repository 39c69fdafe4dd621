#!/usr/bin/env bash
# The soft stage from the command line: `generate --pressure/--sigma-zz` and
# `compress --phi/--pressure/--sigma-zz` reach their targets (pressure and sigma_zz to 1e-6
# relative, phi exactly), write the contact network, `--sigma-zz` strains only Lz (Lx, Ly bit for
# bit) and gives sigma_xx, sigma_yy < sigma_zz, `--phi` below the input decompresses (jammed at a
# lower pressure, unjammed with p = 0 far below phi_c), and bad soft-stage input fails with one error
# line and no output file.
# Usage: soft_cli.sh <jampack binary> <scratch dir>
set -uo pipefail
source "$(dirname "$0")/../support/cli.sh" "$1" "$2"  # JAMPACK, DIR, PY, cd "$DIR"; fail, expect_failure, finish

# generate: hard spheres to jamming, then Hertz glass to p = 2e4 Pa
"$JAMPACK" -q generate --n 300 --pressure 2e4 --seed 5 -o p.jpk --json > p.json 2> p.err || fail "generate --pressure exited $?"
$PY - p.json <<'PY' || fail "generate --pressure: summary"
import json, sys
d = json.load(open(sys.argv[1]))
s = d["soft"]
assert abs(s["pressure"] / 2e4 - 1) <= 1e-6, s["pressure"]
assert s["termination"] == "converged", s["termination"]
assert s["residual_force"] < 1e-9, s["residual_force"]
assert s["z_nonrattler"] > 6.0, s["z_nonrattler"]          # jammed: above isostatic
assert s["isostatic_excess"] >= 0, s["isostatic_excess"]
sig = s["sigma"]
assert abs((sig[0][0] + sig[1][1] + sig[2][2]) / 3 / s["pressure"] - 1) < 1e-9
print("ok   generate --pressure: p = %.9g Pa, Z' = %.3f" % (s["pressure"], s["z_nonrattler"]))
PY
grep -q '^contacts ' p.jpk || fail "state file has no contact section"

# compress the same state further, to a phi and to a pressure
"$JAMPACK" -q compress p.jpk --phi 0.66 -o c.jpk --json > c.json || fail "compress --phi exited $?"
$PY - c.json <<'PY' || fail "compress --phi: summary"
import json, sys
d = json.load(open(sys.argv[1]))
assert abs(d["phi"] - 0.66) < 1e-12, d["phi"]
assert d["pressure"] > 2e4
print("ok   compress --phi: phi = %.12f, p = %.6g Pa" % (d["phi"], d["pressure"]))
PY
# decompression: back from 0.66 to 0.65 the packing stays jammed at a lower pressure; far below
# phi_c (0.5) every contact opens: unjammed, p = 0 exactly
"$JAMPACK" -q compress c.jpk --phi 0.65 -o d.jpk --json > d.json || fail "compress --phi (decompression) exited $?"
"$JAMPACK" -q compress p.jpk --phi 0.5 -o g.jpk --json > g.json || fail "compress --phi 0.5 (decompression) exited $?"
$PY - c.json d.json g.json <<'PY' || fail "compress --phi (decompression): summary"
import json, sys
c, d, g = (json.load(open(f)) for f in sys.argv[1:4])
assert abs(d["phi"] - 0.65) < 1e-12, d["phi"]
assert 0 < d["pressure"] < c["pressure"], (d["pressure"], c["pressure"])
assert d["jammed"] is True and d["residual_force"] < 1e-9, (d["jammed"], d["residual_force"])
assert abs(g["phi"] - 0.5) < 1e-12 and g["pressure"] == 0 and g["contacts"] == 0, (g["phi"], g["pressure"], g["contacts"])
assert g["jammed"] is False and g["unjammed"] is True, (g["jammed"], g["unjammed"])
print("ok   compress --phi below the input: 0.66 -> 0.65 p = %.6g Pa (from %.6g), 0.5 unjammed" % (d["pressure"], c["pressure"]))
PY
"$JAMPACK" -q compress p.jpk --pressure 1e3 --law harmonic --epsilon 1e-6 --minimizer fire -o h.jpk --json > h.json || fail "compress harmonic exited $?"
$PY - h.json <<'PY' || fail "compress harmonic: summary"
import json, sys
d = json.load(open(sys.argv[1]))
assert abs(d["pressure"] / 1e3 - 1) <= 1e-6, d["pressure"]
print("ok   compress --pressure (harmonic, FIRE): p = %.9g Pa" % d["pressure"])
PY

# uniaxial: compress the same state along z only, to sigma_zz = 4e4 Pa
"$JAMPACK" -q compress p.jpk --sigma-zz 4e4 -o u.jpk --json > u.json || fail "compress --sigma-zz exited $?"
$PY - u.json p.jpk u.jpk <<'PY' || fail "compress --sigma-zz: summary"
import json, sys
d = json.load(open(sys.argv[1]))
sig = d["sigma"]
assert d["termination"] == "converged", d["termination"]
assert abs(sig[2][2] / 4e4 - 1) <= 1e-6, sig[2][2]
assert sig[0][0] < sig[2][2] and sig[1][1] < sig[2][2], sig
assert d["strain_zz"] > 0, d["strain_zz"]
assert d["residual_force"] < 1e-9, d["residual_force"]
def header(path):
    meta = box = None
    for line in open(path):
        if line.startswith("meta "): meta = json.loads(line[5:])
        if line.startswith("box "): box = line.split()[1:]; break
    return meta, box
_, b0 = header(sys.argv[2])
meta, b1 = header(sys.argv[3])
assert b1[0] == b0[0] and b1[4] == b0[4], (b0, b1)   # Lx, Ly: the same hexfloat text
assert all(float.fromhex(b1[k]) == 0 for k in (1, 2, 3, 5, 6, 7)), b1
lz0, lz = float.fromhex(b0[8]), float.fromhex(b1[8])
assert abs((1 - lz / lz0) / d["strain_zz"] - 1) < 1e-12, (lz0, lz, d["strain_zz"])
assert meta["options"]["target_sigma_zz_pa"] == 4e4, meta["options"]
print("ok   compress --sigma-zz: sigma_zz = %.9g Pa, sigma_xx/zz = %.4f, sigma_yy/zz = %.4f, eps_zz = %.3e"
      % (sig[2][2], sig[0][0] / sig[2][2], sig[1][1] / sig[2][2], d["strain_zz"]))
PY
# generate: hard spheres to jamming, then uniaxial Hertz compression to sigma_zz = 2e4 Pa. No
# anisotropy check here: compressed from p ~ 0 the packing jams during the uniaxial strain, and
# near jamming G/K -> 0, so the stress is isotropic up to finite-N scatter (measured: sigma_xx
# 2.3 % above sigma_zz for this seed).
"$JAMPACK" -q generate --n 200 --sigma-zz 2e4 --seed 6 -o g.jpk --json > g.json || fail "generate --sigma-zz exited $?"
$PY - g.json g.jpk <<'PY' || fail "generate --sigma-zz: summary"
import json, sys
s = json.load(open(sys.argv[1]))["soft"]
sig = s["sigma"]
assert s["termination"] == "converged", s["termination"]
assert abs(sig[2][2] / 2e4 - 1) <= 1e-6, sig[2][2]
assert s["residual_force"] < 1e-9, s["residual_force"]
for line in open(sys.argv[2]):
    if line.startswith("meta "):
        meta = json.loads(line[5:]); break
assert meta["options"]["target_sigma_zz_pa"] == 2e4, meta["options"]
assert "target_pressure_pa" not in meta["options"], meta["options"]
print("ok   generate --sigma-zz: sigma_zz = %.9g Pa, p = %.6g Pa" % (sig[2][2], s["pressure"]))
PY
expect_failure negative_pressure x1.jpk "pressure" compress p.jpk --pressure -5 -o x1.jpk
expect_failure phi_above_09 x2.jpk "0.9" compress p.jpk --phi 0.95 -o x2.jpk
expect_failure bad_law x4.jpk "--law" compress p.jpk --phi 0.66 --law foo -o x4.jpk
expect_failure bad_modulus x5.jpk "shear modulus" compress p.jpk --phi 0.66 --shear-modulus -1 -o x5.jpk
expect_failure no_target x6.jpk "--phi" compress p.jpk -o x6.jpk
# overlap delta/R = 0.5 between two spheres: beyond Hertz's validity
printf '# box 1e-3 1e-3 1e-3\n1e-4 1e-4 1e-4 1e-4\n2.5e-4 1e-4 1e-4 1e-4\n6e-4 6e-4 6e-4 1e-4\n' > deep.xyzr
expect_failure deep_overlap x7.jpk "overlap" compress deep.xyzr --pressure 1e3 -o x7.jpk
expect_failure negative_sigma_zz x8.jpk "sigma-zz" compress p.jpk --sigma-zz -5 -o x8.jpk
expect_failure nan_sigma_zz x9.jpk "sigma-zz" compress p.jpk --sigma-zz nan -o x9.jpk
expect_failure sigma_zz_and_pressure x10.jpk "sigma-zz" compress p.jpk --sigma-zz 1e5 --pressure 1e5 -o x10.jpk
expect_failure sigma_zz_and_phi x11.jpk "sigma-zz" compress p.jpk --sigma-zz 1e5 --phi 0.66 -o x11.jpk
expect_failure bad_strain_step x12.jpk "max strain step" compress p.jpk --sigma-zz 1e5 --max-strain-step 0.7 -o x12.jpk
expect_failure generate_negative_sigma_zz x13.jpk "sigma-zz" generate --n 50 --sigma-zz -1 -o x13.jpk
expect_failure generate_sigma_zz_and_pressure x14.jpk "sigma-zz" generate --n 50 --sigma-zz 1e4 --pressure 1e4 -o x14.jpk

if [ "$failures" -ne 0 ]; then echo "soft_cli: $failures case(s) failed" >&2; exit 1; fi
echo "soft_cli: all cases ok"
