#!/usr/bin/env bash
# Fault suite (issue 17): one case per class of bad input or fault, each asserting the exit status,
# exactly one "jampack: error:" line naming the problem, that an existing output file was not
# touched (checksum before/after), that no temporary file is left, and that the command ends
# within a time limit (a hang or a late check fails the case). Classes:
#   1 crashes and hangs: absurd radii, size ratios, growth rates, N (refused up front)
#   2 silent nonsense: invalid growth rates, a local jam taken for a packing, a DEM blow-up, a
#     corrupted state file read as a packing
#   3 zero that meant "not given"
#   4 a failed run that replaced the user's file (now OUT.failed.EXT)
#   5 late checks of output paths (now before any computation)
#   6 internal errors (bad_alloc, filesystem errors) where a user error deserves one line
# Tiny N everywhere: the whole suite runs in well under a minute.
# Usage: fault_suite.sh <jampack binary> <scratch dir>
set -uo pipefail
GLASS=$(realpath "$(dirname "$0")/../../data/glass_n300_p1e5.jpk")  # a jammed Hertz packing, N = 300
source "$(dirname "$0")/../support/cli.sh" "$1" "$2"  # JAMPACK, DIR, PY, cd "$DIR"; fail, finish

# Inputs: a hard-sphere state at phi 0.3 (below jamming), the reference output every case must
# leave alone, corrupted copies of the state.
"$JAMPACK" -q generate --n 60 --phi 0.3 --seed 4 -o low.jpk || { echo "cannot make the input state" >&2; exit 1; }
cp low.jpk keep.jpk
"$JAMPACK" -q convert low.jpk -o keep.xyz || exit 1
KEEP_SUM=$(md5sum keep.jpk keep.xyz)
# Line 10 is particle 5: its radius exponent corrupted (p-14 -> p-4: phi ~ 5e6; p-14 -> p+60: 2e18 m).
sed -E '10s/^0x([0-9a-f.]+)p-14 /0x\1p-4 /' low.jpk > corrupt_phi.jpk
sed -E '10s/^0x([0-9a-f.]+)p-14 /0x\1p+60 /' low.jpk > corrupt_radius.jpk
cmp -s low.jpk corrupt_phi.jpk && { echo "corruption of line 10 did not apply" >&2; exit 1; }
"$JAMPACK" -q convert low.jpk -o low.xyz || exit 1
"$JAMPACK" -q convert low.jpk -o low.dump || exit 1
awk 'NR == 5 { $5 = $5 * 1e3 } { print }' low.xyz > corrupt.xyz  # atom 2 (line 5): radius x 1000
# One radius of 1e-12 m among 1e-4 m (size ratio 1e8), as a table and as a radii file.
printf '# box 1e-3 1e-3 1e-3\n1e-4 1e-4 1e-4 1e-4\n5e-4 5e-4 5e-4 1e-4\n8e-4 2e-4 6e-4 1e-12\n2e-4 7e-4 3e-4 1e-4\n' > tiny.xyzr
printf '1e-4\n1e-12\n' > radii_ratio.txt
mkdir -p notadir_parent && touch afile

# expect_fault NAME KEYWORD TIMEOUT ARGS...: jampack -q ARGS must exit 1 within TIMEOUT seconds
# with one "jampack: error:" line containing KEYWORD (case-insensitive), no "internal error",
# keep.jpk and keep.xyz unchanged and no temporary file.
expect_fault() {
  local name=$1 keyword=$2 limit=$3
  shift 3
  timeout "$limit" "$JAMPACK" -q "$@" > "$name.stdout" 2> "$name.stderr"
  local rc=$?
  local problems=""
  [ "$rc" -ne 124 ] || problems+=" no answer within ${limit}s (hang, or checked too late);"
  [ "$rc" -eq 1 ] || problems+=" exit status $rc (expected 1);"
  [ "$(wc -l < "$name.stderr")" -eq 1 ] || problems+=" stderr has $(wc -l < "$name.stderr") lines;"
  head -n 1 "$name.stderr" | grep -q '^jampack: error: ' || problems+=" stderr does not start with 'jampack: error: ';"
  ! grep -q 'internal error' "$name.stderr" || problems+=" internal error;"
  grep -qiF -- "$keyword" "$name.stderr" || problems+=" message does not mention '$keyword';"
  [ "$(md5sum keep.jpk keep.xyz)" = "$KEEP_SUM" ] || problems+=" an existing output was modified;"
  local tmps
  tmps=$(find . -name '*.tmp.*')
  [ -z "$tmps" ] || problems+=" temporary files left: $tmps;"
  if [ -n "$problems" ]; then
    echo "FAIL $name (jampack $*):$problems" >&2
    sed 's/^/  stderr: /' "$name.stderr" | head -n 5 >&2
    failures=$((failures + 1))
    cp low.jpk keep.jpk
    "$JAMPACK" -q convert low.jpk -o keep.xyz
  else
    echo "ok   $name: $(cat "$name.stderr")"
  fi
}
# expect_file NAME PATH: the failed run's partial result must be where the message says.
expect_file() { [ -s "$2" ] || fail "$1: $2 was not written"; rm -f "$2"; }
# A long run (tens of seconds), to show that a path or option check comes before it.
LONG=(generate --n 20000 --jam --hard-sphere-only --seed 1)

echo "== 1: crashes and hangs"
expect_fault radius_tiny "--radius" 10 generate --n 50 --phi 0.3 --radius 1e-300 -o keep.jpk
expect_fault radius_huge "--radius" 10 generate --n 50 --phi 0.3 --radius 1e300 -o keep.jpk
expect_fault size_ratio_bi "size ratio" 10 generate --n 50 --size-dist bi:0.5:1e6 -o keep.jpk
expect_fault size_ratio_uniform "size ratio" 10 generate --n 50 --size-dist uniform:0.57 -o keep.jpk
printf '1e-4\n1e-300\n' > radii_tiny.txt
expect_fault radii_file_tiny "radii_tiny.txt:2:" 10 generate --n 50 --radii-file radii_tiny.txt -o keep.jpk
expect_fault size_ratio_radii_file "size ratio" 10 generate --n 50 --radii-file radii_ratio.txt -o keep.jpk
expect_fault size_ratio_from_state "tiny.xyzr" 10 generate --from tiny.xyzr -o keep.jpk
expect_fault size_ratio_dem_start "size ratio" 10 dem --protocol paper --n 50 --size-dist bi:0.5:1e6 --stress 1e5 -o dem_out
expect_fault rate_10 "--rate" 10 generate --n 50 --rate 10 -o keep.jpk
expect_fault sweep_rate_10 "--rate" 10 sweep --n 50 --rate 10 -o sweep_out
[ ! -e sweep_out ] || fail "sweep_rate_10: created sweep_out"
expect_fault jam_pressure_unreachable "--jam-pressure" 10 generate --n 100 --jam-pressure 1e20 -o keep.jpk
expect_fault n_int_overflow "--n" 10 generate --n 2147483648 -o keep.jpk
expect_fault n_memory "memory" 10 generate --n 2000000000 -o keep.jpk
expect_fault sweep_n_memory "memory" 10 sweep --n 2000000000 -o sweep_out
expect_fault dem_n_memory "memory" 10 dem --protocol paper --n 2000000000 --stress 1e5 -o dem_out

echo "== 2: silent nonsense"
expect_fault rate_1 "--rate" 10 generate --n 50 --rate 1 -o keep.jpk
expect_fault rate_3 "--rate" 10 generate --n 50 --rate 3 -o keep.jpk
expect_fault rate_1e6 "--rate" 10 generate --n 50 --rate 1e6 -o keep.jpk
# A local jam (too fast growth) is refused where the hard-sphere packing is the output; where the
# soft stage follows (--jam), that stage locates the jamming point and gives the verdict itself.
expect_fault local_jam "rigid contact network" 20 generate --n 100 --jam --hard-sphere-only --rate 0.1 --seed 1 -o keep.jpk
expect_file local_jam keep.failed.jpk
expect_fault dem_blow_up "blew up" 20 dem "$GLASS" --steps 300 --dt 1e-6 --force -o keep.jpk
expect_file dem_blow_up keep.failed.jpk
expect_fault corrupt_phi "corrupt_phi.jpk:10:" 10 convert corrupt_phi.jpk -o keep.xyz
grep -q "physically impossible" corrupt_phi.stderr || fail "corrupt_phi: message does not say 'physically impossible'"
expect_fault corrupt_radius "corrupt_radius.jpk:10:" 10 convert corrupt_radius.jpk -o keep.xyz
expect_fault corrupt_xyz "corrupt.xyz:5:" 10 info corrupt.xyz
expect_fault corrupt_into_generate "corrupt_phi.jpk:10:" 10 generate --from corrupt_phi.jpk -o keep.jpk
expect_fault corrupt_into_compress "corrupt_phi.jpk:10:" 10 compress corrupt_phi.jpk --phi 0.7 -o keep.jpk

echo "== 3: zero is not 'not given'"
expect_fault generate_pressure_0 "--pressure" 10 generate --n 50 --pressure 0 -o keep.jpk
expect_fault generate_pressure_negative "--pressure" 10 generate --n 50 --pressure -5 -o keep.jpk
expect_fault generate_sigma_zz_0 "--sigma-zz" 10 generate --n 50 --sigma-zz 0 -o keep.jpk
expect_fault generate_phi_0 "--phi" 10 generate --n 50 --phi 0 -o keep.jpk
expect_fault compress_pressure_0 "--pressure" 10 compress low.jpk --pressure 0 -o keep.jpk
expect_fault compress_sigma_zz_0 "--sigma-zz" 10 compress low.jpk --sigma-zz 0 -o keep.jpk
expect_fault compress_phi_0 "--phi" 10 compress low.jpk --phi 0 -o keep.jpk
expect_fault dem_servo_pressure_0 "--servo-pressure" 10 dem "$GLASS" --servo-pressure 0 --servo-rate 1 -o keep.jpk

echo "== 4: a failed run never replaces an existing output"
expect_fault compress_impossible_pressure "keep.failed.jpk (keep.jpk not touched)" 20 compress low.jpk --pressure 1e30 -o keep.jpk
expect_file compress_impossible_pressure keep.failed.jpk
expect_fault generate_impossible_pressure "keep.failed.jpk (keep.jpk not touched)" 30 generate --n 60 --pressure 1e30 -o keep.jpk
expect_file generate_impossible_pressure keep.failed.jpk

echo "== 5: output paths checked before the computation"
expect_fault generate_missing_dir "missing/out.jpk" 5 "${LONG[@]}" -o missing/out.jpk
expect_fault generate_unknown_extension "out.pdb" 5 "${LONG[@]}" -o out.pdb
expect_fault generate_output_is_dir "notadir_parent" 5 "${LONG[@]}" -o notadir_parent
expect_fault generate_checkpoint_dir "--checkpoint" 5 "${LONG[@]}" --checkpoint missing/ck.jpk -o out.jpk
expect_fault generate_parent_is_file "afile" 5 "${LONG[@]}" -o afile/out.jpk
expect_fault compress_missing_dir "missing/out.jpk" 3 compress "$GLASS" --phi-c -o missing/out.jpk
expect_fault dem_dump_missing_dir "--dump" 5 dem "$GLASS" --steps 1000000 --dump missing/run.dump -o out.jpk
expect_fault dem_output_missing_dir "missing/out.jpk" 5 dem "$GLASS" --steps 1000000 -o missing/out.jpk
expect_fault dem_protocol_under_file "afile" 5 dem --protocol paper --n 2000 --stress 1e5 -o afile/run
expect_fault sweep_under_file "afile" 5 sweep --n 2000 -o afile/run
expect_fault analyze_under_file "afile" 5 analyze "$GLASS" -o afile/analysis
expect_fault convert_missing_dir "missing/out.xyz" 5 convert "$GLASS" -o missing/out.xyz
expect_fault import_missing_dir "missing/out.jpk" 5 import-lammps low.dump -o missing/out.jpk
for f in out.jpk missing notadir_parent/out.jpk; do [ ! -e "$f" ] || fail "a refused command created $f"; done

echo "== 6: one clear line instead of an internal error"
# Memory: 1e6 spheres need ~0.5 GB (and pass the up-front estimate of 1 GB on any machine with
# more than 1.25 GB); with 200 MB of address space the allocation fails.
(ulimit -v 200000 && exec "$JAMPACK" -q generate --n 1000000 --phi 0.3 -o keep.jpk) > oom.stdout 2> oom.stderr
rc=$?
if [ "$rc" -eq 1 ] && [ "$(wc -l < oom.stderr)" -eq 1 ] && grep -q '^jampack: error: out of memory' oom.stderr; then
  echo "ok   out_of_memory: $(cat oom.stderr)"
else
  fail "out_of_memory: exit $rc, stderr: $(head -c 300 oom.stderr)"
fi
[ "$(md5sum keep.jpk keep.xyz)" = "$KEEP_SUM" ] || fail "out_of_memory: an existing output was modified"
# A file where convert --to vtk wants to create a directory: std::filesystem throws.
mkdir -p sweepdir vt && cp "$GLASS" sweepdir/jammed.jpk && touch vt/jammed
expect_fault filesystem_error "vt/jammed" 10 convert sweepdir --to vtk -o vt

finish
