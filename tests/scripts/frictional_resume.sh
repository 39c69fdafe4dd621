#!/usr/bin/env bash
# `jampack compress --friction MU --checkpoint DIR` (here 49 increments from a frictionless
# packing at 1e5 Pa to 1e7 Pa, a snapshot after every one) killed with SIGKILL and repeated with
# `--resume` ends in the same output bytes as the uninterrupted run with the same command line
# (state, springs, rotations, counts, provenance); DIR is removed when the run completes.
# Refused up front, with nothing written: a DIR holding a snapshot without --resume, --resume
# with another target (the snapshot is not touched), --resume without a snapshot, a --sigma-zz
# ramp with --checkpoint, --checkpoint-every without --friction.
# Usage: frictional_resume.sh <jampack binary> <scratch dir>
set -uo pipefail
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
expect_failure ramp r5 "take one target" -q compress p.jpk --friction 0.3 --sigma-zz 2e5,3e5 --checkpoint ck5 -o r5
expect_failure every_frictionless r6.jpk "--checkpoint-every goes with --friction" -q compress p.jpk --pressure 2e5 \
  --checkpoint ck6 --checkpoint-every 5 -o r6.jpk
finish
