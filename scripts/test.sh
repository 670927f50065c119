#!/usr/bin/env bash
# Builds and runs the tests: first every test in the Release build, then
# under AddressSanitizer + UndefinedBehaviorSanitizer (build/asan) every test
# but the long whole-sequence end-to-end runs (below). Each phase prints its
# time, so a CI log shows where the time goes.
#   scripts/test.sh             both configurations (what CI runs)
#   scripts/test.sh --release   Release only (quicker while developing)
#   scripts/test.sh --full      also the long end-to-end runs under the sanitizers
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=$(nproc)
mode=${1:-}

phase_start=$SECONDS
phase() {  # phase NAME: prints the time of the phase that just ended
  echo "== $1: $((SECONDS - phase_start)) s =="
  phase_start=$SECONDS
}

scripts/setup.sh
phase "set-up and Release build"
echo "== tests (Release) =="
ctest --test-dir build/release --output-on-failure -j"$jobs"
phase "tests (Release)"

if [[ "$mode" == "--release" ]]; then exit 0; fi

echo "== tests (AddressSanitizer + UndefinedBehaviorSanitizer) =="
# -O1, the level the sanitizers' documentation recommends, halves the
# instrumented build against Release's -O3 (test_calibration.cpp 24.8 -> 11.9 s)
# while the tests still run at a usable speed.
cmake -S . -B build/asan -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_FLAGS_RELEASE="-O1 -DNDEBUG" \
  -DFIREBOT_SANITIZE=ON -DFIREBOT_WERROR=ON -DFIREBOT_UNITY=ON >/dev/null
cmake --build build/asan -j"$jobs"
phase "sanitizer build"
# The long end-to-end runs (the SLAM and bench baselines, the loop closing
# drive, the CLI's and the calibration commands' scripts) spend minutes under
# the sanitizers in the same code that the unit tests and the short end-to-end
# tests (bad inputs, faults, import, fuzz corpora) run there; they run in
# Release above, and under the sanitizers with --full.
long_runs='^(slam: garage-hot 150 pairs vs baseline|bench: thesis config on tiny vs baseline)$'
long_runs+='|^test_slam_loop_closing:slam: a drive that comes back to its start'
long_runs+='|^(cli: end to end|calib: calibration commands end to end)$'
exclude=()
if [[ "$mode" != "--full" ]]; then exclude=(-E "$long_runs"); fi
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  ctest --test-dir build/asan --output-on-failure -j"$jobs" "${exclude[@]}"
phase "tests (sanitizers)"
