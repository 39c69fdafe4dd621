#!/usr/bin/env bash
# `generate --friction` (issue 14: "generate --friction 0.3 --pressure 1e5 works quasi-statically",
# and a mu list in one command), on 100 grains:
#  - two paths, one result: `generate --friction 0.2 --pressure 1e5` writes the same state, bit
#    for bit (every line after the header), as `generate --phi 0.55` (the hard-sphere stage
#    alone) followed by `compress --friction 0.2 --pressure 1e5`; p = 1e5 Pa to 1e-6 and the
#    verdict JAMMED (frictional equilibrium);
#  - the list `--friction 0,0.2 -o DIR`: DIR/mu-01.jpk is again the same state bit for bit (each mu
#    starts from the same hard-sphere packing); mu = 0 carries no tangential force (every stored
#    spring exactly 0) and jams denser than mu = 0.2 (phi higher by > 0.005) with more contacts;
#    each row of friction.csv equals `analyze` of its state (phi to 1e-14, p to 1e-10); the
#    same command again writes byte-identical states (reproducible);
#  - `analyze`'s contacts.csv alone (numpy) gives every grain's force and torque balance below
#    1e-9 <F_n> and the virial pressure of analysis.json to 1e-10;
#  - bad input (negative mu, no target, --hard-sphere-only, --friction-start-phi without
#    --friction or out of range, --phi below the start, a list without -o DIR, the harmonic
#    law) fails with one line before anything runs and writes nothing.
# Usage: generate_friction.sh <jampack binary> <scratch dir>
set -uo pipefail
source "$(dirname "$0")/../support/cli.sh" "$1" "$2"  # JAMPACK, DIR, PY, cd "$DIR"; fail, expect_failure

G=(generate --n 100 --seed 5)
"$JAMPACK" "${G[@]}" --friction 0.2 --pressure 1e5 -o f.jpk --json > f.json 2> f.err || fail "generate --friction exited $?"
"$JAMPACK" -q "${G[@]}" --phi 0.55 -o gas.jpk || fail "generate --phi 0.55 exited $?"
"$JAMPACK" -q compress gas.jpk --friction 0.2 --pressure 1e5 -o c.jpk || fail "compress --friction exited $?"
cmp -s <(tail -n +3 f.jpk) <(tail -n +3 c.jpk) && echo "ok   generate --friction = generate --phi 0.55 + compress --friction (bit for bit)" ||
  fail "generate --friction and generate + compress --friction wrote different states"

"$JAMPACK" "${G[@]}" --friction 0,0.2 --pressure 1e5 -o L --json > L.json 2> L.err || fail "generate --friction 0,0.2 exited $?"
cmp -s <(tail -n +3 f.jpk) <(tail -n +3 L/mu-01.jpk) && echo "ok   the list's mu = 0.2 state is the single run's (bit for bit)" ||
  fail "the list's mu = 0.2 state differs from the single run's"
for k in 00 01; do "$JAMPACK" analyze "L/mu-$k.jpk" --json > "an-$k.json" 2> /dev/null || fail "analyze mu-$k exited $?"; done
"$JAMPACK" -q "${G[@]}" --friction 0,0.2 --pressure 1e5 -o L2 || fail "the list again exited $?"
for k in 00 01; do
  cmp -s <(sed 's/"command":"[^"]*",//' "L/mu-$k.jpk") <(sed 's/"command":"[^"]*",//' "L2/mu-$k.jpk") &&
    echo "ok   mu-$k.jpk reproduced byte for byte" || fail "mu-$k.jpk not reproduced byte for byte"
done

$PY - <<'PY' || fail "generate --friction figures"
import csv, json
ok = True
def check(name, cond, val):
    global ok
    ok = ok and cond
    print("%s %s: %s" % ("ok  " if cond else "FAIL", name, val))
f = json.load(open("f.json"))
check("single: p = 1e5 Pa to 1e-6", abs(f["pressure"] / 1e5 - 1) < 1e-6, f["pressure"])
check("single: verdict", f["verdict"].startswith("JAMMED (frictional equilibrium, mu = 0.2"), f["verdict"][:60])
check("single: friction and start recorded", f["friction"] == 0.2 and f["hard_sphere"]["phi"] > 0.5499, f["hard_sphere"]["phi"])
L = json.load(open("L.json"))
check("list: two runs, not failed", len(L["runs"]) == 2 and not L["failed"], len(L["runs"]))
rows = [r for r in csv.reader(l for l in open("L/friction.csv") if not l.startswith("#"))]
head, rows = rows[0], [list(map(float, r)) for r in rows[1:]]
col = {h: i for i, h in enumerate(head)}
check("csv: one row per mu", [r[col["mu [1]"]] for r in rows] == [0.0, 0.2], rows)
for k, r in enumerate(rows):
    a = json.load(open("an-%02d.json" % k))
    check("row %d: phi = analyze's" % k, abs(r[col["phi [1]"]] - a["phi"]) < 1e-14, (r[col["phi [1]"]], a["phi"]))
    check("row %d: p = analyze's to 1e-10" % k, abs(r[col["pressure [Pa]"]] / a["pressure_pa"] - 1) < 1e-10,
          (r[col["pressure [Pa]"]], a["pressure_pa"]))
    check("row %d: p = 1e5 to 1e-6" % k, abs(r[col["pressure [Pa]"]] / 1e5 - 1) < 1e-6, r[col["pressure [Pa]"]])
# mu = 0: no spring anywhere in the state file (contact lines: i j sx sy sz fn tx ty tz)
springs, in_contacts = [], False
for line in open("L/mu-00.jpk"):
    w = line.split()
    if w and w[0] in ("contacts", "end"):
        in_contacts = w[0] == "contacts"
        continue
    if in_contacts and len(w) == 9:
        springs += [float.fromhex(x) for x in w[6:9]]
check("mu = 0: every stored spring exactly 0", len(springs) > 0 and all(s == 0.0 for s in springs), len(springs) // 3)
p0, p2 = rows[0][col["phi [1]"]], rows[1][col["phi [1]"]]
check("mu = 0 jams denser than mu = 0.2 (by > 0.005)", p0 > p2 + 0.005, (p0, p2))
check("mu = 0 has more contacts", rows[0][col["contacts [1]"]] > rows[1][col["contacts [1]"]],
      (rows[0][col["contacts [1]"]], rows[1][col["contacts [1]"]]))
raise SystemExit(0 if ok else 1)
PY

# analyze's per-contact table (docs/formats.md) holds the whole mechanical state: numpy finds from
# it alone every grain of f.jpk in force and torque balance and the virial pressure of analysis.json.
"$JAMPACK" analyze f.jpk -o fa > /dev/null 2>&1 || fail "analyze f.jpk exited $?"
$PY - <<'PY' || fail "contacts.csv"
import json, numpy as np
a = json.load(open("fa/analysis.json"))
c = np.loadtxt("fa/contacts.csv", delimiter=",", comments="#", skiprows=3)
i, j = c[:, 0].astype(int), c[:, 1].astype(int)
b, fn, ft = c[:, 2:5], c[:, 6], c[:, 7:10]
lines = open("f.jpk").read().split("\n")
k = next(i for i, l in enumerate(lines) if l.startswith("particles "))
r = np.array([float.fromhex(l.split()[0]) for l in lines[k + 1:k + 101]])
bl = np.linalg.norm(b, axis=1)
u = b / bl[:, None]                                  # from i to j
fi = -fn[:, None] * u + ft                           # force on i; on j the opposite
F, T = np.zeros((100, 3)), np.zeros((100, 3))
np.add.at(F, i, fi); np.add.at(F, j, -fi)
np.add.at(T, i, np.cross(r[i, None] * u, ft)); np.add.at(T, j, np.cross(r[j, None] * u, ft))
mf = fn.mean()
ok = len(c) == a["contacts"] and np.allclose(np.linalg.norm(ft, axis=1), c[:, 10], rtol=1e-15, atol=0)
res_f = np.linalg.norm(F, axis=1).max() / mf
res_t = (np.linalg.norm(T, axis=1) / r).max() / mf
L = a["box_m"]
p = -np.einsum("ka,ka->", fi, b) / (3 * L[0] * L[1] * L[2])
print("     %d contacts, residual force %.2e torque %.2e, p %.12g (analyze %.12g)" % (len(c), res_f, res_t, p, a["pressure_pa"]))
ok = ok and res_f < 1.001e-9 and res_t < 1.001e-9 and abs(p / a["pressure_pa"] - 1) < 1e-10
print("ok   contacts.csv: balance and pressure from the table alone" if ok else "FAIL contacts.csv")
raise SystemExit(0 if ok else 1)
PY

expect_failure neg-mu bad.jpk "friction" "${G[@]}" --friction -0.1 --pressure 1e5 -o bad.jpk
expect_failure no-target bad.jpk "target" "${G[@]}" --friction 0.3 -o bad.jpk
expect_failure hard-only bad.jpk "hard-sphere-only" "${G[@]}" --friction 0.3 --hard-sphere-only -o bad.jpk
expect_failure start-alone bad.jpk "friction-start-phi" "${G[@]}" --friction-start-phi 0.5 --pressure 1e5 -o bad.jpk
expect_failure start-range bad.jpk "friction-start-phi" "${G[@]}" --friction 0.3 --friction-start-phi 0.7 --pressure 1e5 -o bad.jpk
expect_failure phi-below bad.jpk "friction-start-phi" "${G[@]}" --friction 0.3 --phi 0.5 -o bad.jpk
expect_failure list-no-dir - "-o DIR" "${G[@]}" --friction 0.1,0.3 --pressure 1e5
expect_failure harmonic bad.jpk "hertz" "${G[@]}" --friction 0.3 --law harmonic --pressure 1e5 -o bad.jpk
finish
