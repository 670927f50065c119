#!/usr/bin/env bash
# Builds and runs every test: first the Release build, then the same tests
# under AddressSanitizer + UndefinedBehaviorSanitizer (build/asan).
#   scripts/test.sh             both configurations
#   scripts/test.sh --release   Release only (quicker while developing)
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=$(nproc)

scripts/setup.sh
echo "== tests (Release) =="
ctest --test-dir build/release --output-on-failure -j"$jobs"

if [[ "${1:-}" == "--release" ]]; then exit 0; fi

echo "== tests (AddressSanitizer + UndefinedBehaviorSanitizer) =="
# -O1, the level the sanitizers' documentation recommends, halves the
# instrumented build against Release's -O3 (test_calibration.cpp 24.8 -> 11.9 s)
# while the tests still run at a usable speed.
cmake -S . -B build/asan -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_FLAGS_RELEASE="-O1 -DNDEBUG" \
  -DFIREBOT_SANITIZE=ON -DFIREBOT_WERROR=ON >/dev/null
cmake --build build/asan -j"$jobs"
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  ctest --test-dir build/asan --output-on-failure -j"$jobs"
