#!/usr/bin/env bash
# Builds and runs the tests, each where it tells most for its time (what CI
# runs): the tests labelled "long" (the SLAM and bench baselines, the
# loop-closing drives, the CLI's, calibration's and fault-injection scripts,
# the layer check) in the Release build, which then builds only what they
# need; every other test (the unit tests, the short end-to-end tests: bad
# inputs, import, CNN; the fuzz corpora) under AddressSanitizer +
# UndefinedBehaviorSanitizer in build/asan. The long tests spend minutes under
# the sanitizers in code the unit tests and short end-to-end tests also run
# there. Each phase prints its time, so a CI log shows where the time goes.
#   scripts/test.sh             the above (what CI runs)
#   scripts/test.sh --release   every test, in Release only (quick while developing)
#   scripts/test.sh --full      every test in Release, then every test under the sanitizers
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=$(nproc)
mode=${1:-}
case "$mode" in
  "" | --release | --full) ;;
  *) echo "test.sh: unknown option '$mode' (valid: --release, --full)" >&2; exit 1 ;;
esac

phase_start=$SECONDS
phase() {  # phase NAME: prints the time of the phase that just ended
  echo "== $1: $((SECONDS - phase_start)) s =="
  phase_start=$SECONDS
}

release_tests=(-L '^long$')
if [[ -z "$mode" ]]; then
  # firebot_micro: the benchmarks are not run here, but must keep compiling.
  scripts/setup.sh --target long_tests firebot_micro
else
  scripts/setup.sh
  release_tests=()
fi
# Slurm and munge for the sweep tests' throw-away cluster (nothing is started here).
bash tests/slurm/local_slurm.sh install
# Debian's chromium for the operator view's browser tests (tests/web/).
bash tests/web/install_browser.sh
phase "set-up and Release build"
echo "== tests (Release) =="
ctest --test-dir build/release --output-on-failure -j"$jobs" "${release_tests[@]}"
phase "tests (Release)"

if [[ "$mode" == "--release" ]]; then exit 0; fi

echo "== tests (AddressSanitizer + UndefinedBehaviorSanitizer) =="
# -O1, the level the sanitizers' documentation recommends, halves the
# instrumented build against Release's -O3 (test_calibration.cpp 24.8 -> 11.9 s)
# while the tests still run at a usable speed.
export CMAKE_GENERATOR=${CMAKE_GENERATOR:-Ninja}  # for a new tree, as scripts/setup.sh
cmake -S . -B build/asan -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_FLAGS_RELEASE="-O1 -DNDEBUG" \
  -DFIREBOT_SANITIZE=ON -DFIREBOT_WERROR=ON -DFIREBOT_UNITY=ON >/dev/null
cmake --build build/asan -j"$jobs"
phase "sanitizer build"
sanitizer_tests=(-LE '^long$')
if [[ "$mode" == "--full" ]]; then sanitizer_tests=(); fi
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  ctest --test-dir build/asan --output-on-failure -j"$jobs" "${sanitizer_tests[@]}"
phase "tests (sanitizers)"
