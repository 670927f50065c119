#!/usr/bin/env bash
# The main job on the built-in default data: the simulated garage with the
# hot preset (TSC 3-like), first 200 pairs with ground-truth depth on every
# 5th, simulated once into data/; then the thermal preprocessing (AGC, hot
# mask, frozen frames), the thesis feature benchmark (all pipelines of
# configs/thesis.json), the stereo SLAM with the default pipeline
# (SURF-BRIEF, configs/slam/default.json) and its evaluation against the
# ground truth (trajectory and map accuracy), and the report of both.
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

# --reuse: simulated once, again only when the simulator's options changed.
mkdir -p data
echo '{"depth_every": 5}' >data/sim-depth5.json
"$firebot" simulate --preset garage-hot --frames "$frames" --config data/sim-depth5.json --out "$data" --reuse
"$firebot" agc --dataset "$data" --out "$out/agc"
"$firebot" bench --dataset "$data" --jobs "$jobs" --out "$out/bench.json"
# `firebot slam` evaluates its trajectory itself when the dataset has ground
# truth (eval.json, eval.svg); eval-map measures the map against the scene.
"$firebot" slam --dataset "$data" --out "$out/slam"
"$firebot" eval-map "$out/slam/map.ply" --trajectory "$out/slam/trajectory.tum" --gt "$data"
"$firebot" report "$out/bench.json" "$out/slam" --out "$out/report"
echo "run: AGC previews in $out/agc/cam0/preview, benchmark in $out/bench.json, SLAM in $out/slam" \
  "(trajectory.tum, map.ply, slam.json, eval.json), report in $out/report/report.html"
