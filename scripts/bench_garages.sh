#!/usr/bin/env bash
# The thesis's three-dataset comparison on our data: simulates garage-cold,
# -warm and -hot (like TSC 1-3; ground-truth depth on every 5th pair), runs
# the full thesis config on each and writes one report with the change plots
# (figs. 5.16-5.17), coldest first.
#   FRAMES=200 STRIDE=1 JOBS=1 scripts/bench_garages.sh   (defaults)
# Needs a built tree (scripts/setup.sh). Sequences are cached in data/garages/.
set -euo pipefail
cd "$(dirname "$0")/.."
firebot=${FIREBOT:-build/release/firebot}
frames=${FRAMES:-200}
stride=${STRIDE:-1}
jobs=${JOBS:-1}
out=out/garages-$frames
mkdir -p data/garages "$out"
echo '{"depth_every": 5}' >data/garages/sim-depth5.json
runs=()
for heat in cold warm hot; do
  seq=data/garages/garage-$heat-$frames
  "$firebot" simulate --preset garage-$heat --frames "$frames" --config data/garages/sim-depth5.json --out "$seq" --quiet --reuse
  "$firebot" bench --dataset "$seq" --stride "$stride" --jobs "$jobs" --out "$out/bench-$heat.json"
  runs+=("$out/bench-$heat.json")
done
"$firebot" report "${runs[@]}" --out "$out/report"
