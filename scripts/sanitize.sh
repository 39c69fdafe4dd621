#!/usr/bin/env bash
# AddressSanitizer + UndefinedBehaviorSanitizer job (run by scripts/test.sh, hence by CI): a clang
# Debug build (-O0 -g1, every target instrumented, any finding fatal, -Werror for the project's
# own code) in build-asan of the library and a subset of the unit tests that touches every module
# (core, io, contact, analysis, hard, soft (frictional included), stiffness, dem), then those tests. Slow tests are
# filtered out to keep CI within its budget (measured: ~4.5 min on the 2-core machine with the
# Ninja build and the fuzz runs; the executables run two at a time); bench/sanitize_full.sh runs the whole unit label the same way.
# Usage: scripts/sanitize.sh [build dir, default build-asan]
set -euo pipefail
cd "$(dirname "$0")/.."
B=${1:-build-asan}
JOBS=${JOBS:-$(nproc)}
# test executable -> gtest filter ("*" = all its tests)
declare -A TESTS=(
  [test_core]="-CellList.MatchesBruteForceManyCells:CellList.TriclinicFindsEveryPairWithItsShortestImage" [test_io]="*" [test_contact]="*" [test_contacts]="*"
  [test_hard_sphere]="HardSphere.BudgetsAndReporter:HardSphere.Options*:HardSphere.Rejects*:RandomGas.NoOverlapsExactPhi:RandomGas.RejectsBadInput"
  [test_energy]="-*ForcesAreMinusGradientOfEnergy*" [test_force_field]="*"
  [test_minimizer]="-*ThreadedMethods*:*BarostatStateMinimisesTheEnthalpy:*RoundoffFloorIsReportedHonestly"
  [test_stiffness]="-Moduli.RelaxedBelowAffineOnEveryPacking:Stiffness.CholmodMatchesDenseSolve:Moduli.LinearResponseMatchesBruteForce"
  [test_dem]="Dem.BadInput:Dem.HeadOnHertzCollision:Dem.ObliqueImpactSlidingAndSticking:Dem.TsujiDampingGivesTheRestitution:Dem.CheckpointSnapshotResumesBitForBit"
  [test_minimization_cache]="*KeyCovers*:*SummaryJsonIsExact"
  [test_modes]="*" [test_jamming_verdict]="-*LubachevskyStillinger*:*JammingPointPacking"
  [test_triclinic]="TriclinicForceField.Rejects*:CellRelax.Shape*"
  [test_frictional]="Frictional.TwoSpheresLoadSlideReverseHysteresis:Frictional.FrictionlessLimitEqualsTheSoftStage:Frictional.BadInputThrowsClearly"
)
# Ninja when there is one (scripts/setup.sh installs it) and the build directory is new: the make
# generator builds several --target goals one after another, so single-file test executables
# would compile on one core.
GEN=()
[ ! -f "$B/CMakeCache.txt" ] && command -v ninja > /dev/null && GEN=(-G Ninja)
CXX=clang++ cmake -S . -B "$B" "${GEN[@]}" -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_FLAGS_DEBUG="-O0 -g1" -DJAMPACK_SANITIZE=ON \
  -DJAMPACK_BUILD_BENCH=OFF > /dev/null
cmake --build "$B" -j "$JOBS" --target "${!TESTS[@]}" >&2
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
# Two (JOBS) executables at a time, the slowest first; the results are printed in name order.
run_one() {
  local t=$1 start=$SECONDS rc=0
  "$B/tests/$t" --gtest_filter="${TESTS[$t]}" > "$B/$t.log" 2>&1 || rc=$?
  echo "$rc $((SECONDS - start))" > "$B/$t.rc"
}
order=(test_frictional test_modes test_dem test_triclinic)
for t in $(printf '%s\n' "${!TESTS[@]}" | sort); do
  [[ " ${order[*]} " == *" $t "* ]] || order+=("$t")
done
running=0
for t in "${order[@]}"; do
  rm -f "$B/$t.rc"
  if [ $running -ge "$JOBS" ]; then wait -n || true; running=$((running - 1)); fi
  run_one "$t" &
  running=$((running + 1))
done
wait
failed=0
for t in $(printf '%s\n' "${!TESTS[@]}" | sort); do
  read -r rc secs < "$B/$t.rc" || { rc=1; secs=?; }
  if [ "$rc" -eq 0 ]; then
    echo "sanitize: $t passed ($(grep -o '[0-9]* tests\? from [0-9]* test suites\? ran' "$B/$t.log" | head -1), $secs s)"
  else
    echo "sanitize: $t FAILED (exit $rc; log: $B/$t.log)"
    tail -n 30 "$B/$t.log"
    failed=$((failed + 1))
  fi
done
[ $failed -eq 0 ] && echo "sanitize: all ${#TESTS[@]} test executables passed under ASan + UBSan" || {
  echo "sanitize: $failed test executable(s) failed"; exit 1; }
# A short run of every file-reader fuzzer from the same build (bench/fuzz.sh for longer runs).
bash bench/fuzz.sh "${FUZZ_SECONDS:-3}" "$B"
