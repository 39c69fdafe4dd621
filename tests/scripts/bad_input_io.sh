#!/usr/bin/env bash
# Bad input to `jampack convert`: non-zero exit, exactly one "jampack: error:" line on stderr,
# no output file and no temporary file left behind.
# Usage: bad_input_io.sh <jampack binary> <scratch dir>
set -uo pipefail
source "$(dirname "$0")/../support/cli.sh" "$1" "$2"  # JAMPACK, DIR, PY, cd "$DIR"; fail, expect_failure, finish

printf '# box 1 1 1\n0.5 0.5 0.5 0.1\n0.2 0.2 0.2 0.1\n' > good.xyzr
printf '# box 1 1 1\n0.5 0.5 0.5 0.1\n0.2 0.2 0.2 nan\n' > nan.xyzr
printf '# box 1 1 1\n0.5 0.5 0.5 0.1\n0.2 0.2 0.2 -0.1\n' > negative.xyzr
"$JAMPACK" -q convert good.xyzr --to native -o good.jpk || { echo "cannot make a valid native file" >&2; exit 1; }
size=$(stat -c %s good.jpk)
head -c $((size - 12)) good.jpk > truncated.jpk


expect_failure nan_radius out_nan.xyz "" convert nan.xyzr --to xyz -o out_nan.xyz
expect_failure negative_radius out_neg.data "" convert negative.xyzr --to lammps-data -o out_neg.data
expect_failure truncated_native out_trunc.xyz "" convert truncated.jpk --to xyz -o out_trunc.xyz
expect_failure missing_file out_missing.xyz "" convert no_such_file.jpk --to xyz -o out_missing.xyz
expect_failure unknown_format out_unknown.pdb "" convert good.xyzr --to pdb -o out_unknown.pdb
expect_failure missing_dir no_such_dir/out.xyz "" convert good.xyzr --to xyz -o no_such_dir/out.xyz
grep -v '^#' good.xyzr > nobox.txt
expect_failure no_box out_nobox.xyz "" convert nobox.txt --to xyz -o out_nobox.xyz
expect_failure missing_output out_none.xyz "" convert good.xyzr --to xyz

# A failed conversion must not touch an existing output either.
cp good.jpk existing.jpk
"$JAMPACK" convert nan.xyzr --to native -o existing.jpk 2> /dev/null
cmp -s good.jpk existing.jpk || { echo "FAIL existing output was modified by a failed convert" >&2; failures=$((failures + 1)); }

[ "$failures" -eq 0 ] || { echo "$failures case(s) failed" >&2; exit 1; }
echo "bad_input_io: all cases ok"
