#!/usr/bin/env bash
# `jampack import-lammps` against LAMMPS itself: a jampack packing at 1 MPa goes to LAMMPS
# (read_data), which evaluates pair_style granular hertz/material with the glass constants that
# jampack uses (E = 2 G (1 + nu) = 69.6e9 Pa, nu = 0.2, no damping, no tangential force) and dumps
# per-atom forces and compute pair/local rows for `run 0`. Checks:
#  (a) the imported positions and radii equal p.jpk's (1e-12 relative);
#  (b) LAMMPS's pair forces equal numpy's Hertz forces from jampack's positions
#      (F = 4/3 E* sqrt(R*) delta^3/2, E* = E / (2 (1 - nu^2)): LAMMPS mixes E* = 1 / ((1-nu^2)/E +
#      (1-nu^2)/E), the same), 1e-9 relative; LAMMPS's per-atom forces equal the numpy sums to 1e-9
#      of the largest contact force (the packing is in force balance, so the sums are round-off);
#      the importer's own per-atom check (force_mismatch) is round-off;
#  (c) analyze and moduli --json of the imported state give p.jpk's pressure and contact count;
#  and bad input (missing file, truncated dump, column sets without radius, unnamed pair/local
#  columns, unknown unit style) is one error line with a non-zero exit.
# Skips (exit 0, loudly) without `lmp`. Usage: lammps_import.sh <jampack binary> <scratch dir>
set -uo pipefail
SUPPORT=$(cd "$(dirname "$0")/../support" && pwd)
source "$SUPPORT/cli.sh" "$1" "$2"  # JAMPACK, DIR, PY, cd "$DIR"; fail, expect_failure, finish
if ! command -v lmp > /dev/null; then
  echo "SKIP lammps_import: no 'lmp' (LAMMPS) on PATH; nothing was tested"
  exit 0
fi

"$JAMPACK" -q generate --n 100 --pressure 1e6 --seed 1 -o p.jpk || fail "generate exited $?"
"$JAMPACK" -q convert p.jpk -o p.data || fail "convert to LAMMPS data exited $?"
"$JAMPACK" -q convert p.jpk -o p.xyz || fail "convert to xyz exited $?"
cat > in.forces <<'EOF'
units           si
atom_style      sphere
boundary        p p p
read_data       p.data
pair_style      granular
pair_coeff      * * hertz/material 69.6e9 0.0 0.2 tangential linear_nohistory 0.0 0.0
comm_modify     vel yes
compute         pl all pair/local dist eng force fx fy fz p1 p2 p3 p4 p5 p6 p7 p8 p9 p10 p11 p12
compute         pa all property/local patom1 patom2
dump            atoms all custom 1 p.dump id type radius x y z fx fy fz
dump_modify     atoms format float %.17g
dump            pairs all local 1 p.local c_pa[1] c_pa[2] c_pl[*]
dump_modify     pairs format float %.17g
run             0
EOF
lmp -in in.forces -log lmp.log -screen none || fail "lmp exited $? (see $DIR/lmp.log)"
COLS="patom1 patom2 dist eng force fx fy fz p1 p2 p3 p4 p5 p6 p7 p8 p9 p10 p11 p12"
"$JAMPACK" -q import-lammps p.dump --pair-local p.local --pair-local-columns "$COLS" -o imp.jpk --json > imp.json ||
  fail "import-lammps exited $?"
"$JAMPACK" -q convert imp.jpk -o imp.xyz || fail "convert of the imported state exited $?"

$PY - p.xyz imp.xyz p.dump p.local imp.json "$SUPPORT" <<'PY' || fail "import-lammps: geometry and forces against p.jpk and numpy"
import json, re, sys
import numpy as np
sys.path.insert(0, sys.argv[6])
from hertz_oracle import hertz_contacts
def xyz(path):
    lines = open(path).read().splitlines()
    n = int(lines[0]); L = np.diag(np.array([float(v) for v in re.search(r'Lattice="([^"]+)"', lines[1]).group(1).split()]).reshape(3, 3))
    rows = [l.split() for l in lines[2:2 + n]]
    return L, np.array([[float(v) for v in r[1:4]] for r in rows]), np.array([float(r[4]) for r in rows])
L, x, R = xyz(sys.argv[1])
L2, x2, R2 = xyz(sys.argv[2])
n = len(R)
# (a) geometry: same box, radii, positions (up to a periodic image)
assert np.abs(L2 - L).max() <= 1e-12 * L.max(), (L, L2)
assert np.abs(R2 - R).max() <= 1e-12 * R.max(), "radii differ"
dx = x2 - x; dx -= L * np.round(dx / L)
assert np.abs(dx).max() <= 1e-12 * L.max(), "positions differ by %g m" % np.abs(dx).max()
# numpy Hertz from jampack's positions
h = hertz_contacts(x, R, L)  # glass: G = 29 GPa, nu = 0.2
d, r, ic, jc, f = h["d"], h["dist"], h["i"], h["j"], h["f"]
m = len(f)
# (b) LAMMPS pair forces: patom1 patom2 dist eng force fx fy fz p1..p12
def frame_rows(path, item):
    lines = open(path).read().splitlines()
    k = next(t for t, l in enumerate(lines) if l.startswith("ITEM: " + item))
    m = int(lines[3])
    return lines[k].split()[2:], np.array([[float(v) for v in l.split()] for l in lines[k + 1:k + 1 + m]])
_, pl = frame_rows(sys.argv[4], "ENTRIES")
a1, a2 = pl[:, 0].astype(int) - 1, pl[:, 1].astype(int) - 1
touch = pl[:, 4] != 0
assert touch.sum() == m, "LAMMPS has %d force-bearing pairs, numpy %d" % (touch.sum(), m)
key = dict(((min(p, q), max(p, q)), k) for k, (p, q) in enumerate(zip(a1, a2)))
fl = np.array([pl[key[(p, q)], 4] for p, q in zip(ic, jc)])
err = np.abs(fl - f) / f
assert err.max() <= 1e-9, "pair force differs from numpy Hertz by %.3g relative" % err.max()
assert np.abs(pl[touch][:, 8:11]).max() == 0.0, "tangential forces in a frictionless run"
# per-atom forces: the dump's against the numpy sums over contacts
cols, at = frame_rows(sys.argv[3], "ATOMS")
ids = at[:, cols.index("id")].astype(int) - 1
F = np.zeros((n, 3)); F[ids] = at[:, [cols.index(k) for k in ("fx", "fy", "fz")]]
nvec = d[ic, jc] / r[ic, jc][:, None]
Fn = np.zeros((n, 3)); np.add.at(Fn, jc, f[:, None] * nvec); np.add.at(Fn, ic, -f[:, None] * nvec)
assert np.abs(F - Fn).max() <= 1e-9 * f.max(), "per-atom forces differ by %.3g of the largest contact force" % (np.abs(F - Fn).max() / f.max())
s = json.load(open(sys.argv[5]))
assert s["n"] == n and s["pair_local"]["contacts"] == m and s["pair_local"]["tangential"], s
assert s["pair_local"]["force_mismatch"] <= 1e-12, s["pair_local"]
print("ok   LAMMPS vs numpy: %d contacts, pair forces to %.2g, per-atom forces to %.2g of max f, import mismatch %.2g" % (
    m, err.max(), np.abs(F - Fn).max() / f.max(), s["pair_local"]["force_mismatch"]))
PY

# (c) the same pressure and contacts from analyze and moduli on the imported state
for cmd in analyze moduli; do
  if [ $cmd = analyze ]; then extra=(-o "an-p"); extra2=(-o "an-imp"); else extra=(); extra2=(); fi
  "$JAMPACK" -q $cmd p.jpk "${extra[@]}" --json > $cmd-p.json || fail "$cmd p.jpk exited $?"
  "$JAMPACK" -q $cmd imp.jpk "${extra2[@]}" --json > $cmd-imp.json || fail "$cmd imp.jpk exited $?"
  $PY - $cmd-p.json $cmd-imp.json $cmd <<'PY' || fail "$cmd: imported state differs from p.jpk"
import json, sys
a, b, cmd = json.load(open(sys.argv[1])), json.load(open(sys.argv[2])), sys.argv[3]
key = "pressure_pa" if cmd == "analyze" else "pressure"
assert a["contacts"] == b["contacts"], (a["contacts"], b["contacts"])
assert abs(a[key] - b[key]) <= 1e-9 * abs(a[key]), (a[key], b[key])
assert abs(a[key] / 1e6 - 1) < 1e-5, a[key]
extra = ""
if cmd == "moduli":
    assert abs(a["bulk"] - b["bulk"]) <= 1e-9 * abs(a["bulk"]), (a["bulk"], b["bulk"])
    extra = ", K = %.6g Pa" % b["bulk"]
if cmd == "analyze":
    assert b["forces"]["tangential"] is None, "frictionless LAMMPS contacts imported with tangential forces"
print("ok   %s: imported state p = %.10g Pa, %d contacts%s, as p.jpk" % (cmd, b[key], b["contacts"], extra))
PY
done

# Frames: a truncated last frame is an error naming the missing lines; --frame 0 still reads.
{ cat p.dump; head -n 30 p.dump | sed '2s/.*/1/'; } > two.dump
expect_failure truncated_frame bad1.jpk "21 of 100 atom lines (79 missing)" import-lammps two.dump -o bad1.jpk
"$JAMPACK" -q import-lammps two.dump --frame 0 -o f0.jpk --json > f0.json || fail "import-lammps --frame 0 exited $?"
$PY -c "import json; s = json.load(open('f0.json')); assert s['frame'] == 0 and s['frames'] == 2 and s['n'] == 100, s" &&
  echo "ok   --frame 0 of a dump whose last frame is truncated" || fail "--frame 0"
expect_failure missing_file bad2.jpk "missing.dump" import-lammps missing.dump -o bad2.jpk
sed '9s/ radius / /' p.dump | awk 'NR <= 9 {print; next} {$3 = ""; print}' > norad.dump
expect_failure no_radius bad3.jpk "no 'radius'" import-lammps norad.dump -o bad3.jpk
expect_failure unnamed_pair_columns bad4.jpk "--pair-local-columns" import-lammps p.dump --pair-local p.local -o bad4.jpk
expect_failure unit_style bad5.jpk "unit style 'lj'" import-lammps p.dump --units lj -o bad5.jpk
expect_failure bad_frame bad6.jpk "--frame" import-lammps p.dump --frame first -o bad6.jpk
expect_failure frame_out_of_range bad7.jpk "frame 3 asked for" import-lammps p.dump --frame 3 -o bad7.jpk
finish
