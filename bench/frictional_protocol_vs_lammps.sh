#!/usr/bin/env bash
# The seed paper's frictional protocol three ways, in one run on the same machine (issue 14's
# speed benchmark): mu = 0.3, from a hard-sphere gas at phi 0.55, isotropic compression through
# jamming to 1e4 Pa, then the uniaxial sigma_zz targets 1e5, 1e6, 2.3e6 Pa.
#   ours, quasi-static  generate --friction 0.3 --pressure 1e4 (hard spheres to phi 0.55, then the
#                       frictional stage through jamming), then compress --friction 0.3 --sigma-zz
#                       1e5,1e6,2.3e6 -o ramp (one force- and torque-balanced state per target);
#   ours, DEM           dem --protocol paper (the same targets, --jam-pressure 1e4, e = 0.7, spin
#                       damping ratio 10/3), as bench/protocol_vs_lammps.sh;
#   LAMMPS              the deck of convert --to lammps --replay, replaying the DEM run's box
#                       history step for step (one core).
# The starts are different gases of the same N and seed (LS growth for ours, the DEM's own
# start for the DEM), so the end states agree statistically, not grain by grain. Prints the
# wall times, the final sigma_zz, p, phi, Z and the residual force and torque (max over grains /
# <F_n>, from `analyze`) of each path, and the ratios.
# Usage: bench/frictional_protocol_vs_lammps.sh [N] [SEED]   (default 1000 1; ./build/jampack, lmp)
#   OUT=dir keeps the run directory (default: a temporary one, removed).
set -euo pipefail
cd "$(dirname "$0")/.."
N=${1:-1000}
SEED=${2:-1}
J=${JAMPACK:-$PWD/build/jampack}
PY=/usr/bin/python3
if [ -n "${OUT:-}" ]; then mkdir -p "$OUT"; else OUT=$(mktemp -d); trap 'rm -rf "$OUT"' EXIT; fi
cd "$OUT"
T="/usr/bin/time -f %e"
$T -o qs1.time "$J" -q generate --n "$N" --seed "$SEED" --friction 0.3 --pressure 1e4 -o iso.jpk
$T -o qs2.time "$J" -q compress iso.jpk --friction 0.3 --sigma-zz 1e5,1e6,2.3e6 -o ramp
$T -o dem.time "$J" -q dem --protocol paper --n "$N" --seed "$SEED" --friction 0.3 --restitution 0.7 \
  --stress 1e5,1e6,2.3e6 --jam-pressure 1e4 --spin-damping-ratio 3.3333333333333335 -o run
"$J" -q convert run/start.jpk --to lammps --replay run/dem.json -o deck
(cd deck && OMP_NUM_THREADS=1 $T -o ../lmp.time lmp -in in.jampack -log log.lammps -screen none)
last=$(ls run/target-*.jpk | tail -1)
"$J" analyze ramp/target-02.jpk -o an-qs --json > qs.json 2> /dev/null
"$J" analyze "$last" -o an-dem --json > dem.json 2> /dev/null
$PY - "$N" <<'PY'
import json, sys
n = int(sys.argv[1])
t = {k: float(open(k + ".time").read().split()[-1]) for k in ("qs1", "qs2", "dem", "lmp")}
qs_t = t["qs1"] + t["qs2"]
log = open("deck/log.lammps").read().split("\n")
k = max(i for i, l in enumerate(log) if l.split()[:2] == ["Step", "Atoms"])
lt = dict(zip(log[k].split(), map(float, log[k + 2].split())))
q, d = json.load(open("qs.json")), json.load(open("dem.json"))
print("| N | QS wall [s] (jamming + ramp) | DEM wall [s] | LAMMPS wall [s] | LAMMPS/QS | DEM/QS |")
print("| %d | %.1f (%.1f + %.1f) | %.1f | %.1f | %.2f | %.2f |" % (n, qs_t, t["qs1"], t["qs2"], t["dem"], t["lmp"],
      t["lmp"] / qs_t, t["dem"] / qs_t))
print()
print("| path | sigma_zz [Pa] | p [Pa] | phi | Z | residual force | residual torque |")
for name, a in (("QS", q), ("DEM", d)):
    s = a["sigma_pa"]
    print("| %s | %.6g | %.6g | %.5f | %.4f | %.1e | %.1e |" % (name, s[2][2], a["pressure_pa"], a["phi"], a["z_mean"],
          a["residual_force"], a.get("residual_torque", float("nan"))))
print("| LAMMPS | %.6g | %.6g | | | | |" % (lt["Pzz"], lt["Press"]))
PY
