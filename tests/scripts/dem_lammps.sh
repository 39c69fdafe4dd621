#!/usr/bin/env bash
# LAMMPS cross-check of the DEM engine: the same input run by `jampack dem` and by `lmp` on the
# deck of `jampack convert --to lammps` (pair granular hertz/material + mindlin/force + tsuji,
# fix nve/sphere; io/lammps_deck.h). Dumps compared frame by frame (tests/support/compare_dumps.py):
#  - 2 grains, oblique approach with spin, mu = 0.3, e = 0.5, x_t = 1: loading, sliding,
#    unloading and separation: positions, velocities, forces, spins, torques to 1e-8 relative;
#  - 3 grains in a row-ish cluster, mu = 0.3: the same; and under box strain (fix deform):
#    box lengths to 1e-12, grains to 2e-4 (the step order differs: io/lammps_deck.h); with
#    global damping (fix langevin at T = 0) to 1e-8;
#  - a dense frictional packing (N = 100, generate --pressure 1e6 + random velocities 0.1 m/s):
#    1e-6 over the first 300 steps; the growth after that is printed, not checked.
# Skips (exit 0, loud message) only if lmp is missing.
set -uo pipefail
SUPPORT="$(cd "$(dirname "$0")/../support" && pwd)"
source "$SUPPORT/cli.sh" "$1" "$2"  # JAMPACK, DIR, PY, cd "$DIR"; fail, expect_failure, finish
PY=/usr/bin/python3
CMP="$SUPPORT/compare_dumps.py"
if ! command -v lmp > /dev/null; then
  echo "SKIP dem_lammps: lmp (LAMMPS) not found on PATH: the LAMMPS cross-check did NOT run" >&2
  exit 0
fi

# run NAME INPUT TOL UPTO ARGS...: jampack dem and lmp on the same input, compare up to step UPTO.
run() {
  local name=$1 input=$2 tol=$3 upto=$4
  shift 4
  "$JAMPACK" -q dem "$input" "$@" --dump-every 1 --dump "$name.ours.dump" -o "$name.out.jpk" || { fail "$name: jampack dem"; return; }
  "$JAMPACK" -q convert "$input" --to lammps -o "$name.deck" "$@" --dump-every 1 || { fail "$name: convert --to lammps"; return; }
  (cd "$name.deck" && lmp -in in.jampack -log none -screen none) || { fail "$name: lmp"; return; }
  "$PY" "$CMP" "$name.ours.dump" "$name.deck/dump.lammps" --upto "$upto" > "$name.cmp" || { fail "$name: compare"; return; }
  sed "s/^/  $name: /" "$name.cmp" | head -n 5
  tail -n 1 "$name.cmp" | "$PY" -c "
import json, sys
r = json.load(sys.stdin)
bad = [k for k in ('x', 'v', 'f', 'omega', 'torque') if not r[k] <= $tol]
if r['frames'] < 10: bad.append('frames')
sys.exit(1 if bad else 0)" || fail "$name: differences above $tol"
}

cat > two.data <<'DATA'
LAMMPS data file

2 atoms
1 atom types

0 0.002 xlo xhi
0 0.002 ylo yhi
0 0.002 zlo zhi

Atoms # sphere

1 1 0.0002 2500 0.0008 0.001 0.001
2 1 0.0002 2500 0.00100001 0.00100005 0.001

Velocities

1 0.05 0.02 0.01 0 0 100
2 -0.05 -0.02 0 30 0 -50
DATA
# Contact from step ~20 to ~220 (t_c ~ 1 us at 0.1 m/s): loading, sliding, unloading, separation.
run two two.data 1e-8 400 --steps 400 --dt 5e-9 --restitution 0.5 --friction 0.3 --tangential-damping 1

cat > three.data <<'DATA'
LAMMPS data file

3 atoms
1 atom types

0 0.002 xlo xhi
0 0.002 ylo yhi
0 0.002 zlo zhi

Atoms # sphere

1 1 0.0002 2500 0.0008 0.001 0.001
2 1 0.00018 2500 0.00099 0.00101 0.001
3 1 0.00022 2500 0.0009 0.00085 0.00101

Velocities

1 0.05 0.0 0.0 0 0 0
2 -0.05 -0.02 0.01 0 200 0
3 0.0 0.06 0.0 100 0 0
DATA
run three three.data 1e-8 600 --steps 600 --dt 5e-9 --restitution 0.8 --friction 0.3
# The same under box strain (fix deform trate ... remap x in the deck): the box lengths agree to
# round-off; the grains to O(rate dt) = 2.5e-6 relative per step (LAMMPS remaps at the end of the
# step, jampack after the drift: io/lammps_deck.h; measured 4e-5).
run three_strain three.data 2e-4 600 --steps 600 --dt 5e-9 --restitution 0.8 --friction 0.3 --strain-rate -300,0,-500
# Global damping (fix langevin at zero temperature, omega yes: spin damping ratio 10/3): to 1e-8.
run three_damped three.data 1e-8 600 --steps 600 --dt 5e-9 --restitution 0.8 --friction 0.3 --global-damping 2e6 \
  --spin-damping-ratio 3.3333333333333335
tail -n 1 three_strain.cmp | "$PY" -c "
import json, sys
r = json.load(sys.stdin)
sys.exit(0 if r['box'] <= 1e-12 else 1)" || fail "three_strain: box lengths differ from LAMMPS's"

# Dense frictional packing: N = 100 at p = 1e6 Pa, then random velocities.
if "$JAMPACK" -q generate --n 100 --seed 7 --pressure 1e6 -o dense0.jpk > /dev/null; then
  "$JAMPACK" -q convert dense0.jpk -o dense0.data --to lammps-data || fail "dense: to data"
  "$PY" - <<'PY' || fail "dense: velocities"
import numpy as np
rng = np.random.default_rng(1)
lines = open('dense0.data').read().rstrip('\n').split('\n')
lines = [l for l in lines]
n = int([l for l in lines if l.endswith(' atoms')][0].split()[0])
out = [l for l in lines]
out += ['', 'Velocities', '']
for i in range(n):
    v = rng.normal(0, 0.1, 3); w = rng.normal(0, 1000, 3)
    out.append(f"{i + 1} {v[0]:.17g} {v[1]:.17g} {v[2]:.17g} {w[0]:.17g} {w[1]:.17g} {w[2]:.17g}")
open('dense.data', 'w').write('\n'.join(out) + '\n')
PY
  run dense dense.data 1e-6 300 --steps 1000 --dt 1e-8 --restitution 0.7 --friction 0.3
  echo "  dense: over all 1000 steps:"
  "$PY" "$CMP" dense.ours.dump dense.deck/dump.lammps | sed -n 1,5p | sed 's/^/    /'
else
  fail "dense: generate"
fi
finish
