#!/usr/bin/env bash
# Energy minimisation: jampack (FIRE and L-BFGS) vs LAMMPS (min_style fire, pair granular
# hertz/material) on the SAME start state, to the same residual max|F|/<F_n>.
# Usage: bench/minimizer_vs_lammps.sh [N] > row.md   (default N = 1000; needs ./build/jampack,
#        lmp (LAMMPS 29 Sep 2021, GRANULAR), /usr/bin/python3 with numpy)
# Start state: LS jam (seed 1) -> our quasi-static compression to phi 0.650 -> affine scale of
# box and positions to phi 0.655 (no minimisation) = cs. Both codes then minimise cs at fixed box.
# Ours: compress cs --phi 0.655 (zero affine step: one minimisation). LAMMPS: minimize with
# min_modify norm max and ftol = (our final residual) * (our final <F_n>), timestep = our FIRE
# dt_start (0.1 reduced = 0.1 sqrt(m/<k>)), tmax 3 (= our dt_max/dt_start; LAMMPS default 10
# via LMP_TMAX=10). Times: min of REPEAT runs, two of each code: the minimisation (ours: JSON
# minimize_seconds, inside Minimize with its neighbour lists; LAMMPS: "Loop time" of minimize) and
# the whole process (start-up, reading, final analysis and writing; wall clock around the
# command). Final states are re-analysed by one independent numpy Hertz code.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
N=${1:-1000}
J=${JAMPACK:-$PWD/build/jampack}
LMP=${LMP:-lmp}
PY=/usr/bin/python3
REPEAT=${REPEAT:-3}
LMP_TMAX=${LMP_TMAX:-3}
PREP_MIN=${PREP_MIN:-lbfgs}   # minimizer of the preparation compression to PHI0
# N = 10000 (session 6): the preparation compression converges (125k evaluations, ~3 min);
# the whole script takes ~5 min with REPEAT=1.
PHI0=0.650 PHI1=0.655
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT
cd "$OUT"

cp "$ROOT/scripts/hertz_analyze.py" analyze.py

cat > scale.py <<'PY'
import sys
src, dst, f = sys.argv[1], sys.argv[2], float(sys.argv[3])
out = []; sec = None
for line in open(src):
    s = line.split()
    if len(s) == 4 and s[2].endswith('lo') and s[3].endswith('hi'):
        line = f"{float(s[0]) * f!r} {float(s[1]) * f!r} {s[2]} {s[3]}\n"
    elif s and s[0][0].isalpha():
        sec = s[0]
    elif sec == 'Atoms' and len(s) >= 7:
        s[4:7] = [repr(float(v) * f) for v in s[4:7]]
        line = ' '.join(s) + '\n'
    out.append(line)
open(dst, 'w').writelines(out)
PY

cat > in.min <<'EOF'
units           si
atom_style      sphere
boundary        p p p
newton          off
comm_modify     vel yes
read_data       ${data}
pair_style      granular
pair_coeff      * * hertz/material 69.6e9 0.0 0.2 tangential linear_nohistory 0.0 0.0
neighbor        2e-5 bin
neigh_modify    delay 0 every 1 check yes
timestep        ${dt}
compute         pv all pressure NULL virial
thermo_style    custom step pe c_pv fmax fnorm
thermo_modify   format float %.15g
thermo          1000
min_style       fire
min_modify      norm max tmax ${tmax} dmax 1e-5
minimize        0.0 ${ftol} 10000000 10000000
write_data      ${out}
EOF

jget() { $PY -c "import json,sys; print(json.load(open(sys.argv[1]))[sys.argv[2]])" "$@"; }

# 1. start state
$J -q generate --n "$N" --jam --hard-sphere-only --seed 1 -o start.jpk
$J -q compress start.jpk --phi $PHI0 --minimizer "$PREP_MIN" -o c.jpk --json > c.json
$J -q convert c.jpk --to lammps-data -o c.data
$PY scale.py c.data cs.data "$($PY -c "print(($PHI0/$PHI1)**(1/3))")"
$J -q convert cs.data -o cs.jpk
$PY analyze.py cs.data > cs.an.json
$PY analyze.py cs.jpk > cs.jpk.an.json
cmp -s <(jget cs.an.json energy) <(jget cs.jpk.an.json energy) || echo "WARNING: round trip changed the state" >&2

# 2. ours (FIRE, then L-BFGS = default), min time of REPEAT
now() { date +%s.%N; }
ours() {  # minimizer -> prints "minimise-time iterations whole-time"
  local best=1e99 whole=1e99 it=0 t0 t1
  for _ in $(seq "$REPEAT"); do
    t0=$(now)
    $J -q compress cs.jpk --phi $PHI1 --minimizer "$1" -o "o_$1.jpk" --json > "o_$1.json"
    t1=$(now)
    best=$($PY -c "print(min($best, $(jget o_$1.json minimize_seconds)))"); it=$(jget "o_$1.json" iterations)
    whole=$($PY -c "print(min($whole, $t1 - $t0))")
  done
  echo "$best $it $whole"
}
read -r t_fire it_fire w_fire < <(ours fire)
read -r t_lbfgs it_lbfgs w_lbfgs < <(ours lbfgs)
$PY analyze.py o_fire.jpk > o_fire.an.json
$PY analyze.py o_lbfgs.jpk > o_lbfgs.an.json

# 3. LAMMPS, same residual as our FIRE
FTOL=$($PY -c "import json; d=json.load(open('o_fire.an.json')); print(repr(d['residual']*d['mean_fn']))")
DT=$(jget cs.an.json fire_dt_si)
t_lmp=1e99 w_lmp=1e99
for _ in $(seq "$REPEAT"); do
  t0=$(now)
  $LMP -nocite -screen none -log lmp.log -in in.min -var data cs.data -var ftol "$FTOL" \
       -var dt "$DT" -var tmax "$LMP_TMAX" -var out lmp_final.data
  t1=$(now)
  t=$(sed -n 's/^Loop time of \([0-9.e+-]*\) .*/\1/p' lmp.log | tail -1)
  t_lmp=$($PY -c "print(min($t_lmp, $t))")
  w_lmp=$($PY -c "print(min($w_lmp, $t1 - $t0))")
done
it_lmp=$(sed -n 's/^ *Iterations, force evaluations = \([0-9]*\) .*/\1/p' lmp.log)
stop=$(sed -n 's/^ *Stopping criterion = //p' lmp.log)
p_lmp_log=$(grep -B1 '^Loop time' lmp.log | head -1 | awk '{print $3}')
$PY analyze.py lmp_final.data > lmp.an.json

$PY - "$N" "$t_fire" "$it_fire" "$t_lbfgs" "$it_lbfgs" "$t_lmp" "$it_lmp" "$p_lmp_log" "$stop" "$DT" "$FTOL" "$LMP_TMAX" \
    "$w_fire" "$w_lbfgs" "$w_lmp" <<'PY'
import json, sys
N, tf, itf, tl, itl, tm, itm, plog, stop, dt, ftol, tmax, wf, wl, wm = sys.argv[1:]
tf, tl, tm, wf, wl, wm = map(float, (tf, tl, tm, wf, wl, wm))
c = json.load(open('c.json'))
o = json.load(open('o_fire.an.json')); b = json.load(open('o_lbfgs.an.json')); m = json.load(open('lmp.an.json'))
s = json.load(open('cs.an.json'))
print(f"<!-- N={N}: compress to phi 0.650: {c['iterations']} iterations, {c['wall_seconds']:.2f} s; "
      f"start cs: p = {s['pressure']:.6g} Pa, residual {s['residual']:.3g}; LAMMPS dt {float(dt):.4g} s, "
      f"tmax {tmax}, ftol {float(ftol):.4g} N, stop: {stop} -->")
print(f"<!-- energies J: ours FIRE {o['energy']:.15g}, ours L-BFGS {b['energy']:.15g}, LAMMPS {m['energy']:.15g}; "
      f"LAMMPS log virial p {float(plog):.15g} Pa -->")
print(f"<!-- whole processes s: ours FIRE {wf:.3g}, ours L-BFGS {wl:.3g}, LAMMPS {wm:.3g} -->")
print("| N | ours FIRE s | iters | ours L-BFGS s | iters | LAMMPS FIRE s | iters | LAMMPS / ours FIRE | LAMMPS / ours L-BFGS | "
      "whole runs: LAMMPS / ours FIRE, L-BFGS | p ours FIRE Pa | p ours L-BFGS Pa | p LAMMPS Pa | residual ours FIRE / L-BFGS / LAMMPS |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
print(f"| {N} | {tf:.3g} | {itf} | {tl:.3g} | {itl} | {tm:.3g} | {itm} | {tm/tf:.2f} | {tm/tl:.2f} | {wm/wf:.2f}, {wm/wl:.2f} | "
      f"{o['pressure']:.10g} | {b['pressure']:.10g} | {m['pressure']:.10g} | "
      f"{o['residual']:.2g} / {b['residual']:.2g} / {m['residual']:.2g} |")
PY
