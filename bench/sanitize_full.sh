#!/usr/bin/env bash
# The whole unit label under AddressSanitizer + UndefinedBehaviorSanitizer: the clang sanitizer
# build of scripts/sanitize.sh (in BUILD, default build-asan-full) with every target, then
# `ctest -L unit` there. CI runs only scripts/sanitize.sh's subset; this is the full run for
# docs/validation.md (expect well over half an hour on 2 cores: the -O0 instrumented tests are
# 5-40x slower than the Release ones).
# Usage: bench/sanitize_full.sh [BUILD dir]
set -euo pipefail
cd "$(dirname "$0")/.."
B=${1:-build-asan-full}
CXX=clang++ cmake -S . -B "$B" -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_FLAGS_DEBUG="-O0 -g1" -DJAMPACK_SANITIZE=ON \
  -DJAMPACK_BUILD_BENCH=OFF > /dev/null
start=$SECONDS
cmake --build "$B" -j "${JOBS:-$(nproc)}" >&2
echo "sanitize_full: build $((SECONDS - start)) s"
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
start=$SECONDS
(cd "$B" && ctest -L unit -j "${JOBS:-$(nproc)}" --timeout 3600 --output-on-failure)
echo "sanitize_full: unit label $((SECONDS - start)) s"
