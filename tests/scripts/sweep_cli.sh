#!/usr/bin/env bash
# `jampack sweep` from the command line:
#  - an ensemble of 2 generated packings (N = 150) gives, per seed, a CSV with the units line
#    and one row per ladder step, a JSON sidecar with options, version and seed, one state per
#    step; every row's phi equals phi_c + delta_phi (the ladder is above the located phi_c);
#  - the ensemble mean of phi_c equals the mean of the per-seed values, its standard error is
#    std / sqrt(n);
#  - the result does not depend on the thread count: --threads 1 and --threads 2 give
#    byte-identical CSV and state files;
#  - --resume reuses finished seeds (no new files, same ensemble numbers), checks every file it
#    reuses (a truncated or deleted state makes its seed run again, to the same bytes), and
#    refuses a directory run with other options;
#  - --moduli writes K, G per step within the affine bounds and the onset of shear rigidity;
#  - `compress --phi-c` locates the jamming point of a state and reports it in its JSON;
#  - bad input fails with one error line, a non-zero exit and no output directory.
# Usage: sweep_cli.sh <jampack binary> <scratch dir>
set -uo pipefail
source "$(dirname "$0")/../support/cli.sh" "$1" "$2"  # JAMPACK, DIR, PY, cd "$DIR"; fail, expect_failure, finish

common=(--n 150 --seeds 3..4 --dphi 1e-4:1e-2:4 --bootstrap 20)
"$JAMPACK" -q sweep "${common[@]}" --threads 2 -o t2 --json > t2.json 2> t2.err || fail "sweep --threads 2 exited $? ($(tail -1 t2.err))"
"$JAMPACK" -q sweep "${common[@]}" --threads 1 -o t1 > /dev/null 2> t1.err || fail "sweep --threads 1 exited $?"
for f in seed-0003/sweep.csv seed-0004/sweep.csv seed-0003/step-03.jpk seed-0004/jammed.jpk; do
  # The command line differs (it is recorded): compare everything but the provenance lines.
  if ! cmp -s <(grep -v 'command' "t1/$f") <(grep -v 'command' "t2/$f"); then fail "threads 1 vs 2 differ: $f"; fi
done
$PY - t2 <<'PY' || fail "sweep outputs"
import json, math, os, sys
root = sys.argv[1]
ens = json.load(open(os.path.join(root, "ensemble.json")))
phis = []
for seed in (3, 4):
    d = os.path.join(root, "seed-%04d" % seed)
    js = json.load(open(os.path.join(d, "sweep.json")))
    assert js["seed"] == seed and js["provenance"]["program"] == "jampack" and js["options"]["n"] == 150
    assert js["termination"] == "converged", js["message"]
    phi_c = js["phi_c"]
    jp = js["jamming_point"]
    assert jp["phi_hi"] - jp["phi_lo"] <= 1e-6 and jp["phi_lo"] <= phi_c <= jp["phi_hi"]
    assert 0.60 < phi_c < 0.67, phi_c
    lines = open(os.path.join(d, "sweep.csv")).read().splitlines()
    units = [l for l in lines if l.startswith("# units:")]
    assert units and "p [Pa]" in units[0] and "sigma_zz [Pa]" in units[0], units
    assert any(l.startswith("# options:") for l in lines)
    rows = [l for l in lines if l and not l.startswith("#")]
    assert rows[0].split(",")[:4] == ["step", "target", "phi", "p"], rows[0]
    data = [list(map(float, r.split(","))) for r in rows[1:]]
    assert len(data) == 4, len(data)
    for k, dphi in enumerate([1e-4, 1e-4 * 10 ** (2 / 3), 1e-4 * 10 ** (4 / 3), 1e-2]):
        assert abs(data[k][2] - (phi_c + dphi)) < 1e-12, (k, data[k][2], phi_c + dphi)
        assert data[k][3] > 0
        assert os.path.exists(os.path.join(d, "step-%02d.jpk" % k))
    assert all(data[k + 1][3] > data[k][3] for k in range(3)), "p must increase along the ladder"
    phis.append(phi_c)
st = ens["phi_c"]
mean = sum(phis) / 2
std = math.sqrt(sum((p - mean) ** 2 for p in phis) / 1)
assert st["n"] == 2 and abs(st["mean"] - mean) < 1e-15, st
assert abs(st["std_error"] - std / math.sqrt(2)) < 1e-15, st
assert "beta" in ens and "theta" in ens
print("ok   sweep ensemble: phi_c = %.6f, %.6f; beta mean %.3f" % (phis[0], phis[1], ens["beta"]["mean"]))
PY
grep -q '^seed,phi_c,beta' t2/ensemble.csv || fail "ensemble.csv has no column line"

# --resume: nothing is recomputed (files untouched), same ensemble
before=$(stat -c %Y t2/seed-0003/sweep.csv)
sleep 1
"$JAMPACK" sweep "${common[@]}" --resume -o t2 > /dev/null 2> resume.err || fail "sweep --resume exited $?"
grep -q 'reusing' resume.err || fail "--resume did not reuse the finished seeds"
[ "$(stat -c %Y t2/seed-0003/sweep.csv)" = "$before" ] || fail "--resume rewrote a finished seed"

# --resume checks every file it reuses: a truncated step state and a deleted jammed state make
# their packings run again (to the same bytes), the intact seed is reused.
cp t2/seed-0003/step-02.jpk step-02.orig
cp t2/seed-0004/jammed.jpk jammed.orig
head -c 300 step-02.orig > t2/seed-0003/step-02.jpk
rm t2/seed-0004/jammed.jpk
"$JAMPACK" sweep "${common[@]}" --resume -o t2 > /dev/null 2> resume2.err || fail "sweep --resume (broken files) exited $?"
grep -q 'seed 3: redoing it: .*step-02.jpk' resume2.err || fail "--resume did not redo seed 3 (truncated step-02.jpk): $(grep seed resume2.err)"
grep -q 'seed 4: redoing it: .*jammed.jpk' resume2.err || fail "--resume did not redo seed 4 (deleted jammed.jpk): $(grep seed resume2.err)"
for pair in "step-02.orig t2/seed-0003/step-02.jpk" "jammed.orig t2/seed-0004/jammed.jpk"; do
  set -- $pair
  cmp -s <(sed 2d "$1") <(sed 2d "$2") || fail "--resume: $2 was not rewritten to the same state"
done
# A resume with other options is refused (nothing touched) unless --overwrite.
before=$(stat -c %Y t2/seed-0003/sweep.json)
expect_failure resume_other_options - "other options" -q sweep "${common[@]}" --phi-tol 2e-6 --resume -o t2
[ "$(stat -c %Y t2/seed-0003/sweep.json)" = "$before" ] || fail "a refused --resume touched sweep.json"

# compress --phi-c on one of the states
"$JAMPACK" -q compress t2/seed-0003/start.jpk --phi-c -o pc.jpk --json > pc.json || fail "compress --phi-c exited $?"
$PY - pc.json t2/seed-0003/sweep.json <<'PY' || fail "compress --phi-c: summary"
import json, sys
d = json.load(open(sys.argv[1])); s = json.load(open(sys.argv[2]))
assert abs(d["phi_c"] - s["phi_c"]) < 1e-15, (d["phi_c"], s["phi_c"])   # same protocol, same start
assert d["jamming_point"]["phi_lo"] <= d["phi_c"] <= d["jamming_point"]["phi_hi"]
assert d["pressure"] > 0 and d["isostatic_excess"] >= 0
print("ok   compress --phi-c: phi_c = %.9f, p = %.3g Pa at phi_hi" % (d["phi_c"], d["pressure"]))
PY

# --moduli: a moduli table per step with K <= K_affine and G <= G_affine (the non-affine
# relaxation only lowers them), and the onset of shear rigidity in sweep.json
"$JAMPACK" -q sweep --n 150 --seeds 3 --dphi 1e-4:1e-2:3 --bootstrap 10 --moduli --no-states -o mod > /dev/null 2> mod.err || fail "sweep --moduli exited $? ($(tail -1 mod.err))"
$PY - mod/seed-0003 <<'PY' || fail "sweep --moduli outputs"
import json, os, sys
d = sys.argv[1]
lines = [l for l in open(os.path.join(d, "moduli.csv")).read().splitlines() if not l.startswith("#")]
assert lines[0].startswith("step,phi,p,K,K_affine,G,G_affine"), lines[0]
rows = [list(map(float, l.split(","))) for l in lines[1:]]
assert len(rows) == 3, len(rows)
for r in rows:
    K, Ka, G, Ga = r[3], r[4], r[5], r[6]
    assert 0 < K <= Ka * (1 + 1e-9) and G <= Ga * (1 + 1e-9), r
assert all(rows[k + 1][3] > rows[k][3] for k in range(2)), "K must grow with compression"
js = json.load(open(os.path.join(d, "sweep.json")))
rg = js["rigidity"]
assert rg["steps"] == 3 and "onset_step" in rg, rg
print("ok   sweep --moduli: K = %.3g .. %.3g Pa, G/K at the top %.3g, onset step %s" % (rows[0][3], rows[-1][3], rows[-1][7], rg["onset_step"]))
PY
expect_failure seeds_backwards - "range is empty" sweep --n 50 --seeds 5..1 -o bad1
expect_failure seeds_text - "not a non-negative integer" sweep --n 50 --seeds a..b -o bad2
expect_failure dphi_fields - "three fields" sweep --n 50 --dphi 1e-5:1e-1 -o bad3
expect_failure dphi_order - "FROM < TO" sweep --n 50 --dphi 1e-1:1e-5:5 -o bad4
expect_failure phi_tol - "phi-tol" sweep --n 50 --phi-tol 0 -o bad5
expect_failure input_and_seeds - "cannot be used with an input" sweep t2/seed-0003/start.jpk --seeds 1..2 -o bad6
expect_failure negative_n - "--n" sweep --n -5 -o bad7
expect_failure no_output - "output" sweep --n 50
for d in bad1 bad2 bad3 bad4 bad5 bad6 bad7; do [ -e "$d" ] && fail "$d was created by a failing run"; done

[ $failures -eq 0 ] && echo "sweep_cli: all passed" || { echo "sweep_cli: $failures failure(s)"; exit 1; }
