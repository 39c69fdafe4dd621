#!/usr/bin/env bash
# The frictional quasi-static stage from the command line (issue 14), on a 300-grain Hertz
# packing jammed frictionlessly at 1e5 Pa:
#  - `compress --friction 0.3 --pressure 1e6`: the target to 1e-6; numpy, from the written state
#    alone (positions, radii, the contacts' normal forces and tangential springs), finds every
#    grain in force and torque balance (< 1e-9 <F_n>), |F_t| <= mu F_n (1 + 1e-12) and the
#    virial pressure (normal + tangential) equal to the JSON's to 1e-10; `analyze` and `info`
#    (StateContactForces with the stored tangential forces) give the same pressure to 1e-10 and
#    the verdict "JAMMED (frictional equilibrium"; the mobilisation histogram counts every contact;
#  - the written history continues: the same command on the output takes 0 increments;
#  - the DEM (same Hertz-Mindlin law, lever arm R) started from that state stays there: pressure
#    to 1e-8, the same contacts among those carrying more than the balance tolerance (1e-9 <F_n>);
#  - quasi-static against DEM: a further isotropic compression by 0.2 % in phi, by the
#    frictional stage and by the DEM (strain rate 50 000 steps, then 20 000 steps of damped
#    relaxation at fixed cell), gives pressure and sigma_zz within 1 % and Z within 2 %
#    (measured at N = 500: 0.08 % and 0.2 %);
#    (Isotropic strain only: under the DEM's affine remap, as in LAMMPS's fix deform remap x,
#    the affine part of the relative motion does not load the tangential springs (dem.h); for
#    isotropic strain it is purely normal, for uniaxial strain it is not, and the two paths then
#    differ by design: measured at N = 500, sigma_zz 4.6 % and p 2 % lower in the DEM, the same
#    at a 5 times slower rate. docs/frictional.md.)
#  - `--sigma-zz 3e6`: sigma_zz to 1e-6 with Lx, Ly unchanged, lateral stress below sigma_zz;
#    `--sigma-zz 2e6,4e6 -o DIR` (the ramp): each target to 1e-6 in ramp.csv, phi growing, a
#    JAMMED state per target; a list without --friction, a zero target or no -o DIR fail clearly;
#  - `moduli` of the frictional state: its pressure is the stage's to 1e-10, K, G > 0; `moduli
#    --friction 0` of the frictionless packing gives its frictionless K, G to 1e-10;
#  - `sweep --friction --resume` after a stop at the first rung gives the uninterrupted run's
#    rungs, tables and verdict bit for bit; other options or --no-states are refused;
#  - `sweep --friction 0.3 --pressures 1e6:2e6:2 --moduli`: each rung at its pressure, G > 0
#    growing, the onset at the first rung, moduli.csv equal to `moduli` of the written step;
#    from a generated 60-grain gas (hard spheres to phi 0.55, then through jamming with friction):
#    each rung at its pressure, phi below 0.63 and 4 <= Z' < 6, JAMMED; with --seeds 1..2 one
#    packing per seed (seed 1's the single run's byte for byte) and ensemble.csv the mean and
#    standard error of their K and G per rung; no --pressures ladder fails in one line;
#  - `convert --to vtk` writes the tangential forces and the 2-contact rattlers; `convert --to
#    lammps` says on its log line that the history is not transferred;
#  - bad input (negative or non-finite mu, the harmonic law, --phi-c, a history naming a grain
#    that does not exist or a pair that does not touch, moduli --solver eigen of a frictional
#    state and --solver umfpack of a frictionless one, moduli --dos of a frictional state or a
#    negative --friction) fails with
#    one line, writes nothing, and an existing output is left as it was.
# Usage: frictional_cli.sh <jampack binary> <scratch dir>
set -uo pipefail
SUPPORT="$(cd "$(dirname "$0")/../support" && pwd)"
source "$(dirname "$0")/../support/cli.sh" "$1" "$2"  # JAMPACK, DIR, PY, cd "$DIR"; fail, expect_failure

"$JAMPACK" -q generate --n 300 --seed 2 --pressure 1e5 -o p.jpk || fail "generate exited $?"
"$JAMPACK" compress p.jpk --friction 0.3 --pressure 1e6 -o f.jpk --json > f.json 2> f.err ||
  fail "compress --friction exited $?"
"$JAMPACK" analyze f.jpk --json > fa.json 2> /dev/null || fail "analyze exited $?"
"$JAMPACK" info f.jpk --json > fi.json || fail "info exited $?"

$PY - f.jpk f.json fa.json fi.json <<'PY' || fail "frictional equilibrium from the written state"
import json, sys
import numpy as np
path, js, ja, ji = sys.argv[1], *[json.load(open(f)) for f in sys.argv[2:]]
hx = float.fromhex
lines = open(path).read().split("\n")
box = np.array([hx(v) for v in next(l for l in lines if l.startswith("box ")).split()[1:10]]).reshape(3, 3)
k = next(i for i, l in enumerate(lines) if l.startswith("particles "))
n = int(lines[k].split()[1])
P = np.array([[hx(v) for v in l.split()[:4]] for l in lines[k + 1:k + 1 + n]])
R, X = P[:, 0], P[:, 1:4]
k = next(i for i, l in enumerate(lines) if l.startswith("contacts "))
m = int(lines[k].split()[1])
C = [l.split() for l in lines[k + 1:k + 1 + m]]
I = np.array([int(c[0]) for c in C]); J = np.array([int(c[1]) for c in C])
S = np.array([[hx(v) for v in c[2:5]] for c in C]); FN = np.array([hx(c[5]) for c in C])
T = np.array([[hx(v) for v in c[6:9]] for c in C])
D = X[I] - (X[J] + S @ box.T)                     # from j's image to i
N = D / np.linalg.norm(D, axis=1)[:, None]
F = FN[:, None] * N + T                           # on i
F_net = np.zeros((n, 3)); T_net = np.zeros((n, 3))
np.add.at(F_net, I, F); np.add.at(F_net, J, -F)
np.add.at(T_net, I, np.cross(-R[I, None] * N, T)); np.add.at(T_net, J, np.cross(R[J, None] * N, -T))
fn = FN.mean()
res_f = np.linalg.norm(F_net, axis=1).max() / fn
res_t = (np.linalg.norm(T_net, axis=1) / R).max() / fn
p = np.einsum("ki,ki->", F, D) / (3 * abs(np.linalg.det(box)))
ratio = (np.linalg.norm(T, axis=1) / (0.3 * FN)).max()
eq = js["equilibrium"]
checks = [
    ("termination", js["termination"] == "converged", js["termination"]),
    ("target pressure 1e-6", abs(js["pressure"] / 1e6 - 1) < 1e-6, js["pressure"]),
    ("force balance < 1e-9", res_f < 1.001e-9, res_f),      # the stage's tolerance, to numpy's round-off
    ("torque balance < 1e-9", res_t < 1.001e-9, res_t),
    ("Coulomb |F_t| <= mu F_n", ratio <= 1 + 1e-12, ratio),
    ("friction mobilised", ratio > 1 - 1e-9 and eq["sliding"] > 0, (ratio, eq["sliding"])),
    ("numpy virial p = JSON 1e-10", abs(p / eq["pressure_pa"] - 1) < 1e-10, (p, eq["pressure_pa"])),
    ("analyze p = JSON 1e-10", abs(ja["pressure_pa"] / eq["pressure_pa"] - 1) < 1e-10, ja["pressure_pa"]),
    ("info p = JSON 1e-10", abs(ji["pressure_pa"] / eq["pressure_pa"] - 1) < 1e-10, ji["pressure_pa"]),
    ("analyze residual torque", ja["residual_torque"] < 1.001e-9 and ja["frictional"], ja["residual_torque"]),
    ("contacts = stored", eq["contacts"] == m == ja["contacts"], (eq["contacts"], m, ja["contacts"])),
    ("histogram counts every contact", sum(eq["mobilisation_histogram"]) == m, eq["mobilisation_histogram"]),
    ("verdict", ji["verdict"].startswith("JAMMED (frictional equilibrium, mu = 0.3)") and js["verdict"] == ji["verdict"],
     ji["verdict"]),
    ("frictional rattlers", ji["contacts"]["n_rattlers"] == eq["rattlers"], (ji["contacts"]["n_rattlers"], eq["rattlers"])),
    ("the file's law line: Hertz glass, mu = 0.3", ji["law"] is not None and ji["law"]["kind"] == "hertz" and
     ji["law"]["friction"] == 0.3 and ji["law"]["shear_modulus_pa"] == 29e9 and ji["friction"] == 0.3, ji["law"]),
]
bad = [c for c in checks if not c[1]]
for name, ok, val in checks:
    print("%s %s: %s" % ("ok  " if ok else "FAIL", name, val))
print("     numpy: residual force %.2e, torque %.2e, max |F_t|/(mu F_n) = %.15f, %d sliding of %d" % (
    res_f, res_t, ratio, eq["sliding"], m))
sys.exit(1 if bad else 0)
PY

# The history continues: the output is already at the target.
"$JAMPACK" compress f.jpk --friction 0.3 --pressure 1e6 -o same.jpk --json > same.json 2> same.err ||
  fail "compress of the output exited $?"
grep -q "continuing the tangential history" same.err || fail "the input's history was not continued"
$PY -c "import json; j = json.load(open('same.json')); assert j['increments'] == 0, j['increments']" ||
  fail "the output needed increments again"

# The DEM holds the quasi-static equilibrium, and a further compression by both agrees.
DT=1e-8
"$JAMPACK" -q dem f.jpk --friction 0.3 --lever radius --restitution 0.5 --dt $DT --steps 2000 -o d0.jpk ||
  fail "dem from the frictional state exited $?"
PHI0=$($PY -c "import json; print(repr(json.load(open('fi.json'))['phi']))")
PHI1=$($PY -c "print(repr($PHI0 * 1.002))")
RATE=$($PY -c "import math; print(repr(math.log($PHI1 / $PHI0) / (3 * 50000 * $DT)))")
"$JAMPACK" -q compress f.jpk --friction 0.3 --phi "$PHI1" -o q1.jpk || fail "compress --friction --phi exited $?"
"$JAMPACK" -q dem f.jpk --friction 0.3 --lever radius --restitution 0.5 --global-damping 2e4 --dt $DT \
  --strain-rate -"$RATE" -"$RATE" -"$RATE" --steps 50000 -o d1.jpk || fail "dem compression exited $?"
"$JAMPACK" -q dem d1.jpk --friction 0.3 --lever radius --restitution 0.5 --global-damping 2e4 --dt $DT \
  --steps 20000 -o d2.jpk || fail "dem relaxation exited $?"
for s in d0 q1 d2; do "$JAMPACK" analyze $s.jpk --json > $s.json 2> /dev/null || fail "analyze $s exited $?"; done
$PY - <<'PY' || fail "quasi-static against DEM"
import json
a, d0, q, d = [json.load(open(f)) for f in ("fa.json", "d0.json", "q1.json", "d2.json")]
rel = lambda x, y: abs(x / y - 1)
def loaded(path):  # the stored contacts with F_n above the balance tolerance, 1e-9 <F_n>
    lines = open(path).read().split("\n")
    k = next(i for i, l in enumerate(lines) if l.startswith("contacts "))
    fn = [float.fromhex(l.split()[5]) for l in lines[k + 1:k + 1 + int(lines[k].split()[1])]]
    return sum(f >= 1e-9 * sum(fn) / len(fn) for f in fn)
checks = [
    ("DEM holds the QS equilibrium: p 1e-8", rel(d0["pressure_pa"], a["pressure_pa"]) < 1e-8, d0["pressure_pa"]),
    # A contact whose force is below the balance tolerance may open or close under the DEM's
    # round-off; every loaded one is kept.
    ("DEM holds the QS equilibrium: loaded contacts", loaded("d0.jpk") == loaded("f.jpk") and
     abs(d0["contacts"] - a["contacts"]) <= a["contacts"] - loaded("f.jpk"),
     (d0["contacts"], a["contacts"], loaded("d0.jpk"), loaded("f.jpk"))),
    ("same phi 1e-9", rel(q["phi"], d["phi"]) < 1e-9, (q["phi"], d["phi"])),
    ("QS vs DEM pressure 1 %", rel(q["pressure_pa"], d["pressure_pa"]) < 0.01, (q["pressure_pa"], d["pressure_pa"])),
    ("QS vs DEM sigma_zz 1 %", rel(q["sigma_pa"][2][2], d["sigma_pa"][2][2]) < 0.01, (q["sigma_pa"][2][2], d["sigma_pa"][2][2])),
    ("QS vs DEM Z 2 %", rel(q["z_mean"], d["z_mean"]) < 0.02, (q["z_mean"], d["z_mean"])),
    ("DEM at rest", d["residual_force"] < 1e-6 and d["residual_torque"] < 1e-6, (d["residual_force"], d["residual_torque"])),
]
for name, ok, val in checks:
    print("%s %s: %s" % ("ok  " if ok else "FAIL", name, val))
print("     QS p %.6g Pa, Z %.4f; DEM p %.6g Pa, Z %.4f: %.3f %% and %.3f %% apart" % (
    q["pressure_pa"], q["z_mean"], d["pressure_pa"], d["z_mean"], 100 * rel(q["pressure_pa"], d["pressure_pa"]),
    100 * rel(q["z_mean"], d["z_mean"])))
raise SystemExit(0 if all(c[1] for c in checks) else 1)
PY

# The paper's protocol, uniaxial: only Lz shrinks.
"$JAMPACK" -q compress f.jpk --friction 0.3 --sigma-zz 3e6 -o u.jpk || fail "compress --friction --sigma-zz exited $?"
"$JAMPACK" analyze u.jpk --json > u.json 2> /dev/null || fail "analyze u exited $?"
"$JAMPACK" info u.jpk --json > ui.json || fail "info u exited $?"
$PY - <<'PY' || fail "uniaxial frictional compression"
import json
f, u, a = [json.load(open(x)) for x in ("fi.json", "ui.json", "u.json")]
s = a["sigma_pa"]
assert abs(s[2][2] / 3e6 - 1) < 1e-6, s[2][2]
assert f["box"][0] == u["box"][0] and f["box"][1] == u["box"][1] and u["box"][2] < f["box"][2], (f["box"], u["box"])
assert s[0][0] < s[2][2] and s[1][1] < s[2][2], s
assert u["verdict"].startswith("JAMMED (frictional equilibrium"), u["verdict"]
print("ok   --sigma-zz 3e6: sigma_zz %.9g Pa, sigma_xx %.6g, sigma_yy %.6g Pa, Lx Ly unchanged" % (s[2][2], s[0][0], s[1][1]))
PY

# The paper's ramp quasi-statically: --sigma-zz S1,S2 -o DIR, one state and one table row per target.
"$JAMPACK" -q compress f.jpk --friction 0.3 --sigma-zz 2e6,4e6 -o ramp || fail "compress --sigma-zz ramp exited $?"
$PY - <<'PY' || fail "sigma_zz ramp"
import csv, json, os
rows = [r for r in csv.reader(l for l in open("ramp/ramp.csv") if not l.startswith("#"))]
c = {name.split(" ")[0]: k for k, name in enumerate(rows[0])}
rows = rows[1:]
num = lambda r, k: float(r[c[k]])
assert len(rows) == 2, rows
for r, t in zip(rows, (2e6, 4e6)):
    assert abs(num(r, "sigma_zz") / t - 1) < 1e-6 and num(r, "target_sigma_zz") == t, (num(r, "sigma_zz"), t)
    assert num(r, "sigma_xx") < num(r, "sigma_zz") and num(r, "residual_force") < 1.001e-9, r
assert num(rows[0], "phi") < num(rows[1], "phi"), "phi does not grow along the ramp"
j = json.load(open("ramp/ramp.json"))
assert j["failed"] is False and [t["verdict"][:38] for t in j["targets"]] == ["JAMMED (frictional equilibrium, mu = 0"] * 2
assert all(os.path.exists("ramp/target-%02d.jpk" % k) for k in range(2))
print("ok   ramp: sigma_zz %.7g, %.7g Pa at phi %.6f, %.6f" % (num(rows[0], "sigma_zz"), num(rows[1], "sigma_zz"),
      num(rows[0], "phi"), num(rows[1], "phi")))
PY
expect_failure ramp_frictionless rampx "needs --friction" compress p.jpk --sigma-zz 1e5,1e6 -o rampx
expect_failure ramp_zero rampx "sigma-zz" compress p.jpk --friction 0.3 --sigma-zz 1e5,0 -o rampx
expect_failure ramp_file rampx.jpk "directory" compress p.jpk --friction 0.3 --sigma-zz 1e5,1e6

# VTK carries the tangential forces and the frictional rattler rule; the LAMMPS deck says it
# drops the history on the log line.
"$JAMPACK" -q convert f.jpk --to vtk -o fv || fail "convert --to vtk exited $?"
$PY - fv fi.json <<'PY' || fail "vtk of a frictional state"
import json, sys, xml.etree.ElementTree as ET
v, info = sys.argv[1], json.load(open(sys.argv[2]))
arr = lambda f: {a.get("Name"): [float(x) for x in a.text.split()]
                 for a in ET.parse(v + "/" + f).getroot().iter("DataArray") if a.get("Name")}
c, p = arr("contacts.vtp"), arr("particles.vtp")
assert "tangential_force" in c and max(c["tangential_force"]) > 0, sorted(c)
assert int(sum(p["rattler"])) == info["contacts"]["n_rattlers"], (sum(p["rattler"]), info["contacts"]["n_rattlers"])
print("ok   vtk: tangential_force on %d contacts, %d rattlers (fewer than 2 contacts)" % (
    len(c["tangential_force"]), int(sum(p["rattler"]))))
PY
"$JAMPACK" convert f.jpk --to lammps -o deck > /dev/null 2> deck.err || fail "convert --to lammps exited $?"
grep -q "WARNING the tangential history of .* contacts is not transferred" deck.err ||
  fail "convert --to lammps did not say it drops the history"

# Bad input: one line, nothing written, an existing output kept.
expect_failure negative_mu out.jpk "friction" compress p.jpk --friction -0.1 --pressure 1e6 -o out.jpk
expect_failure nan_mu out.jpk "friction" compress p.jpk --friction nan --pressure 1e6 -o out.jpk
expect_failure harmonic out.jpk "harmonic" compress p.jpk --friction 0.3 --law harmonic --pressure 1e6 -o out.jpk
expect_failure phi_c out.jpk "--phi-c" compress p.jpk --friction 0.3 --phi-c -o out.jpk
# moduli of the frictional state (the 6N stiffness matrix): its pressure is the stage's; the
# frictionless limit (--friction 0 on the frictionless p.jpk) is the frictionless moduli.
"$JAMPACK" moduli f.jpk --json > fm.json 2> /dev/null || fail "moduli of a frictional state exited $?"
"$JAMPACK" moduli p.jpk --json > pm.json 2> /dev/null || fail "moduli p.jpk exited $?"
"$JAMPACK" moduli p.jpk --friction 0 --json > p0.json 2> /dev/null || fail "moduli p.jpk --friction 0 exited $?"
$PY - f.json fm.json pm.json p0.json <<'PY' || fail "frictional moduli"
import json, sys
f, m, p, z = [json.load(open(x)) for x in sys.argv[1:]]
assert m["frictional"] and m["friction"] == 0.3 and m["rotations"], (m["frictional"], m.get("friction"))
rel = abs(m["pressure"] / f["pressure"] - 1)
assert rel < 1e-10, ("pressure", m["pressure"], f["pressure"])
assert m["bulk"] > 0 and m["shear"] > 0, (m["bulk"], m["shear"])
assert z["frictional"] and not z["rotations"], z["frictional"]
for key in ("bulk", "shear", "bulk_affine", "shear_affine"):
    assert abs(z[key] / p[key] - 1) < 1e-10, (key, z[key], p[key])
print("ok   moduli (frictional): K = %.6g Pa, G = %.6g Pa, G/K = %.4f, %d sliding; mu = 0 limit = frictionless to 1e-10" % (
    m["bulk"], m["shear"], m["g_over_k"], m["sliding"]))
PY
# sweep --friction: a pressure ladder from f.jpk with the frictional moduli per rung; each rung
# at its pressure, the table's K and G those of `moduli` on the written step to 1e-12.
"$JAMPACK" -q sweep f.jpk --friction 0.3 --pressures 1e6:2e6:2 --moduli -o fsw > /dev/null 2>&1 ||
  fail "sweep --friction exited $?"
"$JAMPACK" moduli fsw/step-01.jpk --modes 6 --json > fsw1.json 2> /dev/null ||
  fail "moduli of a frictional sweep step exited $?"
$PY - fsw/sweep.json fsw/moduli.csv fsw1.json <<'PY' || fail "sweep --friction"
import csv, json, sys
sw, m1 = json.load(open(sys.argv[1])), json.load(open(sys.argv[3]))
rows = [r for r in csv.DictReader(l for l in open(sys.argv[2]) if not l.startswith("#"))]
assert len(rows) == 2 and len(sw["steps"]) == 2, (len(rows), len(sw["steps"]))
for r, t in zip(rows, (1e6, 2e6)):
    assert abs(float(r["pressure [Pa]"]) / t - 1) < 1e-6, (r["pressure [Pa]"], t)
for key, col in (("bulk", "K [Pa]"), ("shear", "G [Pa]")):
    assert abs(float(rows[1][col]) / m1[key] - 1) < 1e-12, (key, rows[1][col], m1[key])
assert sw["rigidity"]["onset_step"] == 0 and sw["friction"] == 0.3, sw["rigidity"]
assert float(rows[1]["G [Pa]"]) > float(rows[0]["G [Pa]"]) > 0, [r["G [Pa]"] for r in rows]
# The lowest eigenvalue of the symmetric part per rung: `moduli --modes 6` of the step's, and the
# negative count consistent with the stability test (none iff stable, no zero modes here).
md = m1["modes"]
assert md["termination"] == "converged" and len(md["eigenvalues_n_per_m"]) == 6, md["message"]
l1 = float(rows[1]["lambda_1 [N/m]"])
assert abs(l1 / md["eigenvalues_n_per_m"][0] - 1) < 1e-9, (l1, md["eigenvalues_n_per_m"][0])
assert int(float(rows[1]["negative_modes [1]"])) == md["negative_modes"], (rows[1]["negative_modes [1]"], md)
for r in rows:
    none = float(r["negative_modes [1]"]) == 0 and float(r["zero_modes [1]"]) == 0
    assert none == (float(r["stable [1]"]) == 1), r
assert md["jammed"] == m1["stable"], (md["jammed"], m1["stable"])
# This packing has a grain with two contacts: its turn about the line through them is a free
# spin, pinned (not a zero mode) in both the stability test and the spectrum.
assert m1["free_spins"] == md["free_spins"] == int(float(rows[1]["free_spins [1]"])) >= 1, (m1["free_spins"], md)
print("ok   sweep --friction: 2 rungs, G = %s, %s Pa, onset at step 0; moduli of step 1 = the table's; "
      "lambda_1 = %s N/m, %d negative, as moduli --modes" % (rows[0]["G [Pa]"], rows[1]["G [Pa]"], l1, md["negative_modes"]))
PY
# --resume: a run stopped after its first rung (the checkpoint as the run leaves it: step-00,
# one table row, sweep.json "incomplete" with one step) continues from step-00.jpk, and every
# later rung, table row and verdict equals the uninterrupted run's bit for bit (the states' data
# and metadata but the command line in their provenance).
"$JAMPACK" -q sweep f.jpk --friction 0.3 --pressures 1e6:4e6:3 --moduli -o rsa > /dev/null 2>&1 ||
  fail "sweep --friction (3 rungs) exited $?"
$PY - rsa rsb <<'PY' || fail "making the interrupted run"
import json, os, shutil, sys
a, b = sys.argv[1:]
shutil.copytree(a, b)
for k in (1, 2):
    os.remove(os.path.join(b, "step-%02d.jpk" % k))
sw = json.load(open(os.path.join(b, "sweep.json")))
sw["steps"] = sw["steps"][:1]
sw["termination"] = "incomplete"
for key in ("rigidity", "verdict", "jammed", "final_state"):
    sw.pop(key, None)
json.dump(sw, open(os.path.join(b, "sweep.json"), "w"), indent=2)
for t in ("sweep.csv", "moduli.csv"):
    lines = open(os.path.join(b, t)).read().splitlines()
    head = [l for l in lines if l.startswith("#")]
    data = [l for l in lines if not l.startswith("#")]
    open(os.path.join(b, t), "w").write("\n".join(head + data[:2]) + "\n")
PY
"$JAMPACK" sweep f.jpk --friction 0.3 --pressures 1e6:4e6:3 --moduli -o rsb --resume > /dev/null 2> rsb.log ||
  fail "sweep --friction --resume exited $?"
grep -q "resume: rungs 0..0 kept" rsb.log || fail "sweep --friction --resume did not keep rung 0: $(cat rsb.log)"
"$PY" "$SUPPORT/same_states.py" rsa rsb step-00.jpk step-01.jpk step-02.jpk sweep.csv moduli.csv ||
  fail "sweep --friction --resume: the states or tables differ from the uninterrupted run's"
$PY - rsa rsb <<'PY' || fail "sweep --friction --resume"
import json, os, sys
a, b = sys.argv[1:]
ja, jb = [json.load(open(os.path.join(d, "sweep.json"))) for d in (a, b)]
assert jb["resumed_rungs"] == 1 and jb["termination"] == "converged", (jb.get("resumed_rungs"), jb["termination"])
assert ja["rigidity"] == jb["rigidity"] and ja["verdict"] == jb["verdict"], (ja["rigidity"], jb["rigidity"])
print("ok   sweep --friction --resume: rungs 1, 2 from step-00.jpk equal the uninterrupted run's bit for bit")
PY
expect_failure resume_other - "other options" sweep f.jpk --friction 0.5 --pressures 1e6:4e6:3 --moduli -o rsb --resume
expect_failure resume_no_states - "--no-states" sweep f.jpk --friction 0.3 --pressures 1e6:4e6:3 -o rsc --resume --no-states
# Generated: a 60-grain gas grown to phi 0.55, then through jamming with friction on the first rung.
"$JAMPACK" -q sweep --n 60 --seeds 1 --friction 0.3 --pressures 1e3:1e4:2 --moduli -o gsw > /dev/null 2>&1 ||
  fail "sweep --friction from a generated gas exited $?"
$PY - gsw/sweep.json gsw/moduli.csv <<'PY' || fail "sweep --friction from a generated gas"
import csv, json, sys
sw = json.load(open(sys.argv[1]))
rows = [r for r in csv.DictReader(l for l in open(sys.argv[2]) if not l.startswith("#"))]
assert abs(sw["hard_sphere"]["phi"] - 0.55) < 1e-9 and sw["seed"] == 1, sw["hard_sphere"]
assert len(rows) == 2 and sw["jammed"], (len(rows), sw["verdict"])
for r, t in zip(rows, (1e3, 1e4)):
    assert abs(float(r["pressure [Pa]"]) / t - 1) < 1e-6, (r["pressure [Pa]"], t)
    assert float(r["phi [1]"]) < 0.63 and 4 <= float(r["z_nonrattler [1]"]) < 6, (r["phi [1]"], r["z_nonrattler [1]"])
print("ok   sweep --friction from a gas: phi %s, Z' %s at 1e3 Pa; K %s G %s Pa at 1e4 Pa" % (
    rows[0]["phi [1]"][:7], rows[0]["z_nonrattler [1]"][:6], rows[1]["K [Pa]"][:8], rows[1]["G [Pa]"][:8]))
PY
[ -s gsw/start.jpk ] || fail "sweep --friction from a gas: no start.jpk"
# An ensemble: seeds 1 and 2, one packing each in ens/seed-NNNN. Seed 1's packing is the
# single-seed run's (gsw) byte for byte (tables; states but the command lines), and ensemble.csv
# holds, per rung, the mean and the standard error of the mean (|a - b| / 2 for two) of the
# packings' values, ensemble.json their onsets.
"$JAMPACK" -q sweep --n 60 --seeds 1..2 --friction 0.3 --pressures 1e3:1e4:2 --moduli -o ens > /dev/null 2>&1 ||
  fail "sweep --friction over two seeds exited $?"
$PY - gsw ens <<'PY' || fail "sweep --friction over two seeds"
import csv, json, os, sys
g, e = sys.argv[1:]
def rows(f):
    return [r for r in csv.DictReader(l for l in open(f) if not l.startswith("#"))]
for t in ("sweep.csv", "moduli.csv"):
    assert open(os.path.join(g, t)).read() == open(os.path.join(e, "seed-0001", t)).read(), t
def body(f):
    lines = open(f).read().split("\n")
    m = next(i for i, l in enumerate(lines) if l.startswith("meta "))
    meta = json.loads(lines[m][5:])
    meta.pop("provenance")
    meta.get("input_meta", {}).pop("provenance", None)  # (the command lines differ)
    return lines[:m] + lines[m + 1:], meta
for f in ("start.jpk", "step-00.jpk", "step-01.jpk"):
    assert body(os.path.join(g, f)) == body(os.path.join(e, "seed-0001", f)), f
m = [rows(os.path.join(e, "seed-%04d" % s, "moduli.csv")) for s in (1, 2)]
ens = rows(os.path.join(e, "ensemble.csv"))
assert len(ens) == 2, len(ens)
for k, r in enumerate(ens):
    assert int(float(r["seeds [1]"])) == 2
    for q in ("K", "G"):
        a, b = float(m[0][k][q + " [Pa]"]), float(m[1][k][q + " [Pa]"])
        assert abs(float(r[q + " mean [Pa]"]) - (a + b) / 2) <= 1e-12 * abs(a + b), (q, k)
        assert abs(float(r[q + " std_error [Pa]"]) - abs(a - b) / 2) <= 1e-9 * abs(a - b) + 1e-300, (q, k)
    rigid = (float(m[0][k]["rigid [1]"]) + float(m[1][k]["rigid [1]"])) / 2
    assert float(r["rigid fraction [1]"]) == rigid, (k, r["rigid fraction [1]"], rigid)
ej = json.load(open(os.path.join(e, "ensemble.json")))
onsets = [p["rigidity"]["onset_pressure"] for p in ej["packings"] if p["rigidity"]["onset_step"] is not None]
assert [p["seed"] for p in ej["packings"]] == [1, 2] and ej["packings_with_onset"] == len(onsets)
if onsets:
    assert abs(ej["onset_pressure_pa"]["mean"] - sum(onsets) / len(onsets)) <= 1e-12 * max(onsets)
print("ok   sweep --friction --seeds 1..2: seed 1 = the single run byte for byte; ensemble K, G means and "
      "standard errors of the two packings; onsets %s" % onsets)
PY
expect_failure sweep_no_ladder nofsw "--pressures" sweep f.jpk --friction 0.3 -o nofsw
expect_failure moduli_dos dos.csv "frictionless states only" moduli f.jpk --dos dos.csv
expect_failure moduli_mu - "friction" moduli f.jpk --friction -0.5
expect_failure moduli_eigen - "needs a symmetric matrix" moduli f.jpk --solver eigen
expect_failure moduli_umfpack - "umfpack solver is for frictional states" moduli p.jpk --solver umfpack
$PY - f.jpk <<'PY' || fail "writing the corrupted histories"
import sys
lines = open(sys.argv[1]).read().split("\n")
k = next(i for i, l in enumerate(lines) if l.startswith("contacts "))
n = int(next(l for l in lines if l.startswith("particles ")).split()[1])
pairs = {tuple(map(int, l.split()[:2])) for l in lines[k + 1:] if l and l[0].isdigit()}
first = lines[k + 1].split()
absent = list(lines); absent[k + 1] = " ".join([first[0], str(n + 5)] + first[2:])
open("absent.jpk", "w").write("\n".join(absent))
i = int(first[0]); j = next(j for j in range(n - 1, i, -1) if (i, j) not in pairs)
apart = list(lines); apart[k + 1] = " ".join([first[0], str(j)] + first[2:])
open("apart.jpk", "w").write("\n".join(apart))
PY
expect_failure absent_grain out.jpk "contact" compress absent.jpk --friction 0.3 --pressure 1e6 -o out.jpk
expect_failure apart_pair out.jpk "do not touch" compress apart.jpk --friction 0.3 --pressure 1e6 -o out.jpk
echo keep > kept.jpk
"$JAMPACK" compress apart.jpk --friction 0.3 --pressure 1e6 -o kept.jpk > /dev/null 2>&1 && fail "apart.jpk was accepted"
[ "$(cat kept.jpk)" = keep ] || fail "a failed run replaced an existing output"

finish
