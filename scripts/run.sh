#!/usr/bin/env bash
# The main job on the built-in default data: the simulated garage with the
# hot preset (TSC 3-like), first 200 pairs with ground-truth depth on every
# 5th, simulated once into data/; then the thermal preprocessing (AGC, hot
# mask, frozen frames) and the thesis feature benchmark (all pipelines of
# configs/thesis.json) over it, and the report.
#   FRAMES=0 simulates the whole drive (2325 pairs, under a minute; the
#   benchmark over it takes far longer).
#   JOBS=2 runs pipelines in parallel (faster; timings then under load).
set -euo pipefail
cd "$(dirname "$0")/.."

scripts/setup.sh
firebot=build/release/firebot
frames=${FRAMES:-200}
jobs=${JOBS:-1}
data=data/garage-hot-$frames
out=out/garage-hot-$frames

if [[ ! -d "$data/mav0" ]]; then
  mkdir -p data
  echo '{"depth_every": 5}' >data/sim-depth5.json
  "$firebot" simulate --preset garage-hot --frames "$frames" --config data/sim-depth5.json --out "$data"
fi
"$firebot" agc --dataset "$data" --out "$out/agc"
"$firebot" bench --dataset "$data" --jobs "$jobs" --out "$out/bench.json"
"$firebot" report "$out/bench.json" --out "$out/report"
echo "run: AGC previews in $out/agc/cam0/preview, benchmark in $out/bench.json, report in $out/report/report.html"
