#!/usr/bin/env bash
# A plain `jampack dem --checkpoint` run (friction, normal, tangential and global damping, a
# strain rate, a dump) killed with SIGKILL and continued with the same command line plus
# `--resume` ends in the same output bytes and the same dump as the uninterrupted run; two
# identical runs give identical files (no timing figure in the state file); a resume refuses a
# checkpoint of other options, a file that is not a checkpoint, --resume without --checkpoint, a
# checkpoint that is not .jpk or is the output, a zero interval; a completed run removes its
# checkpoint.
# Usage: dem_resume.sh <jampack binary> <scratch dir>
set -uo pipefail
source "$(dirname "$0")/../support/cli.sh" "$1" "$2"  # JAMPACK, DIR, PY, cd "$DIR"; fail, expect_failure, finish

"$JAMPACK" -q generate --n 300 --seed 2 --pressure 1e5 -o start.jpk || fail "generate exited $?"
ARGS=(dem ../start.jpk --friction 0.4 --restitution 0.6 --tangential-damping 0.5 --global-damping 2000
      --strain-rate -2 -2 -1 --steps 30000 --dump out.dump --dump-every 4000
      --checkpoint ck.jpk --checkpoint-every 0.02 -o out.jpk)
mkdir -p ref again cut
(cd ref && "$JAMPACK" -q "${ARGS[@]}") || fail "uninterrupted run exited $?"
[ ! -e ref/ck.jpk ] && [ ! -e ref/ck.jpk.dump ] || fail "the completed run left its checkpoint behind"
(cd again && "$JAMPACK" -q "${ARGS[@]}") || fail "second run exited $?"
cmp -s ref/out.jpk again/out.jpk || fail "two identical runs wrote different state files"

# Kill the run once a checkpoint exists (at most 60 s), then resume.
(cd cut && exec "$JAMPACK" -q "${ARGS[@]}") &
pid=$!
for _ in $(seq 600); do
  [ -s cut/ck.jpk ] && break
  sleep 0.1
done
kill -9 $pid 2> /dev/null
wait $pid 2> /dev/null
if [ -s cut/ck.jpk ]; then
  [ ! -e cut/out.jpk ] || fail "the killed run wrote its output before the kill (kill came too late)"
  cp cut/ck.jpk checkpoint-copy.jpk
  (cd cut && "$JAMPACK" -q "${ARGS[@]}" --resume) || fail "resume exited $?"
  cmp -s ref/out.jpk cut/out.jpk || fail "the resumed run's state differs from the uninterrupted run's"
  cmp -s ref/out.dump cut/out.dump || fail "the resumed run's dump differs from the uninterrupted run's"
  [ ! -e cut/ck.jpk ] || fail "the resumed run left its checkpoint behind"
  # Refusals: one error line, nothing written.
  cp checkpoint-copy.jpk ck2.jpk
  cp checkpoint-copy.jpk ck3.jpk
  expect_failure other_options r1.jpk "other options: friction" -q dem start.jpk --friction 0.3 --restitution 0.6 \
    --tangential-damping 0.5 --global-damping 2000 --strain-rate -2 -2 -1 --steps 30000 --dump r1.dump \
    --dump-every 4000 --checkpoint ck2.jpk --resume -o r1.jpk
  expect_failure other_steps r2.jpk "other options: steps" -q dem start.jpk --friction 0.4 --restitution 0.6 \
    --tangential-damping 0.5 --global-damping 2000 --strain-rate -2 -2 -1 --steps 40000 --dump r2.dump \
    --dump-every 4000 --checkpoint ck3.jpk --resume -o r2.jpk
  [ -e ck2.jpk ] && [ -e ck3.jpk ] || fail "a refused resume removed the checkpoint"
else
  fail "no checkpoint appeared within 60 s"
fi
expect_failure not_a_checkpoint r3.jpk "not a checkpoint of a plain" -q dem start.jpk --steps 10 --checkpoint start.jpk \
  --resume -o r3.jpk
expect_failure resume_without r4.jpk "--resume needs --checkpoint" -q dem start.jpk --steps 10 --resume -o r4.jpk
expect_failure not_jpk r5.jpk "must be a .jpk" -q dem start.jpk --steps 10 --checkpoint ck.xyz -o r5.jpk
expect_failure every_zero r7.jpk "--checkpoint-every must be > 0" -q dem start.jpk --steps 10 --checkpoint ck7.jpk \
  --checkpoint-every 0 -o r7.jpk
expect_failure same_as_output r8.jpk "must differ from -o" -q dem start.jpk --steps 10 --checkpoint r8.jpk -o r8.jpk
expect_failure no_checkpoint r6.jpk "no checkpoint to resume" -q dem start.jpk --steps 10 --checkpoint none.jpk \
  --resume -o r6.jpk
finish
