#!/usr/bin/env bash
# Our minimisers against LAMMPS on the same start (bench/minimizer_vs_lammps.sh, N = 1000, one
# repeat): a jammed Hertz packing compressed affinely from phi 0.650 to 0.655 and minimised by
# our FIRE, our L-BFGS and LAMMPS `min_style fire` (pair granular hertz/material) to the same
# residual max|F|/<F_n>. Asserted, from the independent numpy analysis of each final state:
#   ours FIRE and LAMMPS FIRE end in the same minimum: pressure and energy to 1e-9 relative;
#   every run's residual below 1e-11 (force balance, not just a stop).
# (Our L-BFGS may end in another nearby minimum of this rugged landscape: only its balance is
# asserted; the one-basin comparison of all three methods is tests/unit/test_minimizer.cpp.)
# Usage: validate_minimizer_lammps.sh <jampack binary> <scratch dir>
set -uo pipefail
JAMPACK=$(realpath "$1")
DIR=$2
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
mkdir -p "$DIR"
command -v lmp >/dev/null || { echo "FAIL: lmp (Debian package lammps) not found"; exit 1; }
JAMPACK="$JAMPACK" REPEAT=1 bash "$ROOT/bench/minimizer_vs_lammps.sh" 1000 > "$DIR/row.md" 2> "$DIR/bench.err" \
  || { echo "FAIL: bench script exited $? ($(tail -2 "$DIR/bench.err"))"; exit 1; }
cat "$DIR/row.md"
/usr/bin/python3 - "$DIR/row.md" <<'PY'
import re, sys
text = open(sys.argv[1]).read()
lines = text.splitlines()
head = [c.strip() for c in [l for l in lines if l.startswith("| N |")][0].split("|")[1:-1]]
row = dict(zip(head, [c.strip() for c in [l for l in lines if l.startswith("| 1000 |")][0].split("|")[1:-1]]))
p_fire, p_lbfgs, p_lmp = float(row["p ours FIRE Pa"]), float(row["p ours L-BFGS Pa"]), float(row["p LAMMPS Pa"])
resk = "residual ours FIRE / L-BFGS / LAMMPS"
res = [float(v) for v in row[resk].split("/")]
e = dict(re.findall(r"(ours FIRE|ours L-BFGS|LAMMPS) ([0-9.e+-]+)", text.split("energies J:")[1].split("-->")[0]))
bad = 0
def check(name, ok, detail):
    global bad
    bad += not ok
    print("%s %s: %s" % ("ok  " if ok else "FAIL", name, detail))
check("pressure ours FIRE = LAMMPS FIRE", abs(p_fire / p_lmp - 1) < 1e-9, "%.12g vs %.12g Pa" % (p_fire, p_lmp))
ef, el = float(e["ours FIRE"]), float(e["LAMMPS"])
check("energy ours FIRE = LAMMPS FIRE", abs(ef / el - 1) < 1e-9, "%.15g vs %.15g J" % (ef, el))
check("residuals below 1e-11", max(res) < 1e-11, "FIRE / L-BFGS / LAMMPS = %s" % row[resk])
sys.exit(1 if bad else 0)
PY
