#!/usr/bin/env bash
# `jampack analyze` against an independent recomputation in numpy from the exported positions
# and radii: the Hertz contact forces (F = 4/3 E* sqrt(R*) delta^3/2), their number, <f>,
# <f^2>/<f>^2, the participation number from its definition, the histogram counts, the
# pressure (virial), the contact-number distribution, and the neighbour count behind g(r).
# Force chains: every chain step goes down along z and carries more than the mean force; the
# per-grain chain flags agree with the summary. Bad input: one error line, non-zero exit.
# Usage: analyze_cli.sh <jampack binary> <scratch dir>
set -uo pipefail
SUPPORT=$(cd "$(dirname "$0")/../support" && pwd)
source "$SUPPORT/cli.sh" "$1" "$2"  # JAMPACK, DIR, PY, cd "$DIR"; fail, expect_failure, finish

"$JAMPACK" -q generate --n 400 --pressure 1e6 --seed 3 -o p.jpk || fail "generate exited $?"
"$JAMPACK" -q convert p.jpk -o p.xyz || fail "convert exited $?"
"$JAMPACK" -q analyze p.jpk -o an --json > an.json || fail "analyze exited $?"
for f in analysis.json forces_normal_linear.csv forces_normal_log.csv chains.csv chain_segments.csv \
         coordination.csv particles.csv contacts.csv gr.csv sk_direct.csv sk_fft.csv; do
  [ -s "an/$f" ] || fail "analyze did not write an/$f"
done
cmp -s an.json an/analysis.json || fail "--json output differs from an/analysis.json"

$PY - p.xyz an "$SUPPORT" <<'PY' || fail "analyze: forces, Pi, pressure, coordination, g(r) against numpy"
import json, re, sys
import numpy as np
xyz, an = sys.argv[1], sys.argv[2]
sys.path.insert(0, sys.argv[3])
from hertz_oracle import hertz_contacts
lines = open(xyz).read().splitlines()
n = int(lines[0]); L = np.array([float(v) for v in re.search(r'Lattice="([^"]+)"', lines[1]).group(1).split()]).reshape(3, 3)
L = np.diag(L)
rows = [l.split() for l in lines[2:2 + n]]
x = np.array([[float(v) for v in r[1:4]] for r in rows]); R = np.array([float(r[4]) for r in rows])
hz = hertz_contacts(x, R, L)  # glass: G = 29 GPa, nu = 0.2
f, r, m = hz["f"], hz["dist"], len(hz["f"])
i, j = np.triu_indices(n, 1)
a = json.load(open(an + "/analysis.json"))
fn = a["forces"]["normal"]
def close(name, got, want, tol):
    assert abs(got - want) <= tol * abs(want), "%s: jampack %r, numpy %r" % (name, got, want)
assert a["contacts"] == m == fn["contacts"], (a["contacts"], m)
close("<f>", fn["mean_n"], f.mean(), 1e-9)
close("<f^2>/<f>^2", fn["f2_over_f_squared"], (f * f).mean() / f.mean() ** 2, 1e-9)
q = f / f.sum()
close("Pi (definition)", fn["participation"], 1.0 / (len(f) * (q * q).sum()), 1e-9)
h = np.loadtxt(an + "/forces_normal_linear.csv", delimiter=",", comments="#", skiprows=3)
cnt, _ = np.histogram(f / f.mean(), bins=np.append(h[:, 0], h[-1, 1]))
assert (cnt == h[:, 4]).all(), "histogram counts differ"
# virial pressure p = sum f |d| / (3V)
close("pressure", a["pressure_pa"], (f * hz["r"]).sum() / (3 * L.prod()), 1e-9)
assert abs(a["pressure_pa"] / 1e6 - 1) < 1e-5, a["pressure_pa"]
z = np.bincount(np.concatenate([hz["i"], hz["j"]]), minlength=n)
dist = {int(k): v for k, v in a["coordination_distribution"].items()}
for k, v in dist.items():
    close("P(z = %d)" % k, v, (z == k).mean(), 1e-12)
close("sum P(z)", sum(dist.values()), 1.0, 1e-12)
# g(r): neighbours within r counted directly equal the cumulative column
g = np.loadtxt(an + "/gr.csv", delimiter=",", comments="#", skiprows=3)
dr = g[1, 0] - g[0, 0]
for k in (len(g) // 4, len(g) // 2, len(g) - 1):
    edge = g[k, 0] + dr / 2
    direct = 2.0 * (r[i, j] < edge).sum() / n
    close("neighbours within %.3g m" % edge, g[k, 3], direct, 1e-9)
cp = a["gr"]["contact_peak"]
assert 0.95 < cp["r_over_d"] <= 1.0 and cp["g"] > 10, cp
# S(k): ideal-gas-free small-k suppression of a jammed packing, and the two routes agree near k_min
sd = np.loadtxt(an + "/sk_direct.csv", delimiter=",", comments="#", skiprows=3)
sf = np.loadtxt(an + "/sk_fft.csv", delimiter=",", comments="#", skiprows=3)
assert a["sk"]["s_kmin"] < 0.2, a["sk"]["s_kmin"]
for k in range(3):
    assert abs(sd[k, 0] - sf[k, 0]) < 1e-9 * sd[k, 0] and abs(sd[k, 2] - sf[k, 2]) < 0.02 * max(sd[k, 2], 0.01), (sd[k], sf[k])
print("ok   analyze: %d contacts, <f> = %.5g N, Pi = %.4f, p = %.6g Pa, S(k_min) = %.3g agree with numpy" % (
    m, f.mean(), fn["participation"], a["pressure_pa"], a["sk"]["s_kmin"]))
PY

$PY - an <<'PY' || fail "analyze: force chains"
import json, sys
import numpy as np
an = sys.argv[1]
a = json.load(open(an + "/analysis.json"))
mean = a["forces"]["normal"]["mean_n"]
s = np.loadtxt(an + "/chain_segments.csv", delimiter=",", comments="#", skiprows=3, ndmin=2)
ch = a["chains"]
assert ch["count"] > 0, "no spanning chain in a jammed packing at 1 MPa"
assert (s[:, 6] < s[:, 3]).all(), "a chain step goes up"
assert (s[:, 7] > mean).all(), "a chain step carries less than the mean force"
L = a["box_m"][2]
for k in np.unique(s[:, 0]):
    seg = s[s[:, 0] == k]
    assert seg[0, 3] >= L - 2 * 1e-4 * 1.0001, "chain %d does not start in the top layer" % k
    assert seg[-1, 6] < 2e-4, "chain %d does not reach the bottom layer" % k
p = np.loadtxt(an + "/particles.csv", delimiter=",", comments="#", skiprows=3)
assert int(p[:, 4].sum()) == ch["chain_grains"], (p[:, 4].sum(), ch["chain_grains"])
assert abs(ch["grain_fraction"] - p[:, 4].mean()) < 1e-12
print("ok   analyze: %d chains, %.1f%% of grains carry %.1f%% of the load" % (
    ch["count"], 100 * ch["grain_fraction"], 100 * ch["load_fraction"]))
PY

# the example input shipped in data/: in force balance at its recorded 100 kPa
DATA=$(cd "$SUPPORT/../../data" && pwd)
"$JAMPACK" -q analyze "$DATA/glass_n300_p1e5.jpk" --forces -o example --json > example.json || fail "analyze data/ example exited $?"
$PY -c "import json; a = json.load(open('example.json')); assert abs(a['pressure_pa'] / 1e5 - 1) < 1e-5 and a['residual_force'] < 1e-9, a['pressure_pa']" \
  && echo "ok   data/glass_n300_p1e5.jpk: p = 100 kPa, in force balance" || fail "data/ example"
"$JAMPACK" -q generate --n 100 --seed 1 --hard-sphere-only -o hard.jpk || fail "generate (hard spheres) exited $?"
expect_failure hard_sphere_forces bad1 "no contact forces" analyze hard.jpk --forces -o bad1
"$JAMPACK" -q analyze hard.jpk -o hard --json > hard.json || fail "analyze of a hard-sphere state exited $?"
$PY -c "import json; a = json.load(open(\"hard.json\")); assert not a[\"has_forces\"] and \"forces\" not in a and a[\"gr\"][\"contact_peak\"][\"g\"] > 10, a.get(\"note\")" && echo "ok   hard-sphere state: structure only" || fail "hard-sphere analysis"
expect_failure missing_file bad2 "missing.jpk" analyze missing.jpk -o bad2
expect_failure bad_axis bad3 "--axis" analyze p.jpk --axis w -o bad3
expect_failure bad_bins bad4 "linear_bins" analyze p.jpk --forces --bins 1 -o bad4
expect_failure gr_rmax_too_large bad5 "r_max" analyze p.jpk --gr --gr-rmax 100 -o bad5
expect_failure bad_law bad6 "--law" analyze p.jpk --law spring -o bad6
finish
