#!/usr/bin/env bash
# CI's SLAM regression check: `firebot slam --deterministic` (default
# SURF-BRIEF) on the first 150 pairs of the simulated garage-hot drive,
# evaluated against its ground truth and compared with
# reports/baselines/slam-garage-hot-150.json (ATE, RPE, tracked frames, maps,
# keyframes, map points; tolerances in slam/slam_baseline.h). Timing is shown,
# never compared.
# Usage: slam_baseline_test.sh path/to/firebot SOURCE_DIR
# To refresh the baseline on purpose: run with UPDATE=1.
set -euo pipefail
firebot=$1
source_dir=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

"$firebot" simulate --preset garage-hot --frames 150 --out "$work/garage-hot-150" --quiet
args=(slam --dataset "$work/garage-hot-150" --out "$work/slam" --deterministic --quiet
      --baseline "$source_dir/reports/baselines/slam-garage-hot-150.json")
if [[ ${UPDATE:-0} == 1 ]]; then
  "$firebot" "${args[@]}" --update-baseline
  exit 0
fi
"$firebot" "${args[@]}"
echo "slam baseline: no regression"
