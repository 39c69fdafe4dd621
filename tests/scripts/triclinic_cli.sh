#!/usr/bin/env bash
# Triclinic cells and shear-stabilised packings from the command line (issue 13, items 3 and 4):
#  - `generate --pressure P --relax-cell all`: a tilted cell, stress tensor p I (every component
#    within 1e-6 p), verdict "JAMMED, shear-stable" with the cell-shape count;
#  - LAMMPS (Debian lmp, `run 0`, pair granular hertz/material, the same law) reads the triclinic
#    data file and gives our virial stress tensor to 1e-8 of p, and ASE reads the extended XYZ
#    cell bit for bit;
#  - `generate --jam --relax-cell shape` ends at the jamming point, JAMMED, shear-stable,
#    isostatic with the cell shape free (excess 0..2), and `info` says the same;
#  - `compress --shear PLANE:1e-7` (the simple-shear protocol, each of yz, xz, xy) on a
#    shear-stabilised packing at 1 MPa changes the shear stress by C gamma, C the matching
#    diagonal entry of `moduli`'s relaxed C, to 1e-4 (measured 0.7-1.3e-5; at 100 kPa the
#    response of this N = 300 packing is already nonlinear at such strains: xz 2.7e-5, 2.9e-4,
#    3.3e-3 off at gamma = 1e-8, 1e-7, 1e-6, linear in gamma);
#    a large shear (0.6 in 6 steps) folds the tilt back into [-1/2, 1/2] of the edge;
#  - `compress --relax-cell shape` takes a triclinic input; bad combinations fail with one line.
# Usage: triclinic_cli.sh <jampack binary> <scratch dir>
set -uo pipefail
source "$(dirname "$0")/../support/cli.sh" "$1" "$2"  # JAMPACK, DIR, PY, cd "$DIR"; fail, expect_failure
command -v lmp >/dev/null || { echo "lmp (Debian lammps) not found" >&2; exit 1; }

"$JAMPACK" generate --n 300 --seed 3 --pressure 1e5 --relax-cell all --pressure-tol 1e-9 -o p.jpk --json > p.json 2> p.err ||
  fail "generate --relax-cell all exited $?"
"$JAMPACK" -q convert p.jpk --to lammps-data --density 2500 -o p.data || fail "convert --to lammps-data exited $?"
"$JAMPACK" -q convert p.jpk --to xyz -o p.xyz || fail "convert --to xyz exited $?"
"$JAMPACK" info p.jpk --json > pinfo.json || fail "info --json exited $?"
"$JAMPACK" -q convert p.jpk --to vtk -o p.vtp || fail "convert --to vtk exited $?"

cat > in.run0 <<'LMP'
units           si
atom_style      sphere
boundary        p p p
newton          off
comm_modify     vel yes
read_data       p.data
pair_style      granular
pair_coeff      * * hertz/material 69.6e9 0.0 0.2 tangential linear_nohistory 0.0 0.0
neighbor        2e-5 bin
compute         pv all pressure NULL virial
thermo_style    custom step c_pv[1] c_pv[2] c_pv[3] c_pv[4] c_pv[5] c_pv[6]
thermo_modify   format float %.17g
run             0
LMP
echo "write_dump       all custom lmp.dump id radius x y z modify sort id format float %.17g" >> in.run0
lmp -in in.run0 -log none -screen lmp.out > /dev/null 2>&1 || fail "lmp run 0 on the triclinic data file"
# LAMMPS's own triclinic dump (bounding-box bounds with tilts) read back: the same cell and verdict.
"$JAMPACK" -q import-lammps lmp.dump -o back.jpk || fail "import-lammps of the triclinic dump exited $?"
"$JAMPACK" info back.jpk --json > backinfo.json || fail "info of the imported dump exited $?"
$PY - pinfo.json backinfo.json <<'PY' || fail "triclinic dump: cell and verdict"
import json, sys
a, b = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
L = max(a["box"])
for k in range(3):
    assert abs(a["box"][k] - b["box"][k]) <= 1e-14 * L and abs(a["box_tilts"][k] - b["box_tilts"][k]) <= 1e-14 * L, (a["box"], b["box"], a["box_tilts"], b["box_tilts"])
assert b["contacts"]["n"] == a["contacts"]["n"] and b["contacts"]["isostatic_excess"] == a["contacts"]["isostatic_excess"], (a["contacts"], b["contacts"])
print("ok   LAMMPS triclinic dump read back: the same cell (to 1e-14), %d contacts" % b["contacts"]["n"])
PY

$PY - p.json pinfo.json lmp.out p.xyz p.vtp/particles.vtp <<'PY' || fail "triclinic stress, LAMMPS and ASE cross-checks"
import json, sys
import ase.io
g = json.load(open(sys.argv[1]))
info = json.load(open(sys.argv[2]))
p = 1e5
assert g["jammed"] is True and g["verdict"].startswith("JAMMED, shear-stable"), g["verdict"]
assert "with the cell shape free" in g["verdict"], g["verdict"]
s = g["soft"]["sigma"]
for a in range(3):
    for b in range(3):
        want = p if a == b else 0.0
        assert abs(s[a][b] - want) <= 1e-6 * p, (a, b, s[a][b])
tilts = info["box_tilts"]
assert max(abs(t) for t in tilts) > 1e-6 * info["box"][0], tilts  # the cell did shear
# LAMMPS: c_pv = xx yy zz xy xz yz, compressive positive like ours
out = open(sys.argv[3]).read().splitlines()
row = [k for k, l in enumerate(out) if l.split()[:2] == ["Step", "c_pv[1]"]]
assert row, "no thermo header from lmp"
v = [float(x) for x in out[row[0] + 1].split()[1:7]]
ours = [s[0][0], s[1][1], s[2][2], s[0][1], s[0][2], s[1][2]]
dev = max(abs(a - b) for a, b in zip(v, ours)) / p
assert dev <= 1e-8, (v, ours, dev)
# ASE: the cell rows are the cell vectors a, b, c (columns of our h)
atoms = ase.io.read(sys.argv[4])
cell = atoms.get_cell()
h = [[float(x) for x in r] for r in cell]
L = info["box"]
assert h[0][1] == 0.0 and h[0][2] == 0.0 and h[1][2] == 0.0, h  # a = (lx, 0, 0), b = (xy, ly, 0)
assert h[1][0] == tilts[0] and h[2][0] == tilts[1] and h[2][1] == tilts[2], (h, tilts)
assert len(atoms) == 300
# VTK: the cell vectors as field data, the same bits
import xml.etree.ElementTree as ET
cv = [d for d in ET.parse(sys.argv[5]).iter("DataArray") if d.get("Name") == "cell_vectors"]
assert cv, "no cell_vectors in particles.vtp"
vals = [float(x) for x in cv[0].text.split()]
assert vals == [x for row in h for x in row], (vals, h)
print("ok   --relax-cell all: %s; tilts %s m; LAMMPS stress within %.1e p; ASE and VTK cells exact" % (g["verdict"], tilts, dev))
PY

"$JAMPACK" generate --n 200 --seed 1 --relax-cell shape -o j.jpk --json > j.json 2> j.err ||
  fail "generate --jam --relax-cell shape exited $?"
"$JAMPACK" info j.jpk > jinfo.txt || fail "info exited $?"
$PY - j.json j.err jinfo.txt <<'PY' || fail "generate --jam --relax-cell shape: verdict"
import json, sys
g = json.load(open(sys.argv[1]))
assert g["jammed"] is True and g["verdict"].startswith("JAMMED, shear-stable: isostatic with the cell shape free"), g["verdict"]
f = g["final_state"]
assert 0 <= f["isostatic_excess"] <= 2 and f["residual_force"] <= 1e-6, f
assert g["jamming_point"]["isostatic_excess"] == f["isostatic_excess"], (g["jamming_point"], f)
info = open(sys.argv[3]).read()
assert g["verdict"] in info, info
print("ok   --jam --relax-cell shape: phi_c %.6f, %s" % (g["phi_c"], g["verdict"]))
PY

# A triclinic input compressed further with the shape relaxed: still a tilted, shear-stable packing.
"$JAMPACK" compress p.jpk --phi 0.65 --relax-cell shape -o c.jpk --json > c.json 2> c.err ||
  fail "compress a triclinic input exited $?"
$PY - c.json <<'PY' || fail "compress --relax-cell shape"
import json, sys
c = json.load(open(sys.argv[1]))
assert c["jammed"] is True and "shear-stable" in c["verdict"], c["verdict"]
assert abs(c["phi"] - 0.65) < 1e-9, c["phi"]
print("ok   compress --phi 0.65 --relax-cell shape on a triclinic input: %s" % c["verdict"])
PY

# The simple-shear protocol against the stiffness matrix (the input's stress is p I to 1e-9, so
# the rotation part of a simple shear leaves it unchanged).
"$JAMPACK" -q generate --n 300 --seed 3 --pressure 1e6 --relax-cell all --pressure-tol 1e-9 -o q.jpk --json > q.json ||
  fail "generate at 1 MPa exited $?"
"$JAMPACK" moduli q.jpk --json > qmod.json 2> qmod.err || fail "moduli of the triclinic packing exited $?"
for plane in yz xz xy; do
  "$JAMPACK" -q compress q.jpk --shear $plane:1e-7 -o sh_$plane.jpk --json > sh_$plane.json || fail "compress --shear $plane exited $?"
done
"$JAMPACK" -q compress p.jpk --shear xy:0.6 --shear-steps 6 -o big.jpk --json > big.json || fail "compress --shear xy:0.6 exited $?"
"$JAMPACK" info big.jpk --json > biginfo.json || fail "info exited $?"
$PY - q.json qmod.json big.json biginfo.json <<'PY' || fail "simple shear against the stiffness matrix"
import json, sys
s0 = json.load(open(sys.argv[1]))["soft"]["sigma"]
C = json.load(open(sys.argv[2]))["c_relaxed"]
for plane, (a, b), v in (("yz", (1, 2), 3), ("xz", (0, 2), 4), ("xy", (0, 1), 5)):
    g = json.load(open("sh_%s.json" % plane))
    st = g["shear"]["steps"]
    assert len(st) == 1 and st[0]["gamma"] == 1e-7 and g["shear"]["plane"] == plane, g["shear"]
    dtau = -(st[0]["sigma"][a][b] - s0[a][b])
    rel = dtau / 1e-7 / C[v][v] - 1
    assert abs(rel) < 1e-4, (plane, dtau / 1e-7, C[v][v], rel)
    print("ok   --shear %s:1e-7: d tau / gamma = %.8g Pa, relaxed C_%d%d = %.8g Pa (%+.1e)" % (plane, dtau / 1e-7, v + 1, v + 1, C[v][v], rel))
big = json.load(open(sys.argv[3])); info = json.load(open(sys.argv[4]))
assert [round(x["gamma"], 12) for x in big["shear"]["steps"]] == [0.1, 0.2, 0.3, 0.4, 0.5, 0.6], big["shear"]["steps"]
xy = info["box_tilts"][0]
assert abs(xy) <= 0.5 * info["box"][0] * (1 + 1e-12), info["box_tilts"]
assert big["jammed"] is True, big["verdict"]
print("ok   --shear xy:0.6 in 6 steps: tilt folded to %.3f of lx, p %.4g Pa, %s" % (xy / info["box"][0], big["pressure"], big["verdict"]))
PY

expect_failure shear_relax x6.jpk "relax-cell" compress p.jpk --shear xz:1e-3 --relax-cell shape -o x6.jpk
expect_failure shear_bad x7.jpk "plane must be" compress p.jpk --shear zz:1e-3 -o x7.jpk
expect_failure shear_big x8.jpk "strain" compress p.jpk --shear xz:2 -o x8.jpk
expect_failure all_at_phi x1.jpk "needs a --pressure" generate --n 50 --phi 0.65 --relax-cell all -o x1.jpk
expect_failure all_at_jam x2.jpk "needs a --pressure" generate --n 50 --relax-cell all -o x2.jpk
expect_failure bad_word x3.jpk "relax-cell" generate --n 50 --phi 0.65 --relax-cell sideways -o x3.jpk
expect_failure with_szz x4.jpk "sigma-zz" compress p.jpk --sigma-zz 1e5 --relax-cell shape -o x4.jpk
expect_failure dem_tilted x5.jpk "orthorhombic" dem p.jpk --steps 10 -o x5.jpk
if [ "$failures" -ne 0 ]; then echo "triclinic_cli: $failures case(s) failed" >&2; exit 1; fi
echo "triclinic_cli: all cases ok"
