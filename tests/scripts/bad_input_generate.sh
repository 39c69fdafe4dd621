#!/usr/bin/env bash
# Bad input to `jampack generate`: non-zero exit, exactly one "jampack: error:" line on stderr
# that names the offending input, no output file and no temporary file left behind. Plus one
# good run: exit 0, a JSON summary on stdout with the documented keys, and the output file.
# Usage: bad_input_generate.sh <jampack binary> <scratch dir>
set -uo pipefail
source "$(dirname "$0")/../support/cli.sh" "$1" "$2"  # JAMPACK, DIR, PY, cd "$DIR"; fail, expect_failure, finish

printf '1e-4\n1.2e-4\nnan\n1e-4\n' > radii_nan.txt
printf '1e-4\n# a comment\n1.2e-4\n-1e-4\n' > radii_negative.txt
# two overlapping spheres (centres 5e-5 m apart, radii 1e-4 m) and a state file cut short
printf '# box 1e-3 1e-3 1e-3\n1e-4 1e-4 1e-4 1e-4\n1.5e-4 1e-4 1e-4 1e-4\n5e-4 5e-4 5e-4 1e-4\n' > overlap.xyzr


expect_failure n_zero out_n0.jpk "--n" generate --n 0 -o out_n0.jpk
expect_failure n_negative out_nneg.jpk "--n" generate --n -5 -o out_nneg.jpk
expect_failure phi_above_fcc out_phi075.jpk "phi" generate --n 100 --phi 0.75 -o out_phi075.jpk
expect_failure phi_above_one out_phi12.jpk "phi" generate --n 100 --phi 1.2 -o out_phi12.jpk
expect_failure radius_negative out_rneg.jpk "radius" generate --n 100 --radius -1e-4 -o out_rneg.jpk
expect_failure radius_nan out_rnan.jpk "radius" generate --n 100 --radius nan -o out_rnan.jpk
expect_failure bidisperse_fraction out_bi.jpk "bi:1.5:1.4" generate --n 100 --size-dist bi:1.5:1.4 -o out_bi.jpk
expect_failure size_dist_unknown out_foo.jpk "foo" generate --n 100 --size-dist foo -o out_foo.jpk
expect_failure rate_negative out_rate.jpk "rate" generate --n 100 --rate -1 -o out_rate.jpk
expect_failure from_missing out_from.jpk "missing.jpk" generate --from missing.jpk -o out_from.jpk
expect_failure radii_file_nan out_rfnan.jpk "radii_nan.txt:3" generate --n 100 --radii-file radii_nan.txt -o out_rfnan.jpk
expect_failure radii_file_negative out_rfneg.jpk "radii_negative.txt:4" generate --n 100 --radii-file radii_negative.txt -o out_rfneg.jpk
expect_failure from_overlapping out_ov.jpk "overlap" generate --from overlap.xyzr -o out_ov.jpk
"$JAMPACK" -q generate --n 50 --phi 0.3 -o whole.jpk && head -c 2000 whole.jpk > truncated.jpk && rm -f whole.jpk
expect_failure from_truncated out_tr.jpk "truncated.jpk" generate --from truncated.jpk -o out_tr.jpk

# The good case.
"$JAMPACK" generate --n 200 --phi 0.5 -o out.jpk --json > good.stdout 2> good.stderr
rc=$?
if [ "$rc" -ne 0 ]; then
  echo "FAIL good run: exit status $rc" >&2
  sed 's/^/  stderr: /' good.stderr >&2
  failures=$((failures + 1))
else
  if ! "$PY" - good.stdout <<'EOF'
import json, math, sys
with open(sys.argv[1]) as f:
    top = json.load(f)
# The final state's figures and verdict at the top level, the hard-sphere stage's under its key.
j = dict(top["hard_sphere"])
for k in ("n", "phi", "seed"): j[k] = top[k]
keys = ["n", "phi", "reduced_pressure", "phi_j_estimate", "events", "events_per_second",
        "wall_seconds", "contacts_per_nonrattler", "rattler_fraction", "q6", "seed"]
missing = [k for k in keys if k not in j]
problems = []
if missing:
    problems.append("missing keys " + ", ".join(missing))
else:
    if j["n"] != 200: problems.append("n = %r" % j["n"])
    if not abs(j["phi"] - 0.5) < 1e-12: problems.append("phi = %r" % j["phi"])
    if j["seed"] != 1: problems.append("seed = %r" % j["seed"])
    if not (isinstance(j["events"], int) and j["events"] > 0): problems.append("events = %r" % j["events"])
    for k in ["reduced_pressure", "events_per_second", "wall_seconds", "q6"]:
        if not (isinstance(j[k], (int, float)) and math.isfinite(j[k]) and j[k] >= 0):
            problems.append("%s = %r" % (k, j[k]))
    # Dense fluid at 0.5, grown at rate 1e-2: Z of order 10 (Carnahan-Starling 13), far from jamming.
    if not 3.0 < j["reduced_pressure"] < 50.0: problems.append("reduced_pressure = %r" % j["reduced_pressure"])
    if not 0.0 <= j["rattler_fraction"] <= 1.0: problems.append("rattler_fraction = %r" % j["rattler_fraction"])
    # The one verdict describes the written state: a fluid at 0.5 is not jammed.
    if top.get("jammed") is not False or not top.get("verdict", "").startswith("NOT JAMMED: hard spheres"):
        problems.append("verdict = %r, jammed = %r" % (top.get("verdict"), top.get("jammed")))
if problems:
    print("; ".join(problems), file=sys.stderr)
    sys.exit(1)
EOF
  then
    echo "FAIL good run: bad JSON summary" >&2
    sed 's/^/  stdout: /' good.stdout >&2
    failures=$((failures + 1))
  elif [ ! -s out.jpk ]; then
    echo "FAIL good run: out.jpk missing or empty" >&2
    failures=$((failures + 1))
  elif [ -n "$(find . -name '*.tmp.*')" ]; then
    echo "FAIL good run: temporary files left: $(find . -name '*.tmp.*')" >&2
    failures=$((failures + 1))
  else
    echo "ok   good run: out.jpk written, JSON summary complete"
  fi
fi

[ "$failures" -eq 0 ] || { echo "$failures case(s) failed" >&2; exit 1; }
echo "bad_input_generate: all cases ok"
