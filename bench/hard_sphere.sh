#!/usr/bin/env bash
# Hard-sphere (Lubachevsky-Stillinger) benchmarks for docs/benchmarks.md.
# Usage: bench/hard_sphere.sh [quick|full] > results.md   (needs a built ./build/jampack)
# Reports wall time, CPU (user) time, events per CPU-second and peak RSS (GNU time).
set -euo pipefail
cd "$(dirname "$0")/.."
MODE=${1:-quick}
J=${JAMPACK:-./build/jampack}
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT

run() {  # name, then jampack arguments
  local name=$1; shift
  /usr/bin/time -f "%e %U %M" -o "$OUT/time" $J -q "$@" --json > "$OUT/json"
  read -r wall user rss < "$OUT/time"
  /usr/bin/python3 - "$name" "$wall" "$user" "$rss" "$OUT/json" <<'PY'
import json, sys
name, wall, user, rss, path = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4]), sys.argv[5]
d = json.load(open(path))["hard_sphere"]
ev = d["events"]
print(f"| {name} | {d['n']} | {d['phi']:.6f} | {d['reduced_pressure']:.3g} | {ev:.3g} | {wall:.1f} | {user:.1f} | {ev/user:.3g} | {rss/1024:.0f} |")
PY
}

echo "machine: $(nproc) cores, $(lscpu | sed -n 's/^Model name: *//p'), $(date -u +%Y-%m-%d)"
echo
echo "| run | N | phi | Z | events | wall s | CPU s | events / CPU s | peak RSS MiB |"
echo "|---|---|---|---|---|---|---|---|---|"
run "prepare phi 0.60 (rate 1e-2)" generate --n 10000 --phi 0.60 --seed 1 -o "$OUT/p060.jpk"
run "equilibrium phi 0.60, rate 0, 5e6 events" generate --from "$OUT/p060.jpk" --rate 0 --max-events 5000000 --seed 2
run "jam, rate 1e-2" generate --n 10000 --jam --hard-sphere-only --rate 1e-2 --seed 1
run "jam 50:50 bidisperse 1:5, rate 1e-2" generate --n 10000 --jam --hard-sphere-only --size-dist bi:0.5:5 --seed 1
if [ "$MODE" = full ]; then
  run "jam, rate 1e-3" generate --n 10000 --jam --hard-sphere-only --rate 1e-3 --seed 1
  run "N = 1e6 to phi 0.60, rate 1e-2" generate --n 1000000 --phi 0.60 --seed 1
fi
