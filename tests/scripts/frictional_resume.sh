#!/usr/bin/env bash
# `jampack compress --friction MU --checkpoint DIR` (here 49 increments from a frictionless
# packing at 1e5 Pa to 1e7 Pa, a snapshot after every one) killed with SIGKILL and repeated with
# `--resume` ends in the same output bytes as the uninterrupted run with the same command line
# (state, springs, rotations, counts, provenance); DIR is removed when the run completes.
# Refused up front, with nothing written: a DIR holding a snapshot without --resume, --resume
# with another target (the snapshot is not touched), --resume without a snapshot, a --sigma-zz
# ramp with --checkpoint, --checkpoint-every without --friction. A --sigma-zz ramp resumes from
# -o DIR/checkpoint.jpk the same way, and sweep --friction from DIR/rung-checkpoint.jpk.
# Usage: frictional_resume.sh <jampack binary> <scratch dir>
set -uo pipefail
SUPPORT="$(cd "$(dirname "$0")/../support" && pwd)"
source "$(dirname "$0")/../support/cli.sh" "$1" "$2"  # JAMPACK, DIR, PY, cd "$DIR"; fail, expect_failure, finish

"$JAMPACK" -q generate --n 600 --seed 1 --pressure 1e5 -o p.jpk || fail "generate exited $?"
ARGS=(compress ../p.jpk --friction 0.3 --pressure 1e7 --max-step 2e-4 --checkpoint ck --checkpoint-every 1e-9
      -o out.jpk)
mkdir -p ref cut
(cd ref && "$JAMPACK" -q "${ARGS[@]}") || fail "uninterrupted run exited $?"
[ -s ref/out.jpk ] || fail "the uninterrupted run wrote no output"
[ ! -e ref/ck ] || fail "the completed run left its checkpoint directory behind"

(cd cut && exec "$JAMPACK" -q "${ARGS[@]}") &
pid=$!
for _ in $(seq 1500); do
  [ -e cut/ck/frictional.jpk ] && break
  sleep 0.02
done
sleep 0.2
kill -9 $pid 2> /dev/null
wait $pid 2> /dev/null
if [ -e cut/ck/frictional.jpk ]; then
  [ ! -e cut/out.jpk ] || fail "the killed run wrote its output before the kill (kill came too late)"
  mkdir -p other && cp -r cut/ck other/ck && find other -name '*.tmp.*' -delete
  (cd cut && "$JAMPACK" "${ARGS[@]}" --resume 2> resume.log) || fail "resume exited $?"
  grep -q "resuming from ck/frictional.jpk" cut/resume.log || fail "the resume did not say it resumed"
  cmp -s ref/out.jpk cut/out.jpk || fail "the resumed run's output differs from the uninterrupted run's"
  [ ! -e cut/ck ] || fail "the resumed run left its checkpoint directory behind"
  # Refused, the snapshot untouched: no --resume; another target (the library's check); another
  # option (the command's check).
  cp other/ck/frictional.jpk snapshot.jpk
  (cd other && expect_failure without_resume r1.jpk "add --resume" -q compress ../p.jpk --friction 0.3 \
    --pressure 1e7 --max-step 2e-4 --checkpoint ck --checkpoint-every 1e-9 -o r1.jpk)
  (cd other && expect_failure other_target r2.jpk "another protocol, target" -q compress ../p.jpk --friction 0.3 \
    --pressure 2e7 --max-step 2e-4 --checkpoint ck --checkpoint-every 1e-9 -o r2.jpk --resume)
  (cd other && expect_failure other_option r3.jpk "first difference: max_step" -q compress ../p.jpk \
    --friction 0.3 --pressure 1e7 --max-step 1e-4 --checkpoint ck --checkpoint-every 1e-9 -o r3.jpk --resume)
  cmp -s snapshot.jpk other/ck/frictional.jpk || fail "a refused run touched the checkpoint"
else
  fail "no frictional snapshot in the checkpoint directory within 30 s"
fi
expect_failure resume_missing r7.jpk "no frictional checkpoint to resume" -q compress p.jpk --friction 0.3 \
  --pressure 1e7 --checkpoint none --resume -o r7.jpk
expect_failure resume_without r4.jpk "--resume needs --checkpoint" -q compress p.jpk --friction 0.3 --pressure 1e7 \
  --resume -o r4.jpk
expect_failure ramp_checkpoint r5 "no --checkpoint DIR" -q compress p.jpk --friction 0.3 --sigma-zz 2e5,3e5 \
  --checkpoint ck5 -o r5

# A --sigma-zz ramp keeps its checkpoint in -o DIR/checkpoint.jpk (the targets done and the
# current target's snapshot): killed inside a later target and resumed, every target state is
# the uninterrupted run's, byte for byte, and the checkpoint is gone at the end.
RARGS=(compress ../p.jpk --friction 0.3 --sigma-zz 2e5,5e5,1e6,2e6,5e6 --max-step 2e-4 --checkpoint-every 1e-9
       -o ramp)
mkdir -p rref rcut
(cd rref && "$JAMPACK" -q "${RARGS[@]}") || fail "ramp: uninterrupted run exited $?"
[ -s rref/ramp/target-04.jpk ] && [ ! -e rref/ramp/checkpoint.jpk ] || fail "ramp: the uninterrupted run's files"
(cd rcut && exec "$JAMPACK" -q "${RARGS[@]}") &
pid=$!
for _ in $(seq 1500); do
  [ -e rcut/ramp/target-01.jpk ] && break
  sleep 0.02
done
kill -9 $pid 2> /dev/null
wait $pid 2> /dev/null
if [ -e rcut/ramp/target-01.jpk ] && [ -e rcut/ramp/checkpoint.jpk ]; then
  [ ! -e rcut/ramp/target-04.jpk ] || fail "ramp: the killed run finished before the kill (kill came too late)"
  mkdir -p rcopy && cp -r rcut/ramp rcopy/ && find rcopy -name '*.tmp.*' -delete
  (cd rcopy && expect_failure ramp_without_resume - "add --resume" -q "${RARGS[@]}")
  (cd rcut && "$JAMPACK" "${RARGS[@]}" --resume 2> resume.log) || fail "ramp: resume exited $?"
  grep -q "resuming the ramp from ramp/checkpoint.jpk at target" rcut/resume.log || fail "ramp: no resume line"
  for k in 00 01 02 03 04; do
    cmp -s rref/ramp/target-$k.jpk rcut/ramp/target-$k.jpk || fail "ramp: target-$k.jpk differs after the resume"
  done
  [ -z "$(ls rcut/ramp | grep checkpoint)" ] || fail "ramp: the completed run left its checkpoint (or a temporary) behind"
else
  fail "ramp: no first target and checkpoint within 30 s"
fi
# sweep --friction keeps a snapshot of the rung in progress (DIR/rung-checkpoint.jpk): killed
# inside a later rung, --resume keeps the finished rungs, continues inside the rung, and every
# step state (data and header but the command line in its provenance) and sweep.csv equal the
# uninterrupted run's; the snapshot is gone at the end.
SARGS=(sweep ../p.jpk --friction 0.3 --pressures 2e5:5e6:4 --max-step 2e-4 --checkpoint-every 1e-9 -o run)
mkdir -p sref scut
(cd sref && "$JAMPACK" -q "${SARGS[@]}") || fail "sweep: uninterrupted run exited $?"
(cd scut && exec "$JAMPACK" -q "${SARGS[@]}") &
pid=$!
for _ in $(seq 3000); do
  [ -e scut/run/step-01.jpk ] && [ -e scut/run/rung-checkpoint.jpk ] && break
  sleep 0.01
done
sleep 0.05
kill -9 $pid 2> /dev/null
wait $pid 2> /dev/null
if [ -e scut/run/step-01.jpk ]; then
  [ ! -e scut/run/step-03.jpk ] || fail "sweep: the killed run finished before the kill (kill came too late)"
  (cd scut && "$JAMPACK" "${SARGS[@]}" --resume 2> resume.log) || fail "sweep: resume exited $?"
  grep -q "resume: continuing step [12] from run/rung-checkpoint.jpk" scut/resume.log ||
    fail "sweep: the resume did not continue inside a rung: $(grep resume: scut/resume.log)"
  "$PY" "$SUPPORT/same_states.py" sref/run scut/run step-00.jpk step-01.jpk step-02.jpk step-03.jpk sweep.csv ||
    fail "sweep: the resumed run differs from the uninterrupted one"
  [ -z "$(ls scut/run | grep rung-checkpoint)" ] || fail "sweep: the completed run left its rung snapshot behind"
  echo "ok   sweep --friction --resume inside a rung: the four step states and sweep.csv as uninterrupted"
else
  fail "sweep: no second step within 30 s"
fi
expect_failure ramp_resume_missing - "no checkpoint.jpk" -q compress p.jpk --friction 0.3 --sigma-zz 2e5,3e5 \
  -o noramp --resume
expect_failure every_frictionless r6.jpk "--checkpoint-every goes with --friction" -q compress p.jpk --pressure 2e5 \
  --checkpoint ck6 --checkpoint-every 5 -o r6.jpk
finish
