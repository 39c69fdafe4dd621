#!/usr/bin/env bash
# The main job's cost: `jampack generate --n N --jam $JAM_ARGS --seed S` (hard-sphere stage,
# then the jamming point of the soft Hertz packing), wall and CPU seconds and peak memory per
# run, with the time of each stage from the JSON summary and the verdict. JAM_ARGS defaults to
# the README's main job, "--relax-cell shape"; JAM_ARGS="" gives the fixed-cell jamming point.
# Usage: bench/jam.sh [N [SEEDS...]] > results.md   (default N = 1000, seeds 1 2 3 4; needs ./build/jampack)
set -euo pipefail
J=${JAMPACK:-./build/jampack}
JAM_ARGS=${JAM_ARGS---relax-cell shape}
N=${1:-1000}
shift || true

[ $# -gt 0 ] && SEEDS=("$@") || SEEDS=(1 2 3 4)
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT
echo "machine: $(nproc) cores, $(lscpu | sed -n 's/^Model name: *//p'), $(date -u +%Y-%m-%d), one thread; generate --jam $JAM_ARGS"
echo
echo "| N | seed | wall s | CPU s | hard-sphere s | jamming point s | minimisations | peak RSS MiB | verdict |"
echo "|---|---|---|---|---|---|---|---|---|"
for s in "${SEEDS[@]}"; do
  /usr/bin/time -f "%e %U %M" -o "$OUT/time" "$J" -q generate --n "$N" --jam $JAM_ARGS --seed "$s" -o "$OUT/j.jpk" --json > "$OUT/j.json"
  read -r wall user rss < "$OUT/time"
  /usr/bin/python3 - "$N" "$s" "$wall" "$user" "$rss" "$OUT/j.json" <<'PY'
import json, sys
n, s, wall, user, rss, path = sys.argv[1], sys.argv[2], float(sys.argv[3]), float(sys.argv[4]), int(sys.argv[5]), sys.argv[6]
d = json.load(open(path))
print(f"| {n} | {s} | {wall:.1f} | {user:.1f} | {d['hard_sphere']['wall_seconds']:.1f} | {d['soft']['wall_seconds']:.1f} | "
      f"{d['jamming_point']['minimizations']} | {rss/1024:.0f} | {d['verdict'].split(':')[0]} (excess {d['final_state']['isostatic_excess']}) |")
PY
done
