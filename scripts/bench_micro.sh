#!/usr/bin/env bash
# Builds and runs the Google Benchmark micro-benchmarks (bench/micro/),
# single-threaded. Extra arguments go to the benchmark binary, e.g.
#   scripts/bench_micro.sh --benchmark_filter=Surf
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
if [[ ! -x build/release/bench/micro/firebot_micro ]]; then
  echo "bench_micro: no micro-benchmarks yet (bench/micro/bench_*.cpp)"; exit 0
fi
build/release/bench/micro/firebot_micro --benchmark_counters_tabular=true "$@"
