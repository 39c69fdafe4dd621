#!/usr/bin/env bash
# Verifying a LAMMPS frictional DEM result with jampack (issue 15, item 4): LAMMPS compresses a
# jammed 100-grain packing with friction (the deck of `convert --to lammps`: pair granular
# hertz/material + mindlin/force, fix deform, then damped relaxation), dumps the grains and
# compute pair/local rows (normal and tangential pair forces); `import-lammps` reads them. Checks:
#  - the imported state is frictional (tangential forces), and its pressure with the tangential
#    forces (`info`) equals the virial pressure LAMMPS prints (compute pressure NULL virial) to
#    1e-6;
#  - `moduli` refuses it in one line (a DEM end state is in balance only to the damping's
#    residual), and `moduli --force` computes K, G > 0 and reports that residual;
#  - `compress --friction 0.3 --phi PHI` (its own phi: a re-equilibration at fixed cell that
#    continues the imported springs) brings it to force and torque balance with the pressure
#    within 1e-4 of LAMMPS's, its stability spectrum (the certificate) converges with the same
#    verdict as the moduli's stability test, and `moduli` of that state gives K and G within 1e-3 of the forced
#    ones (the damped DEM state was close to equilibrium: residual 3.7e-4 <F_n>; measured
#    differences 1e-6 in p, 3e-9 in K, 4e-7 in G).
# Skips (exit 0, loudly) without `lmp`. Usage: lammps_frictional_moduli.sh <jampack binary> <scratch dir>
set -uo pipefail
SUPPORT=$(cd "$(dirname "$0")/../support" && pwd)
source "$SUPPORT/cli.sh" "$1" "$2"  # JAMPACK, DIR, PY, cd "$DIR"; fail, expect_failure, finish
if ! command -v lmp > /dev/null; then
  echo "SKIP lammps_frictional_moduli: no 'lmp' (LAMMPS) on PATH; nothing was tested"
  exit 0
fi

"$JAMPACK" -q generate --n 100 --pressure 1e6 --seed 1 -o p.jpk || fail "generate exited $?"
# 3000 steps of isotropic compression (true strain 3000 * dt * 50 / s), then 27000 steps of
# relaxation at fixed cell with global damping (fix langevin at T = 0 in the deck).
"$JAMPACK" -q convert p.jpk --to lammps -o deck --steps 3000 --friction 0.3 --restitution 0.5 \
  --strain-rate -50,-50,-50 > /dev/null 2>&1 || fail "convert --to lammps exited $?"
{
  grep -v '^run ' deck/in.jampack
  cat <<'EOF'
run 3000
unfix deform_box
fix damp all viscous 2e-3
run 27000
compute pl all pair/local dist eng force fx fy fz p1 p2 p3 p4 p5 p6 p7 p8 p9 p10 p11 p12
compute pa all property/local patom1 patom2
compute pv all pressure NULL virial
variable pvir equal c_pv
dump atoms all custom 1 end.dump id type radius x y z fx fy fz
dump_modify atoms format float %.17g
dump pairs all local 1 end.local c_pa[1] c_pa[2] c_pl[*]
dump_modify pairs format float %.17g
thermo_style custom step v_pvir
thermo_modify format float %.17g
run 0
print "PVIR $(v_pvir:%.17g)"
EOF
} > deck/in.verify
grep -q "^fix .* deform" deck/in.verify || fail "the deck has no fix deform (its strain line changed?)"
sed -i 's/^fix \([^ ]*\) all deform/fix deform_box all deform/' deck/in.verify
(cd deck && lmp -in in.verify -log lmp.log -screen none) || fail "lmp exited $? (see $DIR/deck/lmp.log)"
PVIR=$(grep '^PVIR ' deck/lmp.log | tail -1 | cut -d' ' -f2)
[ -n "$PVIR" ] || fail "no virial pressure in the LAMMPS log"
COLS="patom1 patom2 dist eng force fx fy fz p1 p2 p3 p4 p5 p6 p7 p8 p9 p10 p11 p12"
"$JAMPACK" -q import-lammps deck/end.dump --pair-local deck/end.local --pair-local-columns "$COLS" -o imp.jpk \
  --json > imp.json || fail "import-lammps exited $?"
"$JAMPACK" info imp.jpk --json > info.json 2> /dev/null || fail "info exited $?"
expect_failure refused - "torque balance" moduli imp.jpk --friction 0.3
"$JAMPACK" moduli imp.jpk --friction 0.3 --force --json > forced.json 2> /dev/null || fail "moduli --force exited $?"
PHI=$($PY -c "import json; print(repr(json.load(open('info.json'))['phi']))")
"$JAMPACK" -q compress imp.jpk --friction 0.3 --phi "$PHI" -o eq.jpk --json > eq.json 2> /dev/null ||
  fail "compress --friction (re-equilibration) exited $?"
"$JAMPACK" moduli eq.jpk --json > eqm.json 2> /dev/null || fail "moduli of the re-equilibrated state exited $?"

$PY - "$PVIR" imp.json info.json forced.json eq.json eqm.json <<'PY' || fail "LAMMPS frictional state through moduli"
import json, sys
pvir = float(sys.argv[1])
imp, info, forced, eq, eqm = [json.load(open(f)) for f in sys.argv[2:]]
ok = True
def check(name, cond, val):
    global ok
    ok = ok and cond
    print("%s %s: %s" % ("ok  " if cond else "FAIL", name, val))
check("import: tangential forces", imp["pair_local"]["tangential"] and info["frictional"], info["frictional"])
check("pressure with the tangential forces = LAMMPS's virial pressure (1e-6)",
      abs(info["pressure_pa"] / pvir - 1) < 1e-6, (info["pressure_pa"], pvir))
check("moduli --force of the DEM state: K, G > 0, forced", forced["forced"] and forced["bulk"] > 0 and forced["shear"] > 0,
      (forced["bulk"], forced["shear"], forced["residual_force"]))
check("the DEM state's residual is above the tolerance", forced["residual_force"] > 1e-6, forced["residual_force"])
check("re-equilibrated: balance", eqm["residual_force"] < 1e-8 and not eqm["forced"], eqm["residual_force"])
check("re-equilibrated: pressure within 1e-4 of LAMMPS's", abs(eqm["pressure"] / pvir - 1) < 1e-4, (eqm["pressure"], pvir))
for key in ("bulk", "shear"):
    check("re-equilibrated %s within 1e-3 of the forced" % key, abs(eqm[key] / forced[key] - 1) < 1e-3,
          (eqm[key], forced[key]))
md = eqm["modes"]
check("re-equilibrated: the stability spectrum converged, its verdict = moduli's stable",
      md["termination"] == "converged" and md["jammed"] == eqm["stable"],
      (md["eigenvalues_n_per_m"][:3], md["negative_modes"], md["zero_modes"], md["free_spins"], eqm["stable"]))
print("     LAMMPS state: p = %.6g Pa, residual %.3g; moduli (forced) K %.6g G %.6g; re-equilibrated K %.6g G %.6g, %d sliding" % (
    pvir, forced["residual_force"], forced["bulk"], forced["shear"], eqm["bulk"], eqm["shear"], eqm["sliding"]))
raise SystemExit(0 if ok else 1)
PY
finish
