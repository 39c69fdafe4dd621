#!/usr/bin/env bash
# `jampack compress --checkpoint DIR` (here the jamming-point bisection, a dozen minimisations)
# killed with SIGKILL and repeated with `--resume` ends in the same output bytes as the
# uninterrupted run with the same command line: the finished minimisations in DIR are replayed
# (a damaged entry is redone), and DIR is removed when the run completes. Refused up front, with
# nothing written: a DIR holding an earlier run's minimisations without --resume, --resume
# without --checkpoint, --resume with a missing DIR.
# Usage: compress_resume.sh <jampack binary> <scratch dir>
set -uo pipefail
source "$(dirname "$0")/../support/cli.sh" "$1" "$2"  # JAMPACK, DIR, PY, cd "$DIR"; fail, expect_failure, finish

"$JAMPACK" -q generate --n 500 --seed 4 --hard-sphere-only -o hs.jpk || fail "generate exited $?"
ARGS=(compress ../hs.jpk --phi-c --checkpoint ck -o out.jpk)
mkdir -p ref cut
(cd ref && "$JAMPACK" -q "${ARGS[@]}") || fail "uninterrupted run exited $?"
[ ! -e ref/ck ] || fail "the completed run left its checkpoint directory behind"

(cd cut && exec "$JAMPACK" -q "${ARGS[@]}") &
pid=$!
for _ in $(seq 600); do
  [ "$(ls cut/ck 2> /dev/null | grep -c '^min-')" -ge 4 ] && break
  sleep 0.05
done
kill -9 $pid 2> /dev/null
wait $pid 2> /dev/null
n=$(ls cut/ck 2> /dev/null | grep -c '^min-')
if [ "$n" -ge 4 ]; then
  [ ! -e cut/out.jpk ] || fail "the killed run wrote its output before the kill (kill came too late)"
  cp -r cut/ck ck-copy
  # Damage one entry: it is redone, not trusted.
  f=$(ls cut/ck/min-* | head -n 1)
  head -c 300 "$f" > "$f.cut" && mv "$f.cut" "$f"
  (cd cut && "$JAMPACK" "${ARGS[@]}" --resume 2> resume.log) || fail "resume exited $?"
  grep -q "reused $((n - 1)) finished minimisations" cut/resume.log ||
    fail "the resume did not reuse the $((n - 1)) intact minimisations: $(grep reused cut/resume.log)"
  cmp -s ref/out.jpk cut/out.jpk || fail "the resumed run's output differs from the uninterrupted run's"
  [ ! -e cut/ck ] || fail "the resumed run left its checkpoint directory behind"
  expect_failure without_resume r1.jpk "add --resume" -q compress hs.jpk --phi-c --checkpoint ck-copy -o r1.jpk
  [ "$(ls ck-copy | grep -c '^min-')" -eq "$n" ] || fail "a refused run touched the checkpoint directory"
else
  fail "fewer than 4 minimisations in the checkpoint directory within 30 s ($n)"
fi
touch afile
expect_failure checkpoint_is_a_file r4.jpk "not a directory" -q compress hs.jpk --phi-c --checkpoint afile -o r4.jpk
expect_failure resume_without r2.jpk "--resume needs --checkpoint" -q compress hs.jpk --phi-c --resume -o r2.jpk
expect_failure resume_missing r3.jpk "no checkpoint to resume" -q compress hs.jpk --phi-c --checkpoint none --resume \
  -o r3.jpk
finish
