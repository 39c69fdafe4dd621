#!/usr/bin/env bash
# `jampack report` on a small sweep: every figure exists as PNG (decoded: a real image of
# sensible size with more than one colour) and SVG (parsed as XML); report.md lists the sweep's
# fitted beta, theta and phi_c as recorded in sweep.json, and the participation numbers of the
# analysed states; report.html exists. Bad input: a directory that is not a sweep, a sweep run
# with --no-states.
# Usage: report_cli.sh <jampack binary> <scratch dir>
set -uo pipefail
source "$(dirname "$0")/../support/cli.sh" "$1" "$2"  # JAMPACK, DIR, PY, cd "$DIR"; fail, expect_failure, finish

"$JAMPACK" -q sweep --n 200 --seeds 1..1 --dphi 1e-3:1e-1:5 --bootstrap 20 -o sw || fail "sweep exited $?"
"$JAMPACK" -q report sw -o rep || fail "report exited $?"
$PY - sw rep <<'PY' || fail "report: figures and numbers"
import json, os, sys
import xml.etree.ElementTree as ET
import matplotlib.image as mpimg
sw, rep = sys.argv[1], sys.argv[2]
figs = ["fig1_stress_coordination", "fig2_force_distribution", "fig2_participation", "fig3_force_chains"]
for f in figs:
    png = os.path.join(rep, f + ".png")
    img = mpimg.imread(png)  # decodes the PNG; raises on a corrupt file
    h, w = img.shape[:2]
    assert h >= 300 and w >= 400, (f, img.shape)
    assert img[..., :3].std() > 0.05, "%s looks blank" % f
    root = ET.parse(os.path.join(rep, f + ".svg")).getroot()
    assert root.tag.endswith("svg"), root.tag
s = json.load(open(os.path.join(sw, "seed-0001", "sweep.json")))
md = open(os.path.join(rep, "report.md")).read()
fp, fz = s["fit_p_fixed"], s["fit_z"]
for name, value in [("beta", fp["exponent"]), ("theta", fz["exponent"])]:
    text = "%.4g" % value
    assert text in md, "report.md does not list %s = %s" % (name, text)
assert ("%.6g" % s["phi_c"]) in md, "phi_c missing"
index = json.load(open(os.path.join(rep, "data", "index.json")))
states = index["packings"][0]["states"]
assert len(states) == 1 + len(s["rows"]), (len(states), len(s["rows"]))
for st in states:
    a = json.load(open(os.path.join(st["analysis"], "analysis.json")))
    assert abs(a["forces"]["normal"]["participation"] - st["participation"]) == 0
    assert ("%.4f" % st["participation"]) in md
    assert 0.3 < st["participation"] < 1.0, st["participation"]
html = open(os.path.join(rep, "report.html")).read()
assert html.count("<img") == len(figs), html.count("<img")
print("ok   report: 4 figures (PNG + SVG), beta %.4g, theta %.4g, phi_c %.6g, %d states" % (
    fp["exponent"], fz["exponent"], s["phi_c"], len(states)))
PY

mkdir -p empty
expect_failure not_a_sweep - "no sweep.json" report empty -o bad1
[ -e bad1 ] && fail "bad1 was created by a failing run"
# --dos: the vibrational density of states of every state, figure 4, and each D normalised
# (sum D d_omega = 1), omega* within (0, omega_max], growing with the stress from the lowest to the
# highest state (the low-frequency modes deplete with compression).
"$JAMPACK" -q report sw -o repd --dos || fail "report --dos exited $?"
$PY - repd <<'PY' || fail "report --dos: D(omega) and figure 4"
import csv, json, os, sys
rep = sys.argv[1]
idx = json.load(open(os.path.join(rep, "data", "index.json")))
sts = sorted(idx["packings"][0]["states"], key=lambda s: s["pressure_pa"])
for st in sts:
    d = st["dos"]
    rows = [r for r in csv.reader(open(d["file"])) if r and not r[0].startswith("#")][1:]
    total = sum((float(r[1]) - float(r[0])) * float(r[2]) for r in rows)
    assert abs(total - 1) < 1e-6, (d["file"], total)
    assert 0 < d["omega_star_rad_s"] <= d["omega_max_rad_s"], d
assert sts[-1]["dos"]["omega_star_rad_s"] > sts[0]["dos"]["omega_star_rad_s"], [s["dos"] for s in sts]
for ext in ("png", "svg"):
    assert os.path.getsize(os.path.join(rep, "fig4_dos." + ext)) > 1000
assert "fig4_dos.png" in open(os.path.join(rep, "report.md")).read()
print("ok   report --dos: %d spectra, omega* %.4g -> %.4g rad/s, figure 4" % (
    len(sts), sts[0]["dos"]["omega_star_rad_s"], sts[-1]["dos"]["omega_star_rad_s"]))
PY
"$JAMPACK" -q sweep --n 100 --seeds 1..1 --dphi 1e-3:1e-2:2 --bootstrap 0 --no-states -o nostates || fail "sweep --no-states exited $?"
expect_failure no_states bad2 "without --no-states" report nostates -o bad2
expect_failure missing_dir bad3 "not a directory" report nowhere -o bad3
finish
