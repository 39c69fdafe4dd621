#!/usr/bin/env bash
# Quick start (a): set up, build, and run the main job on the default input:
# 1000 equal glass spheres (R = 0.1 mm) grown by Lubachevsky-Stillinger to jamming, then the
# soft (Hertz) packing taken to its jamming point: the verdict line says JAMMED.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
mkdir -p out
./build/jampack generate --n 1000 --jam --relax-cell shape --seed 1 -o out/packing.jpk --json "$@"
