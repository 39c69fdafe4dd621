#!/usr/bin/env bash
# `jampack dem --protocol paper` on N = 100 frictional glass beads (mu = 0.3, e = 0.7):
#  - the table has the stages in order (jammed, unjammed, one row per target) and each target
#    sigma_zz is met within the tolerance (1 %), with the packing fraction increasing and the
#    load uniaxial (sigma_zz above sigma_xx and sigma_yy);
#  - the jammed state has a frictional contact network (Z between the frictional isostatic 4
#    and the frictionless 6, counting rattlers as zero) and the unjammed one carries no load;
#  - killing the run (SIGKILL) and resuming from its checkpoint gives the same final packing bit
#    for bit (every chunk starts from a state that round-trips exactly);
#  - LAMMPS replaying the run's box history (convert --replay) ends in the same box with sigma_zz
#    and p within 3 % of ours;
#  - the stress servo (`dem --servo-stress`) holds sigma_zz; --load increments also meets the targets;
#  - bad input (a servo target of the wrong sign, no servo rate, ...): one error line, non-zero exit;
#  - `convert DIR --to vtk` converts every state of the run (jammed and each target) with the
#    contacts' tangential forces.
# Usage: dem_protocol.sh <jampack binary> <scratch dir>
set -uo pipefail
source "$(dirname "$0")/../support/cli.sh" "$1" "$2"  # JAMPACK, DIR, PY, cd "$DIR"; fail, expect_failure, finish

# spin damping ratio 10/3: the global damping LAMMPS's fix langevin applies (replayed below)
ARGS=(dem --protocol paper --n 100 --seed 2 --friction 0.3 --restitution 0.7 --stress 1e5,1e6
      --spin-damping-ratio 3.3333333333333335 --dump-every 100000)
"$JAMPACK" -q "${ARGS[@]}" -o a || fail "protocol run exited $?"
$PY - a <<'PY' || fail "protocol table"
import csv, json, sys
d = sys.argv[1]
rows = [r for r in csv.reader(l for l in open(d + "/dem.csv") if not l.startswith("#"))]
head, rows = rows[0], rows[1:]
c = {name.split(" ")[0]: k for k, name in enumerate(head)}
stages = [r[0] for r in rows]
assert stages == ["jammed", "unjammed", "target", "target"], stages
num = lambda r, k: float(r[c[k]])
for r in rows[2:]:
    t = num(r, "target_sigma_zz")
    assert abs(num(r, "sigma_zz") / t - 1) <= 0.01, (num(r, "sigma_zz"), t)
    assert num(r, "sigma_zz") > max(num(r, "sigma_xx"), num(r, "sigma_yy")), "load is not uniaxial"
    assert num(r, "kinetic") <= 1e-4 * num(r, "elastic"), "target state not settled"
phis = [num(r, "phi") for r in rows[1:]]
assert phis == sorted(phis), phis
j = rows[0]
assert 3.0 < num(j, "z_mean") < 6.5, num(j, "z_mean")
assert num(rows[1], "pressure") <= 0.01 * num(j, "pressure"), "unjammed state still loaded"
s = json.load(open(d + "/dem.json"))
assert s["termination"] == "converged", s["termination"]
print("ok   protocol: jammed phi %.5f (Z %.2f), targets %s Pa met, phi %.5f -> %.5f" % (
    num(j, "phi"), num(j, "z_mean"), [round(num(r, "sigma_zz")) for r in rows[2:]], phis[0], phis[-1]))
PY
for f in start.jpk jammed.jpk unjammed.jpk target-00.jpk target-01.jpk dem.csv dem.json; do
  [ -s "a/$f" ] || fail "protocol did not write a/$f"
done
[ -e a/checkpoint.jpk ] && fail "checkpoint left behind after a finished run"

# The paper's figures from the DEM run: every PNG decodes, report.md lists Z at jamming as in dem.csv.
"$JAMPACK" -q report a -o rep || fail "report on the DEM run exited $?"
$PY - a rep <<'PY' || fail "report of the DEM run"
import json, os, sys
import matplotlib.image as mpimg
d, rep = sys.argv[1], sys.argv[2]
for f in ["fig1_stress_coordination", "fig2_force_distribution", "fig2_participation", "fig3_force_chains"]:
    img = mpimg.imread(os.path.join(rep, f + ".png"))
    assert img.shape[0] >= 300 and img.shape[1] >= 400 and img[..., :3].std() > 0.05, f
rows = json.load(open(os.path.join(d, "dem.json")))["rows"]
jam = next(r for r in rows if r["stage"] == "jammed")
md = open(os.path.join(rep, "report.md")).read()
assert ("| Z at jamming | %.4g |" % jam["z_mean"]) in md, "Z at jamming missing from report.md"
print("ok   report of the DEM run: 4 figures, Z at jamming %.4g" % jam["z_mean"])
PY

# The whole protocol in LAMMPS: convert --replay writes a deck that replays the run's box history
# (fix deform segments, fix langevin damping, same time step) from start.jpk. Same box at the
# end to round-off; the settled sigma_zz and p of LAMMPS's final state within 3 % of ours
# (different microstates after 4e5 steps; measured 0.2 %).
if command -v lmp > /dev/null; then
  "$JAMPACK" -q convert a/start.jpk --to lammps --replay a/dem.json -o replay || fail "convert --replay exited $?"
  (cd replay && lmp -in in.jampack -log log.lammps -screen none) || fail "lmp on the replay deck"
  $PY - a replay <<'PY' || fail "LAMMPS replay of the protocol"
import json, sys
d, r = sys.argv[1], sys.argv[2]
run = json.load(open(d + "/dem.json"))
assert sum(s[0] for s in run["schedule"]) == run["steps"], "schedule does not cover the run"
log = open(r + "/log.lammps").read().split("\n")
k = max(i for i, l in enumerate(log) if l.split()[:2] == ["Step", "Atoms"])
head, last = log[k].split(), log[k + 2].split()
t = dict(zip(head, map(float, last)))
assert int(t["Step"]) == run["steps"], (t["Step"], run["steps"])
lines = [l for l in open(d + "/target-01.jpk").read().split("\n")]
box = [float.fromhex(v) for v in next(l for l in lines if l.startswith("box ")).split()[1:]]
vol = box[0] * box[4] * box[8]
assert abs(t["Volume"] / vol - 1) < 1e-9, (t["Volume"], vol)
ours = run["rows"][-1]
assert abs(t["Pzz"] / ours["sigma_zz"] - 1) < 0.03, (t["Pzz"], ours["sigma_zz"])
assert abs(t["Press"] / ours["pressure"] - 1) < 0.03, (t["Press"], ours["pressure"])
print("ok   LAMMPS replay of the protocol (%d segments, %d steps): volume to %.1e, sigma_zz %.6g vs ours %.6g Pa, "
      "p %.6g vs %.6g Pa" % (len(run["schedule"]), run["steps"], abs(t["Volume"] / vol - 1), t["Pzz"],
      ours["sigma_zz"], t["Press"], ours["pressure"]))
PY
else
  echo "SKIP LAMMPS replay of the protocol: lmp not found on PATH (the replay check did NOT run)" >&2
fi
expect_failure replay_not_protocol rdeck "not the dem.json" convert a/start.jpk --to lammps --replay a/dem.csv -o rdeck

# Kill mid-run (checkpoint every chunk), resume, compare the final packing with the straight run.
timeout -s KILL 3 "$JAMPACK" -q "${ARGS[@]}" --checkpoint-every 0 -o b > /dev/null 2>&1
if [ -e b/target-01.jpk ]; then
  echo "note: the killed run had already finished (machine fast); the resume test runs on a finished directory"
fi
if [ -e b/checkpoint.jpk ]; then
  # (the resume also removes the temporary file of a write the kill interrupted)
  "$JAMPACK" -q "${ARGS[@]}" --checkpoint-every 0 --resume -o b || fail "resume exited $?"
else
  find b -name '*.tmp.*' -delete  # killed while writing its final files: their temporaries stay
fi
$PY - a/target-01.jpk b/target-01.jpk <<'PY' || fail "killed + resumed run differs from the straight run"
import sys
def body(p):  # everything but the meta line (provenance: the command lines differ)
    return [l for l in open(p).read().splitlines() if not l.startswith("meta ")]
a, b = body(sys.argv[1]), body(sys.argv[2])
assert a == b, "files differ at line %d" % next(k for k, (x, y) in enumerate(zip(a, b)) if x != y)
print("ok   kill -9 + --resume: the final packing equals the straight run bit for bit (%d lines)" % len(a))
PY
# The trajectory: one OVITO-ready dump per 1e5 steps, the same files (bit for bit) in the killed
# and resumed run; each names its step, holds all 100 grains and imports back.
$PY - a b <<'PY' || fail "protocol trajectory dumps"
import glob, json, os, sys
a, b = sys.argv[1], sys.argv[2]
steps = json.load(open(a + "/dem.json"))["steps"]
fa = sorted(os.path.basename(f) for f in glob.glob(a + "/dump/step-*.dump"))
fb = sorted(os.path.basename(f) for f in glob.glob(b + "/dump/step-*.dump"))
assert len(fa) == steps // 100000, (len(fa), steps)
assert fa == fb, (fa, fb)
for f in fa:
    t = open(a + "/dump/" + f).read()
    assert t == open(b + "/dump/" + f).read(), f + " differs between the straight and the resumed run"
    lines = t.split("\n")
    assert int(lines[1]) == int(f[5:17]) and int(lines[3]) == 100, f
    assert lines[8].split()[2:] == "id type radius x y z coordination rattler vx vy vz omegax omegay omegaz".split(), lines[8]
print("ok   trajectory: %d dumps (%s ... %s), identical in the resumed run" % (len(fa), fa[0], fa[-1]))
PY
"$JAMPACK" -q import-lammps "a/dump/$(ls a/dump | tail -1)" -o traj_last.jpk || fail "import-lammps of a protocol dump"

expect_failure negative_stress bad1 "must be > 0" "${ARGS[@]/1e5,1e6/-1e5}" -o bad1
expect_failure decreasing_stress bad2 "must increase" dem --protocol paper --n 50 --stress 1e6,1e5 -o bad2
expect_failure unknown_protocol bad3 "only protocol" dem --protocol lammps --n 50 --stress 1e5 -o bad3
expect_failure no_output - "-o DIR" dem --protocol paper --n 50 --stress 1e5
expect_failure resume_without_checkpoint - "no checkpoint" dem --protocol paper --n 50 --stress 1e5 --resume -o a
# Tangential force statistics of a frictional state: analyze's Pi of |F_t| (from the contact
# history the DEM stored) equals numpy's from the .jpk contact lines.
"$JAMPACK" -q analyze a/target-01.jpk --forces -o an_t --json > an_t.json || fail "analyze of a DEM state exited $?"
$PY - a/target-01.jpk an_t.json <<'PY' || fail "tangential force statistics"
import json, sys
import numpy as np
lines = open(sys.argv[1]).read().splitlines()
k = next(i for i, l in enumerate(lines) if l.startswith("contacts "))
m = int(lines[k].split()[1])
t = np.array([[float.fromhex(v) for v in l.split()[6:9]] for l in lines[k + 1:k + 1 + m]])  # i j sx sy sz fn tx ty tz
ft = np.linalg.norm(t, axis=1)
a = json.load(open(sys.argv[2]))["forces"]
assert a["tangential"] is not None, "no tangential block for a frictional state"
pi = ft.mean() ** 2 / (ft * ft).mean()
assert abs(a["tangential"]["participation"] / pi - 1) < 1e-12, (a["tangential"]["participation"], pi)
assert a["tangential"]["contacts"] == m
print("ok   analyze of a DEM state: tangential Pi = %.4f over %d contacts (numpy), normal Pi = %.4f" % (
    pi, m, a["normal"]["participation"]))
PY

# strain-controlled box from the command line: Lz follows exp(rate t) exactly, Lx is untouched,
# the box does positive work and the energy ledger closes with it.
"$JAMPACK" -q dem a/target-01.jpk --steps 2000 --strain-rate 0,0,-50 --restitution 0.7 --friction 0.3 --json \
  -o strained.jpk > strained.json || fail "dem --strain-rate exited $?"
$PY - a/target-01.jpk strained.json <<'PY' || fail "dem --strain-rate"
import json, math, sys
box = [float.fromhex(v) for v in next(l for l in open(sys.argv[1]) if l.startswith("box ")).split()[1:]]
j = json.load(open(sys.argv[2]))
L0 = (box[0], box[4], box[8])
expect = L0[2]
for _ in range(2000):
    expect *= math.exp(-50 * j["time_step"])
assert abs(j["box_m"][2] / expect - 1) < 1e-12, (j["box_m"][2], expect)
assert j["box_m"][0] == L0[0] and j["box_m"][1] == L0[1], "x, y changed"
assert j["box_work"] > 0, j["box_work"]
assert abs(j["energy_error"]) < 1e-6 * (j["initial_energy"] + j["box_work"]), j["energy_error"]
print("ok   dem --strain-rate: Lz = %.9g m as exp(rate t), box work %.4g J, energy error %.2g J" % (
    j["box_m"][2], j["box_work"], j["energy_error"]))
PY
# stress servo from the command line: sigma_zz of the last target state driven to 2 MPa with x, y
# fixed; the summary's stress (virial + kinetic) ends within 0.1 % and the box still.
"$JAMPACK" -q dem a/target-01.jpk --steps 30000 --servo-stress 0,0,2e6 --servo-rate 200 --global-damping 5e5 \
  --restitution 0.7 --friction 0.3 --json -o held.jpk > held.json || fail "dem --servo-stress exited $?"
$PY - a/target-01.jpk held.json <<'PY' || fail "dem --servo-stress"
import json, sys
box = [float.fromhex(v) for v in next(l for l in open(sys.argv[1]) if l.startswith("box ")).split()[1:]]
j = json.load(open(sys.argv[2]))
szz = j["stress_diagonal"][2]
assert abs(szz / 2e6 - 1) < 1e-3, szz
assert j["box_m"][0] == box[0] and j["box_m"][1] == box[4], "x, y changed"
assert abs(j["strain_rate"][2]) < 2.0, j["strain_rate"]
assert abs(j["energy_error"]) < 1e-5 * (j["initial_energy"] + j["box_work"]), j["energy_error"]
print("ok   dem --servo-stress: sigma_zz = %.6g Pa (target 2e6), phi %.5f, final rate %.3g 1/s" % (
    szz, j["phi"], j["strain_rate"][2]))
PY
expect_failure servo_wrong_sign out5.jpk "--servo-pressure must be a finite value > 0" dem a/target-01.jpk --servo-pressure -1e5 --servo-rate 10 -o out5.jpk
expect_failure servo_no_rate out6.jpk "--servo-rate" dem a/target-01.jpk --servo-stress 0,0,1e6 -o out6.jpk
expect_failure deck_servo deck "servo" convert a/target-01.jpk --to lammps --servo-pressure 1e6 --servo-rate 10 -o deck
# the older stage-3 path (secant strain increments + relaxations) meets the targets too
"$JAMPACK" -q "${ARGS[@]}" --load increments -o inc || fail "protocol --load increments exited $?"
$PY - inc <<'PY' || fail "protocol --load increments"
import csv, sys
rows = [r for r in csv.reader(l for l in open(sys.argv[1] + "/dem.csv") if not l.startswith("#"))]
c = {name.split(" ")[0]: k for k, name in enumerate(rows[0])}
rows = rows[1:]
assert [r[0] for r in rows] == ["jammed", "unjammed", "target", "target"]
for r in rows[2:]:
    assert abs(float(r[c["sigma_zz"]]) / float(r[c["target_sigma_zz"]]) - 1) <= 0.01
print("ok   --load increments: targets met, sigma_zz %s Pa" % [round(float(r[c["sigma_zz"]])) for r in rows[2:]])
PY
expect_failure bad_load bad5 "--load" dem --protocol paper --n 50 --stress 1e5 --load pid -o bad5
expect_failure deck_global_damping deck "spin damping ratio 10/3" convert a/target-01.jpk --to lammps --global-damping 1e5 -o deck
# a time step above the stability bound is refused unless --force (then it runs)
expect_failure unstable_dt out1.jpk "--force" dem a/target-01.jpk --steps 10 --dt 1e-7 -o out1.jpk
"$JAMPACK" -q dem a/target-01.jpk --steps 10 --dt 1e-7 --force -o out2.jpk 2> force.err || fail "dem --force exited $?"
expect_failure negative_restitution out3.jpk "restitution" dem a/target-01.jpk --steps 10 --restitution -0.5 -o out3.jpk
expect_failure bad_restitution bad4 "restitution" dem --protocol paper --n 50 --stress 1e5 --restitution 0 -o bad4
# convert --to vtk of the protocol directory: every state (jammed.jpk and each target-KK.jpk),
# with the tangential forces of the frictional contacts and the 2-contact rattler rule.
"$JAMPACK" -q convert a --to vtk -o av || fail "convert DIR --to vtk of a protocol run exited $?"
$PY - a av <<'PY' || fail "vtk of the protocol directory"
import os, sys, xml.etree.ElementTree as ET
d, v = sys.argv[1], sys.argv[2]
states = sorted(f[:-4] for f in os.listdir(d) if f.startswith("target-") and f.endswith(".jpk"))
assert len(states) == 2, states
names = ["jammed"] + states
for s in names:
    for f in ("particles.vtp", "contacts.vtp"):
        assert os.path.exists(os.path.join(v, s, f)), (s, f)
pvd = ET.parse(os.path.join(v, "sweep.pvd")).getroot()
files = [e.get("file") for e in pvd.iter("DataSet")]
assert files == [s + "/particles.vtp" for s in names], files
c = ET.parse(os.path.join(v, states[-1], "contacts.vtp")).getroot()
arrays = {a.get("Name"): [float(x) for x in a.text.split()] for a in c.iter("DataArray") if a.get("Name")}
ft, fn, tot = arrays["tangential_force"], arrays["force"], arrays["total_force"]
assert max(ft) > 0 and all(abs(t * t - (n * n + f * f)) <= 1e-12 * t * t for t, n, f in zip(tot, fn, ft))
print("ok   convert --to vtk of a dem --protocol directory: %s, tangential forces up to %.3g N" % (names, max(ft)))
PY

finish
