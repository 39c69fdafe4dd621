#!/usr/bin/env bash
# `jampack convert --to vtk` and the LAMMPS dump, read back with independent Python readers:
#  - a soft Hertz packing (N = 100, p = 1e5 Pa, with rattlers) gives particles.vtp with N points, radii equal to
#    those of the XYZ export, positions equal to the wrapped XYZ positions; contacts.vtp with one
#    line per force-bearing contact (the count `jampack moduli` reports) whose virial
#    sum F |d| / (3V) (force array times line length) equals the pressure `moduli` and
#    `generate` report to 1e-10; coordinations sum to twice the lines; every rattler has fewer
#    than 4 contacts among non-rattlers and every other particle at least 4 (recursive rule),
#    and the rattlers are as many as `moduli` removes;
#  - the contact law comes from the file's provenance (a harmonic state: F = (eps/s)(delta/s),
#    s = R_i + R_j) unless given on the command line (--epsilon twice as large doubles F);
#  - a sweep directory and an ensemble directory give one VTK pair per state and sweep.pvd /
#    sweep-contacts.pvd with one entry per state, phi (= sweep.csv) increasing;
#  - `convert in.jpk -o out.dump` writes positions, radii (1e-12) and box bounds of the XYZ export,
#    and coordination columns equal to the VTK ones; the dump reads back (`convert` to XYZ), and
#    LAMMPS' read_dump (box yes) takes the same box and positions from it;
#  - bad input fails with one error line, a non-zero exit and no output.
# Usage: vtk_cli.sh <jampack binary> <scratch dir>
set -uo pipefail
source "$(dirname "$0")/../support/cli.sh" "$1" "$2"  # JAMPACK, DIR, PY, cd "$DIR"; fail, expect_failure, finish

"$JAMPACK" -q generate --n 100 --pressure 1e5 --seed 1 -o p.jpk --json > g.json || fail "generate exited $?"
"$JAMPACK" -q convert p.jpk --to vtk -o v/ || fail "convert --to vtk exited $?"
"$JAMPACK" -q convert p.jpk -o p.xyz || fail "convert to xyz exited $?"
"$JAMPACK" -q convert p.jpk -o p.dump || fail "convert to dump exited $?"
"$JAMPACK" -q convert p.dump -o back.xyz || fail "convert dump to xyz exited $?"
"$JAMPACK" -q moduli p.jpk --json > m.json || fail "moduli exited $?"
"$JAMPACK" -q analyze p.jpk --chains -o an/ || fail "analyze exited $?"

$PY - <<'PY' || fail "vtk files of one state"
import json, math
import xml.etree.ElementTree as ET
import numpy as np

def xyz(path):
    lines = open(path).read().splitlines()
    lat = lines[1].split('Lattice="')[1].split('"')[0].split()
    L = np.array([float(lat[0]), float(lat[4]), float(lat[8])])
    rows = np.array([[float(v) for v in l.split()[1:5]] for l in lines[2:2 + int(lines[0])]])
    return L, rows[:, :3], rows[:, 3]

def arrays(path):
    piece = ET.parse(path).getroot().find("PolyData/Piece")
    out = {a.get("Name"): np.array(a.text.split(), dtype=float) for a in piece.iter("DataArray") if a.get("Name")}
    out["points"] = np.array(piece.find("Points/DataArray").text.split(), dtype=float).reshape(-1, 3)
    return piece, out

L, pos, rad = xyz("p.xyz")
n = len(rad)
g, m = json.load(open("g.json")), json.load(open("m.json"))
pp, P = arrays("v/particles.vtp")
pc, C = arrays("v/contacts.vtp")
assert n == 100 and int(pp.get("NumberOfPoints")) == n and len(P["points"]) == n, pp.attrib
assert np.all(np.abs(P["radius"] / rad - 1) <= 1e-12), "radius array differs from the xyz radii"
wrapped = np.mod(pos, L)
assert np.all(np.abs(P["points"] - wrapped) <= 1e-12 * L), "points are not the wrapped centres"
assert np.all(P["points"] >= 0) and np.all(P["points"] < L)
assert list(P["id"]) == list(range(n))
lines = int(pc.get("NumberOfLines"))
assert lines == m["contacts"] and lines > 0, (lines, m["contacts"])
assert len(C["force"]) == lines and np.all(C["force"] > 0) and np.all(C["overlap"] > 0)
seg = C["points"].reshape(-1, 2, 3)
length = np.linalg.norm(seg[:, 1] - seg[:, 0], axis=1)
rsum = rad[C["i"].astype(int)] + rad[C["j"].astype(int)]
assert np.all(np.abs(length - (rsum - C["overlap"])) <= 1e-12 * rsum), "line length != R_i + R_j - overlap"
V = L.prod()
p_virial = (C["force"] * length).sum() / (3 * V)
for name, ref in (("moduli", m["pressure"]), ("generate", g["soft"]["pressure"])):
    assert abs(p_virial / ref - 1) <= 1e-10, (name, p_virial, ref)
z, r = P["coordination"], P["rattler"]
ci, cj = C["i"].astype(int), C["j"].astype(int)
assert np.all(z == np.bincount(ci, minlength=n) + np.bincount(cj, minlength=n)) and z.sum() == 2 * lines
# contacts of each particle with non-rattlers
live = np.bincount(ci[r[cj] == 0], minlength=n) + np.bincount(cj[r[ci] == 0], minlength=n)
assert np.all(live[r == 1] < 4), "a rattler with 4 or more contacts among non-rattlers"
assert np.all(live[r == 0] >= 4), "a non-rattler with fewer than 4 contacts among non-rattlers"
assert 0 < int((r == 1).sum()) == m["n_rattlers"], (int((r == 1).sum()), m["n_rattlers"])
print("ok   vtk: %d points, %d lines, virial p = %.12g Pa (moduli %.12g), %d rattlers" % (
    n, lines, p_virial, m["pressure"], int((r == 1).sum())))

# The dump: OVITO's column names, box bounds, wrapped positions, radii, coordination.
text = open("p.dump").read().splitlines()
assert text[0] == "ITEM: TIMESTEP" and text[2] == "ITEM: NUMBER OF ATOMS" and int(text[3]) == n
assert text[4] == "ITEM: BOX BOUNDS pp pp pp"
bounds = np.array([[float(v) for v in text[5 + k].split()] for k in range(3)])
assert np.all(bounds[:, 0] == 0) and np.all(np.abs(bounds[:, 1] / L - 1) <= 1e-15), bounds
cols = text[8].split()[2:]
assert cols == ["id", "type", "radius", "x", "y", "z", "coordination", "rattler"], cols
d = np.loadtxt("p.dump", skiprows=9)
assert d.shape == (n, 8) and list(d[:, 0]) == list(range(1, n + 1))
assert np.all(np.abs(d[:, 2] / rad - 1) <= 1e-12), "dump radii"
assert np.all(np.abs(d[:, 3:6] - wrapped) <= 1e-12 * L), "dump positions"
assert np.all(d[:, 6] == z) and np.all(d[:, 7] == r), "dump coordination/rattler differ from the vtk ones"
L2, pos2, rad2 = xyz("back.xyz")
assert np.all(L2 == L) and np.all(np.abs(rad2 / rad - 1) <= 1e-15) and np.all(np.abs(pos2 - wrapped) <= 1e-15 * L)
print("ok   dump: %d atoms, box, positions, radii and coordination agree; reads back" % n)
# force-chain flags: the particles' `chain` array equals analyze's per-grain flag, and the
# contacts flagged are exactly analyze's chain contacts (count) with forces above the mean
an = np.loadtxt("an/particles.csv", delimiter=",", comments="#", skiprows=3)
assert np.all(P["chain"] == an[:, 4]), "vtk chain flags differ from analyze"
import json
ch = json.load(open("an/analysis.json"))["chains"]
assert int(C["chain"].sum()) == ch["chain_contacts"], (C["chain"].sum(), ch["chain_contacts"])
assert np.all(C["force"][C["chain"] == 1] > C["force"].mean()), "a chain contact below the mean force"
print("ok   vtk chain arrays: %d grains, %d contacts on %d chains, as analyze" % (P["chain"].sum(), C["chain"].sum(), ch["count"]))
PY

# LAMMPS reads the dump into another packing (h.data: the harmonic state, another box).
cat > in.read_dump <<'LMP'
units si
atom_style sphere
boundary p p p
read_data h.data
read_dump p.dump 0 x y z box yes
write_dump all custom lmp.dump id x y z modify sort id format float %.17g
LMP

# The law of the file's provenance, or of the command line.
"$JAMPACK" -q compress p.jpk --phi 0.70 --law harmonic --epsilon 1e-6 -o h.jpk || fail "compress harmonic exited $?"
"$JAMPACK" -q convert h.jpk --to vtk -o hv || fail "convert harmonic exited $?"
"$JAMPACK" -q convert h.jpk -o h.data || fail "convert to LAMMPS data exited $?"
if ! command -v lmp > /dev/null; then
  fail "lmp (Debian lammps) not found"
elif ! lmp -in in.read_dump -log none -screen none > lmp.out 2>&1; then
  fail "LAMMPS read_dump: $(tail -3 lmp.out)"
else
  $PY - <<'PY' || fail "LAMMPS read_dump of the dump"
import numpy as np
ours = open("p.dump").read().splitlines()
theirs = open("lmp.dump").read().splitlines()
for k in range(3):
    lo, hi = map(float, theirs[5 + k].split())
    assert lo == 0.0 and hi == float(ours[5 + k].split()[1]), (k, theirs[5 + k], ours[5 + k])
a, b = np.loadtxt("p.dump", skiprows=9), np.loadtxt("lmp.dump", skiprows=9)
assert len(b) == len(a) and np.all(b[:, 0] == a[:, 0]) and np.all(b[:, 1:4] == a[:, 3:6]), "positions differ"
print("ok   LAMMPS read_dump: box and %d positions identical" % len(a))
PY
fi
"$JAMPACK" -q convert h.jpk --to vtk --epsilon 2e-6 -o hv2 || fail "convert --epsilon exited $?"
$PY - <<'PY' || fail "contact law from the provenance"
import xml.etree.ElementTree as ET
import numpy as np
def cells(path):
    return {a.get("Name"): np.array(a.text.split(), dtype=float) for a in ET.parse(path).iter("DataArray") if a.get("Name")}
lines = open("p.xyz").read().splitlines()  # same radii as h.jpk
rad = np.array([float(l.split()[4]) for l in lines[2:]])
C, C2 = cells("hv/contacts.vtp"), cells("hv2/contacts.vtp")
s = rad[C["i"].astype(int)] + rad[C["j"].astype(int)]
f = 1e-6 / s * (C["overlap"] / s)
assert len(f) > 0 and np.all(np.abs(C["force"] / f - 1) < 1e-12), "forces are not harmonic with epsilon 1e-6"
assert np.all(np.abs(C2["force"] / (2 * C["force"]) - 1) < 1e-12), "--epsilon 2e-6 does not double the forces"
print("ok   law from the provenance: %d harmonic contacts (epsilon 1e-6 J); --epsilon 2e-6 doubles them" % len(f))
PY

# Sweeps: one packing's directory and an ensemble of two.
"$JAMPACK" -q sweep p.jpk --dphi 1e-3:1e-2:3 --bootstrap 10 -o one > /dev/null || fail "sweep exited $?"
"$JAMPACK" -q sweep --n 64 --seeds 1..2 --dphi 1e-3:1e-2:3 --bootstrap 10 -o ens > /dev/null || fail "ensemble sweep exited $?"
"$JAMPACK" -q convert one --to vtk -o onev || fail "convert sweep exited $?"
"$JAMPACK" -q convert ens --to vtk -o ensv || fail "convert ensemble exited $?"
$PY - <<'PY' || fail "sweep collections"
import os
import xml.etree.ElementTree as ET

def check(sweep, out):
    phis = [float(l.split(",")[2]) for l in open(os.path.join(sweep, "sweep.csv"))
            if l[0].isdigit()]
    for pvd, kind in (("sweep.pvd", "particles"), ("sweep-contacts.pvd", "contacts")):
        sets = ET.parse(os.path.join(out, pvd)).getroot().findall("Collection/DataSet")
        names = ["jammed"] + ["step-%02d" % k for k in range(len(phis))]
        assert [s.get("file") for s in sets] == [nm + "/" + kind + ".vtp" for nm in names], pvd
        t = [float(s.get("timestep")) for s in sets]
        assert all(b > a for a, b in zip(t, t[1:])), ("phi must increase", t)
        assert all(abs(a - b) <= 1e-12 for a, b in zip(t[1:], phis)), (t, phis)
        for s in sets:
            assert ET.parse(os.path.join(out, s.get("file"))).getroot().get("type") == "PolyData"
    return len(phis) + 1

k = check("one", "onev")
for seed in ("seed-0001", "seed-0002"):
    assert check(os.path.join("ens", seed), os.path.join("ensv", seed)) == k
print("ok   sweep and ensemble: %d states each in sweep.pvd and sweep-contacts.pvd, phi increasing" % k)
PY

# Bad input: one error line, non-zero exit, no output.
expect_error() {  # expect_error "pattern" output args...
  local pattern=$1 out=$2; shift 2
  "$JAMPACK" convert "$@" > /dev/null 2> err.txt; local rc=$?
  if [ "$rc" -eq 0 ] || [ "$(wc -l < err.txt)" -ne 1 ] || ! grep -q "^jampack: error: .*$pattern" err.txt; then
    fail "convert $*: rc=$rc, stderr: $(cat err.txt)"
  elif [ -n "$out" ] && [ -e "$out" ]; then
    fail "convert $*: left $out behind"
  else
    echo "ok   convert $*: $(cat err.txt)"
  fi
}
mkdir -p empty
expect_error "no such file" out1 missing --to vtk -o out1
expect_error "no jammed.jpk, step-" out2 empty --to vtk -o out2
expect_error "--law 'coulomb'" out3 p.jpk --to vtk --law coulomb -o out3
expect_error "shear modulus" out4 p.jpk --to vtk --shear-modulus -1 -o out4
expect_error "poisson\|Poisson" out5 p.jpk --to vtk --poisson 0.7 -o out5
expect_error "not a directory" "" p.jpk --to vtk -o p.xyz
expect_error "is a directory" out6.xyz one -o out6.xyz
head -c 300 p.dump > cut.dump
expect_error "cut.dump:" out7.xyz cut.dump -o out7.xyz

if [ "$failures" -ne 0 ]; then echo "$failures failure(s)" >&2; exit 1; fi
echo "vtk_cli: all checks passed"
