#!/usr/bin/env bash
# `jampack generate --checkpoint` killed (SIGKILL) and continued with `--resume` ends in the same
# bytes as the uninterrupted run with the same command line, whichever stage the kill hit:
#  - during the hard-sphere stage (the checkpoint holds the event-driven engine's whole state at
#    a global synchronisation, which every run does at the same point);
#  - during the soft stage (the checkpoint written when it starts: it is deterministic from there);
#  - during the frictional stage (--friction: its snapshots after committed increments; with a
#    list of coefficients, inside a later coefficient);
# a completed run (uninterrupted or resumed) removes its checkpoint (FILE, FILE.d, FILE.hard.jpk);
# and a resume refuses what it cannot continue: a file without a checkpoint header, a checkpoint
# with a damaged engine state, a --checkpoint path that is not .jpk or is the output.
# Usage: generate_resume.sh <jampack binary> <scratch dir>
set -uo pipefail
source "$(dirname "$0")/../support/cli.sh" "$1" "$2"  # JAMPACK, DIR, PY, cd "$DIR"; fail, expect_failure, finish

# The same command line in three directories, so that the provenance (it records the command)
# is the same too.
ARGS=(generate --n 2000 --seed 5 --pressure 1e5 --checkpoint ck.jpk --checkpoint-every 0.2 -o out.jpk)
mkdir -p ref hs soft
(cd ref && "$JAMPACK" -q "${ARGS[@]}") || fail "uninterrupted run exited $?"

# no_checkpoint DIR WHAT: a completed run left no checkpoint file, directory or temporary behind.
no_checkpoint() {
  local left
  left=$(cd "$1" && ls -d ck.jpk* 2> /dev/null)
  [ -z "$left" ] || fail "$2: the completed run left its checkpoint behind: $left"
}
no_checkpoint ref "uninterrupted run"

# wait_for DIR PATTERN: until the checkpoint in DIR has PATTERN in its header (at most 60 s).
wait_for() {
  for _ in $(seq 600); do
    [ -s "$1/ck.jpk" ] && head -n 2 "$1/ck.jpk" | grep -q "$2" && return 0
    sleep 0.1
  done
  return 1
}

for stage in hs soft; do
  pattern='"stage":"hard-sphere"'
  [ $stage = soft ] && pattern='"stage":"soft"'
  (cd $stage && exec "$JAMPACK" -q "${ARGS[@]}") &
  pid=$!
  if wait_for $stage "$pattern"; then
    kill -9 $pid 2> /dev/null
    wait $pid 2> /dev/null
    [ ! -e $stage/out.jpk ] || fail "$stage: the killed run wrote its output before the kill (kill came too late)"
    cp $stage/ck.jpk $stage-checkpoint.jpk  # the resumed run goes on writing ck.jpk
    (cd $stage && "$JAMPACK" -q generate --resume ck.jpk -o out.jpk) || fail "$stage: resume exited $?"
    cmp -s ref/out.jpk $stage/out.jpk || fail "$stage: the resumed run's output differs from the uninterrupted run's"
    no_checkpoint $stage "$stage: resumed run"
  else
    kill -9 $pid 2> /dev/null
    fail "$stage: no checkpoint of that stage appeared within 60 s"
  fi
done

# The frictional stage (--friction): its snapshots (stage "frictional": the committed state with
# the springs, the protocol's step control and counts) continue bit for bit too.
FARGS=(generate --n 300 --seed 1 --friction 0.3 --pressure 1e5 --checkpoint ck.jpk --checkpoint-every 1e-9 -o out.jpk)
mkdir -p fref fric
(cd fref && "$JAMPACK" -q "${FARGS[@]}") || fail "frictional: uninterrupted run exited $?"
(cd fric && exec "$JAMPACK" -q "${FARGS[@]}") &
pid=$!
if wait_for fric '"stage":"frictional"'; then
  sleep 0.2
  kill -9 $pid 2> /dev/null
  wait $pid 2> /dev/null
  [ ! -e fric/out.jpk ] || fail "frictional: the killed run wrote its output before the kill (kill came too late)"
  (cd fric && "$JAMPACK" generate --resume ck.jpk -o out.jpk 2> resume.log) || fail "frictional: resume exited $?"
  grep -q "continuing the frictional stage from its checkpoint" fric/resume.log ||
    fail "frictional: the resume did not continue the frictional stage"
  cmp -s fref/out.jpk fric/out.jpk || fail "frictional: the resumed run's output differs from the uninterrupted run's"
  no_checkpoint fric "frictional: resumed run"
else
  kill -9 $pid 2> /dev/null
  fail "frictional: no checkpoint of the frictional stage appeared within 60 s"
fi

# A list of coefficients: each starts from the same hard-sphere packing (ck.jpk.hard.jpk); killed
# inside the second one, the resume keeps the first's file and ends in the same bytes.
LARGS=(generate --n 300 --seed 1 --friction 0.1,0.3 --pressure 1e5 --checkpoint ck.jpk --checkpoint-every 1e-9 -o mus)
mkdir -p lref list
(cd lref && "$JAMPACK" -q "${LARGS[@]}") || fail "list: uninterrupted run exited $?"
(cd list && exec "$JAMPACK" -q "${LARGS[@]}") &
pid=$!
if wait_for list '"friction_index":1'; then
  sleep 0.2
  kill -9 $pid 2> /dev/null
  wait $pid 2> /dev/null
  [ ! -e list/mus/mu-01.jpk ] || fail "list: the killed run wrote its last output before the kill (kill came too late)"
  mkdir -p nohard && cp list/ck.jpk nohard/ && find nohard -name '*.tmp.*' -delete
  (cd list && "$JAMPACK" generate --resume ck.jpk -o mus 2> resume.log) || fail "list: resume exited $?"
  grep -q "coefficient 1" list/resume.log || fail "list: the resume did not continue at the second coefficient"
  for k in 00 01; do
    cmp -s lref/mus/mu-$k.jpk list/mus/mu-$k.jpk || fail "list: mu-$k.jpk differs after the resume"
  done
  no_checkpoint lref "list: uninterrupted run"
  no_checkpoint list "list: resumed run"
  (cd nohard && expect_failure resume_no_hard mus "hard-sphere packing every coefficient starts from" -q generate \
    --resume ck.jpk -o mus)
else
  kill -9 $pid 2> /dev/null
  fail "list: no checkpoint of the second coefficient appeared within 60 s"
fi

# Refusals: one error line, nothing written.
"$JAMPACK" -q generate --n 100 --seed 1 --hard-sphere-only -o plain.jpk || fail "plain run exited $?"
expect_failure resume_plain r1.jpk "not a checkpoint" -q generate --resume plain.jpk -o r1.jpk
if [ -s hs-checkpoint.jpk ]; then
  # Drop one particle's velocity triple from the engine state: the lengths no longer match.
  $PY - hs-checkpoint.jpk damaged.jpk <<'PY' || fail "could not damage the checkpoint"
import json, sys
lines = open(sys.argv[1]).read().split("\n")
meta = json.loads(lines[1][5:])
meta["hard_sphere_engine"]["v"] = meta["hard_sphere_engine"]["v"][3:]
lines[1] = "meta " + json.dumps(meta)
open(sys.argv[2], "w").write("\n".join(lines))
PY
  expect_failure resume_damaged r2.jpk "hard-sphere checkpoint" -q generate --resume damaged.jpk -o r2.jpk
fi
expect_failure checkpoint_not_jpk r3.jpk ".jpk" generate --n 100 --checkpoint ck.xyz -o r3.jpk
cp plain.jpk same.jpk
expect_failure checkpoint_is_output - "must differ from -o" generate --n 100 --checkpoint same.jpk -o ./same.jpk
cmp -s plain.jpk same.jpk || fail "checkpoint_is_output: the refused run changed the existing file"
finish
