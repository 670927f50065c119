#!/usr/bin/env bash
# CI's benchmark regression check: the full thesis config on the tiny
# simulated sequence (every 2nd pair, ground-truth depth on every 4th) against
# reports/baselines/tiny-thesis.json. Quality metrics may not drop beyond the
# default tolerances; speed only as the ratio to ORB of the same run, and not
# at all under sanitizers (instrumentation slows our code, not OpenCV's).
# Usage: bench_baseline_test.sh path/to/firebot SOURCE_DIR [sanitized: 0|1]
# To refresh the baseline on purpose: run with UPDATE=1.
set -euo pipefail
firebot=$1
source_dir=$2
sanitized=${3:-0}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

echo '{"depth_every": 4}' >"$work/sim.json"
"$firebot" simulate --preset tiny --config "$work/sim.json" --out "$work/tiny" --quiet
args=(bench --dataset "$work/tiny" --config "$source_dir/configs/thesis.json" --stride 2 --quiet
      --out "$work/run.json" --baseline "$source_dir/reports/baselines/tiny-thesis.json")
if [[ ${UPDATE:-0} == 1 ]]; then
  "$firebot" "${args[@]}" --update-baseline
  exit 0
fi
if [[ $sanitized == 1 ]]; then args+=(--speed-tolerance 1e9); fi
"$firebot" "${args[@]}"
echo "bench baseline: no regression"
