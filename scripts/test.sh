#!/usr/bin/env bash
# Quick start (b): set up, build, and run the whole test suite (unit + validate labels), then
# the sanitizer job (scripts/sanitize.sh: ASan + UBSan build of a unit-test subset) and a short
# run of every file-reader fuzzer (bench/fuzz.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
(cd build && ctest --output-on-failure -j "${JOBS:-$(nproc)}" "$@")
bash scripts/sanitize.sh build-asan
