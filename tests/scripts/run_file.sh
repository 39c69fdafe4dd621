#!/usr/bin/env bash
# `jampack run RUN.toml` (issue 16 item 4): a pipeline in a file runs the same subcommands as the
# equivalent command lines:
#  - generate (N = 100, 1e5 Pa), compress --friction 0.2 --pressure 2e5, analyze: every state the
#    run writes equals the one the equivalent flags write, bit for bit after the header, and
#    analyze's tables are the same bytes (comment lines aside);
#  - each output records the run (provenance.run: the file, its text, stage k of 3) beside the
#    equivalent command line;
#  - a bad run file (TOML syntax, unknown command, unknown option, a flag given a value, a value
#    option given true, a missing input, CLI11's own checks such as --phi with --pressure or a
#    number that is not one, in the LAST stage) fails with one line naming the file (and line)
#    before any stage runs: nothing is written. (A command's own checks beyond CLI11's run when
#    its stage starts, before it computes anything.)
# Usage: run_file.sh <jampack binary> <scratch dir>
set -uo pipefail
source "$(dirname "$0")/../support/cli.sh" "$1" "$2"  # JAMPACK, DIR, PY, cd "$DIR"; fail, expect_failure

cat > run.toml <<'TOML'
# a frictionless packing, then friction, then its analysis
[[stage]]
command = "generate"
n = 100
seed = 5
pressure = 1e5
output = "p.jpk"

[[stage]]
command = "compress"
input = "p.jpk"
friction = 0.2
pressure = 2e5
output = "f.jpk"

[[stage]]
command = "analyze"
input = "f.jpk"
output = "fa"
TOML
"$JAMPACK" run run.toml 2> run.log || fail "run exited $?: $(tail -1 run.log)"
mkdir -p flags && cd flags
"$JAMPACK" -q generate --n 100 --seed 5 --pressure 1e5 -o p.jpk || fail "generate exited $?"
"$JAMPACK" -q compress p.jpk --friction 0.2 --pressure 2e5 -o f.jpk || fail "compress exited $?"
"$JAMPACK" -q analyze f.jpk -o fa || fail "analyze exited $?"
cd ..
for f in p.jpk f.jpk; do
  cmp -s <(tail -n +3 "$f") <(tail -n +3 "flags/$f") && echo "ok   $f: the run's state = the flags' state (bit for bit)" ||
    fail "$f differs between run and flags"
done
for t in contacts.csv particles.csv forces_normal_log.csv; do
  cmp -s <(grep -v '^#' "fa/$t") <(grep -v '^#' "flags/fa/$t") && echo "ok   fa/$t: same bytes" || fail "fa/$t differs"
done
$PY - <<'PY' || fail "provenance.run"
import json
ok = True
text = open("run.toml").read()
for k, f in ((1, "p.jpk"), (2, "f.jpk")):
    meta = json.loads(open(f).read().split("\n")[1][5:])
    r = meta["provenance"].get("run", {})
    good = r.get("file") == "run.toml" and r.get("stage") == k and r.get("stages") == 3 and r.get("text") == text
    cmd = meta["provenance"]["command"]
    print("%s %s: provenance.run stage %s of %s, command '%s'" % ("ok  " if good else "FAIL", f, r.get("stage"), r.get("stages"), cmd))
    ok = ok and good and cmd.startswith("jampack " + ("generate" if k == 1 else "compress"))
raise SystemExit(0 if ok else 1)
PY

mkdir -p bad && cd bad
bad() {  # bad NAME KEYWORD: run NAME.toml (from stdin), must fail before stage 1 writes x.jpk
  cat > "$1.toml"
  expect_failure "$1" x.jpk "$2" run "$1.toml"
}
printf '[[stage]]\ncommand = "generate"\nn = \n' | bad syntax "syntax.toml:3"
printf '[[stage]]\ncommand = "generat"\nn = 10\n' | bad command "unknown command 'generat'"
printf '[[stage]]\ncommand = "generate"\nn = 10\noutput = "x.jpk"\n[[stage]]\ncommand = "info"\ninput = "x.jpk"\nfrobnicate = 1\n' |
  bad option "option.toml:8"
printf '[[stage]]\ncommand = "generate"\nn = 10\njson = 3\noutput = "x.jpk"\n' | bad flag-value "is a flag"
printf '[[stage]]\ncommand = "generate"\nn = true\noutput = "x.jpk"\n' | bad value-bool "takes a value"
printf '[[stage]]\ncommand = "generate"\nn = 10\noutput = "x.jpk"\n[[stage]]\ncommand = "info"\ninput = "nope.jpk"\n' |
  bad missing-input "nope.jpk does not exist"
printf '[[stage]]\ncommand = "generate"\nn = 10\noutput = "x.jpk"\n[[stage]]\ncommand = "compress"\ninput = "x.jpk"\nphi = 0.6\npressure = 1e5\n' |
  bad cli11 "stage 2 (compress)"
printf '[[stage]]\ncommand = "generate"\nn = 10\noutput = "x.jpk"\n[[stage]]\ncommand = "compress"\ninput = "x.jpk"\npressure = "high"\n' |
  bad last-stage "stage 2 (compress)"
expect_failure no-file - "cannot open" run absent.toml
cd ..
finish
