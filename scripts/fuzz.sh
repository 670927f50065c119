#!/usr/bin/env bash
# Fuzzes one target of tests/fuzz for SECONDS (developers; CI replays the
# corpus in the normal build instead, see tests/fuzz/CMakeLists.txt).
#
#   apt-get install -y clang-14 libfuzzer-14-dev   # once; not in setup.sh
#   scripts/fuzz.sh --build                        # build/fuzz, all targets
#   scripts/fuzz.sh TARGET SECONDS [libFuzzer flags...]
#   scripts/fuzz.sh --list
#
# New inputs go to build/fuzz/corpus/TARGET (the checked-in seeds in
# tests/fuzz/corpus/TARGET are read, never written); a crash, leak, timeout
# or out-of-memory leaves build/fuzz/findings/TARGET/<kind>-<sha1>. Reproduce
# with build/fuzz/tests/fuzz/fuzz_TARGET FILE, then fix the reader and copy
# the file into tests/fuzz/corpus/TARGET/regress-<what> so the replay keeps it.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${FIREBOT_FUZZ_BUILD:-$root/build/fuzz}
targets=$(ls "$root/tests/fuzz" | sed -n 's/^fuzz_\(.*\)\.cpp$/\1/p')

if [[ ${1:-} == --list ]]; then echo "$targets"; exit 0; fi
if [[ ${1:-} == --build ]]; then
  cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DFIREBOT_FUZZ=ON \
    -DCMAKE_CXX_COMPILER=clang++-14 >/dev/null
  # shellcheck disable=SC2046
  cmake --build "$build" -j"$(nproc)" --target $(for t in $targets; do echo "fuzz_$t"; done)
  exit 0
fi
if [[ $# -lt 2 ]]; then
  echo "usage: scripts/fuzz.sh TARGET SECONDS [libFuzzer flags...] | --build | --list" >&2
  exit 64
fi
target=$1 seconds=$2
shift 2
binary=$build/tests/fuzz/fuzz_$target
if [[ ! -x $binary ]]; then
  echo "error: $binary not built (scripts/fuzz.sh --build)" >&2
  exit 1
fi
corpus=$build/corpus/$target findings=$build/findings/$target
mkdir -p "$corpus" "$findings"
args=(-max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -max_len=65536 -print_final_stats=1
      -artifact_prefix="$findings/")
dict=$root/tests/fuzz/dict/$target.dict
[[ -f $dict ]] && args+=(-dict="$dict")
exec "$binary" "${args[@]}" "$@" "$corpus" "$root/tests/fuzz/corpus/$target"
