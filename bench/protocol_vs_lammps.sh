#!/usr/bin/env bash
# The seed paper's DEM protocol, jampack against LAMMPS doing the same work: `jampack dem
# --protocol paper` (mu = 0.3, e = 0.7, sigma_zz = 1e5, 1e6, 2.3e6 Pa, spin damping ratio 10/3 so
# that LAMMPS's fix langevin is the same global damping), then LAMMPS (one core) on the deck of
# `convert --to lammps --replay DIR/dem.json`, which replays the run's box history step for step
# (fix deform segments, the same time step and damping) from the same start. Prints the wall and
# CPU times of both, their ratio, and the final sigma_zz and p of both runs.
# Usage: bench/protocol_vs_lammps.sh [N] [SEED]   (default 1000 1; needs ./build/jampack, lmp)
#   OUT=dir keeps the run directory (default: a temporary one, removed).
set -euo pipefail
cd "$(dirname "$0")/.."
N=${1:-1000}
SEED=${2:-1}
J=${JAMPACK:-$PWD/build/jampack}
if [ -n "${OUT:-}" ]; then mkdir -p "$OUT"; else OUT=$(mktemp -d); trap 'rm -rf "$OUT"' EXIT; fi
cd "$OUT"
/usr/bin/time -f "%e %U" -o ours.time "$J" -q dem --protocol paper --n "$N" --seed "$SEED" --friction 0.3 \
  --restitution 0.7 --stress 1e5,1e6,2.3e6 --spin-damping-ratio 3.3333333333333335 -o run
"$J" -q convert run/start.jpk --to lammps --replay run/dem.json -o deck
(cd deck && OMP_NUM_THREADS=1 /usr/bin/time -f "%e %U" -o ../lmp.time lmp -in in.jampack -log log.lammps -screen none)
/usr/bin/python3 - "$N" <<'PY'
import json, sys
n = int(sys.argv[1])
ow, ou = map(float, open("ours.time").read().split()[-2:])
lw, lu = map(float, open("lmp.time").read().split()[-2:])
run = json.load(open("run/dem.json"))
log = open("deck/log.lammps").read().split("\n")
k = max(i for i, l in enumerate(log) if l.split()[:2] == ["Step", "Atoms"])
t = dict(zip(log[k].split(), map(float, log[k + 2].split())))
r = run["rows"][-1]
print("| N | steps | segments | jampack wall / CPU [s] | LAMMPS wall / CPU [s] | LAMMPS/jampack (wall) | final sigma_zz ours / LAMMPS [Pa] | final p ours / LAMMPS [Pa] |")
print("| %d | %d | %d | %.1f / %.1f | %.1f / %.1f | %.2f | %.6g / %.6g | %.6g / %.6g |" % (
    n, run["steps"], len(run["schedule"]), ow, ou, lw, lu, lw / ow, r["sigma_zz"], t["Pzz"], r["pressure"], t["Press"]))
PY
