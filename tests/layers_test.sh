#!/usr/bin/env bash
# The build enforces the layers (CMakeLists.txt, "layers"): a file of a lower
# layer that includes a header of a higher one does not compile, and one
# that includes its own layer's or a lower layer's header does. Each check
# preprocesses a one-line file with the exact flags the build uses for a real
# source file of the lower layer (from compile_commands.json): the include
# path decides, so preprocessing fails exactly where compiling would.
# Usage: layers_test.sh BUILD_DIR
set -euo pipefail
build=$1
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
failures=0

# The compile command of a source file of `layer` (first match), with its
# source and output replaced by `$work/<layer>/probe.cpp`.
command_for() {
  python3 - "$build/compile_commands.json" "$1" "$work" <<'PY'
import json, shlex, sys
entries, layer, work = json.load(open(sys.argv[1])), sys.argv[2], sys.argv[3]
# A unity build (FIREBOT_UNITY) lists its batches, CMakeFiles/firebot_<layer>.dir/Unity/unity_N_cxx.cxx.
# The plugins' folders (features/plugins/...) are the library firebot_plugins.
target = "plugins" if layer.startswith("features/plugins") else layer
def of_layer(f):
    return (f.endswith(".cpp") and f.rsplit("/", 1)[0].endswith("/" + layer)) or f"/firebot_{target}.dir/Unity/" in f
for e in entries:
    if of_layer(e["file"]):
        args = shlex.split(e["command"])
        out = [a for a in args if a not in (e["file"],)]
        if "-o" in out:
            i = out.index("-o"); del out[i:i + 2]
        # Preprocessing is enough: an include either resolves or is "No such file".
        print(shlex.join(out + ["-E", "-o", "/dev/null", f"{work}/{layer}/probe.cpp"]))
        break
PY
}

# check LAYER HEADER yes|no: does `#include "HEADER"` compile in LAYER?
check() {
  local layer=$1 header=$2 expected=$3
  mkdir -p "$work/$layer"
  echo "#include \"$header\"" >"$work/$layer/probe.cpp"
  local cmd
  cmd=$(command_for "$layer")
  if [[ -z $cmd ]]; then
    echo "FAIL: no source file of layer $layer in $build/compile_commands.json"
    failures=$((failures + 1))
    return
  fi
  if (cd "$build" && eval "$cmd") >"$work/out.txt" 2>&1; then
    got=yes
  elif grep -q "No such file or directory" "$work/out.txt"; then
    got=no
  else
    echo "FAIL: $layer including $header failed for another reason:"
    cat "$work/out.txt"
    failures=$((failures + 1))
    return
  fi
  if [[ $got == "$expected" ]]; then
    echo "ok: $layer including $header compiles: $got"
  else
    echo "FAIL: $layer including $header compiles: $got, expected $expected"
    failures=$((failures + 1))
  fi
}

check core core/error.h yes
check core datasets/asl_dataset.h no
check core features/features.h no
check datasets core/frame.h yes
check datasets features/features.h no
check datasets bench/metrics.h no
check features datasets/asl_dataset.h yes
check features bench/metrics.h no
check features reports/run_file.h no
check features/plugins/extractors features/features.h yes
check features/plugins/extractors bench/metrics.h no
check bench features/pipeline.h yes
check bench reports/run_file.h no
check bench apps/commands.h no
check reports bench/metrics.h yes
check slam features/pipeline.h yes
check slam bench/metrics.h no
check slam reports/run_file.h no
check slam apps/commands.h no
check bench slam/scale_levels.h no
check places features/pipeline.h yes
check places slam/map.h no
check places bench/metrics.h no
check features places/vocabulary.h no
check slam places/vocabulary.h yes
check reports slam/scale_levels.h yes
check reports apps/commands.h no
check calib slam/imu_stream.h yes
check calib reports/run_file.h no
check slam calib/stereo_quality.h no
check reports calib/stereo_quality.h yes
check view slam/live_feed.h yes
check view reports/run_file.h yes
check view apps/commands.h no
check slam view/view_server.h no
check reports view/run_folder.h no

echo "layers: $failures failure(s)"
((failures == 0))
