#!/usr/bin/env bash
# libFuzzer runs of every file reader (tests/fuzz/fuzz_reader.cpp): .jpk, extended XYZ, LAMMPS
# data, LAMMPS dump, LAMMPS pair/local, x y z r tables, radii files. The targets come from the
# clang ASan + UBSan build of scripts/sanitize.sh (configured here if BUILD has none), are seeded
# from tests/fuzz/corpus/<reader> (copied into BUILD/fuzz/corpus-<reader>, which keeps growing
# between runs) and run SECONDS each. A crash, a leak, undefined behaviour or an exception other
# than jampack::Error fails that reader (the input is left in BUILD/fuzz as crash-* / leak-*).
# Prints one line per reader with its executions.
# Usage: bench/fuzz.sh [SECONDS per reader, default 60] [BUILD dir, default build-asan]
#   RUNS=N also stops each reader after N executions (libFuzzer -runs); READERS="jpk dump" picks
#   readers (default all).
# (scripts/sanitize.sh, hence CI, runs it for a few seconds per reader.)
set -euo pipefail
cd "$(dirname "$0")/.."
SECS=${1:-60}
B=${2:-build-asan}
READERS=(${READERS:-jpk xyz data dump pairlocal xyzr radii})
if [ ! -f "$B/CMakeCache.txt" ]; then
  GEN=()
  command -v ninja > /dev/null && GEN=(-G Ninja)  # (parallel across the --target goals, unlike make)
  CXX=clang++ cmake -S . -B "$B" "${GEN[@]}" -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_FLAGS_DEBUG="-O0 -g1" -DJAMPACK_SANITIZE=ON \
    -DJAMPACK_BUILD_BENCH=OFF > /dev/null
fi
cmake --build "$B" -j "${JOBS:-$(nproc)}" --target "${READERS[@]/#/fuzz_}" >&2
W=$(realpath "$B")/fuzz
mkdir -p "$W"
failed=0
for name in "${READERS[@]}"; do
  corpus="$W/corpus-$name"
  mkdir -p "$corpus"
  cp -n tests/fuzz/corpus/"$name"/* "$corpus"/ 2> /dev/null || true
  log="$W/fuzz_$name.log"
  if (cd "$W" && JAMPACK_FUZZ_DIR="$W" ASAN_OPTIONS=detect_leaks=1 "$(realpath "../tests/fuzz/fuzz_$name")" \
        -max_total_time="$SECS" ${RUNS:+-runs=$RUNS} -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 "corpus-$name" > "$log" 2>&1); then
    execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log")
    secs=$(sed -n 's/^Done [0-9]* runs in \([0-9]*\) second.*/\1/p' "$log" | tail -1)
    echo "fuzz: $name: $execs executions in ${secs:-$SECS} s, no finding (corpus $(ls "$corpus" | wc -l) inputs)"
  else
    echo "fuzz: $name: FINDING (log $log):"
    grep -E "ERROR|runtime error|threw|SUMMARY" "$log" | head -5 || tail -5 "$log"
    failed=$((failed + 1))
  fi
done
[ $failed -eq 0 ] && echo "fuzz: all ${#READERS[@]} readers ran without a finding" || {
  echo "fuzz: $failed reader(s) with findings"; exit 1; }
