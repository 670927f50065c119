#!/usr/bin/env bash
# The CNN's whole train -> export -> C++ load path, in seconds: simulate two
# tiny pairs with depth, export patch pairs (`firebot cnn-patches`), train one
# tiny epoch with cnn/train.py (Debian's python3-torch), then load the new
# ONNX file in C++ twice: test_cnn checks that cv::dnn reproduces torch's
# descriptors of the saved patches, and `firebot bench` runs an ORB-CNN
# pipeline with it on the tiny pair.
# Usage: cnn_train_test.sh path/to/firebot path/to/test_cnn
set -uo pipefail
firebot=$1
test_cnn=$2
here=$(cd "$(dirname "$0")/.." && pwd)
source "$(dirname "$0")/cli_lib.sh"
step() {  # step NAME CMD...: exit 0, else show its stderr
  local name=$1; shift
  if "$@" >"$work/out" 2>"$work/err"; then pass "$name"; else fail "$name (exit $?): $(tail -5 "$work/err")"; fi
}
PY=/usr/bin/python3  # Debian's interpreter: the one that sees python3-torch

echo '{"frames": 2, "depth_every": 1}' >"$work/sim.json"
step "simulate two tiny pairs with depth" "$firebot" simulate --preset tiny --seed 3 --config "$work/sim.json" --out "$work/seq"
step "cnn-patches exports patch pairs" "$firebot" cnn-patches --dataset "$work/seq" --out "$work/patches" \
  --extractors orb --max-per-pair 200 --quiet
step "the exported arrays load in numpy with matching shapes" "$PY" -c "
import numpy as np, sys
d = sys.argv[1]
l, r, g, p = (np.load(f'{d}/{n}.npy') for n in ('left', 'right', 'group', 'position'))
assert l.dtype == np.uint8 and l.shape == r.shape and l.shape[1:] == (32, 32), l.shape
assert len(g) == len(p) == len(l) > 50 and p.shape[1] == 2 and set(g) <= {0, 1}
" "$work/patches"
echo '{"frames": 1, "depth_every": 0}' >"$work/nodepth.json"
step "simulate a pair without depth" "$firebot" simulate --preset tiny --config "$work/nodepth.json" --out "$work/nodepth"
"$firebot" cnn-patches --dataset "$work/nodepth" --out "$work/none" --quiet >"$work/out" 2>"$work/err"
rc=$?
if [[ $rc -ne 0 ]] && grep -q "no ground-truth depth" "$work/err"; then pass "cnn-patches: a sequence without depth is a clear error"
else fail "cnn-patches: a sequence without depth is a clear error (exit $rc: $(cat "$work/err"))"; fi

step "train one tiny epoch and export ONNX" "$PY" "$here/cnn/train.py" --train "$work/patches" --val "$work/patches" \
  --max-pairs 256 --epochs 1 --threads 1 --descriptor-size 64 --out "$work/model/tiny.onnx"
for f in tiny.onnx tiny.json tiny.check.json; do
  [[ -s "$work/model/$f" ]] && pass "training wrote $f" || fail "training wrote $f"
done
# Validation here is the training folder and its non-matches are easy shuffles:
# the run gives AUC 0.9987-1.0 (seeds 1-5), an untrained network 0.995 or more,
# chance 0.5. So 0.95 does not test learning; it catches an evaluation or
# export that scores at chance (constant descriptors) or backwards (swapped labels).
step "the report's validation covers every exported pair, AUC far above chance" "$PY" -c "
import json, sys, numpy as np
r = json.load(open(sys.argv[1]))
v = r['validation']
pairs = len(np.load(sys.argv[2] + '/left.npy'))
assert v['matches'] == pairs and 0 < v['non_matches'] <= pairs, (v['matches'], v['non_matches'], pairs)
assert v['auc'] > 0.95, v['auc']
assert r['model']['descriptor_size'] == 64, r['model']
assert set(r['onnx_operators']) <= {'Conv', 'Relu', 'Flatten', 'Gemm', 'MatMul', 'BatchNormalization'}, r['onnx_operators']
" "$work/model/tiny.json" "$work/patches"

# C++ load 1: cv::dnn reproduces torch's numbers for the saved patches.
step "test_cnn: the plugin reproduces torch on the new model" env FIREBOT_CNN_CHECK_MODEL="$work/model/tiny.onnx" \
  FIREBOT_CNN_CHECK_SIZE=64 "$test_cnn" "cnn: the plugin reproduces torch's descriptors of the patches saved at export"
grep -q "tiny.onnx" "$work/out" && pass "test_cnn checked the new model" || fail "test_cnn checked the new model: $(tail -3 "$work/out")"

# C++ load 2: a benchmark pipeline with the new model.
cat >"$work/pipelines.json" <<EOF
{"schema": "firebot.pipelines/1", "pipelines": [
 {"name": "ORB", "extractor": {"type": "orb"}, "descriptor": {"type": "orb"}, "matcher": {"type": "bruteforce"}},
 {"name": "ORB-CNN", "extractor": {"type": "orb"},
  "descriptor": {"type": "cnn", "params": {"model": "$work/model/tiny.onnx", "descriptorSize": 64}},
  "matcher": {"type": "bruteforce"}}]}
EOF
step "firebot bench runs ORB-CNN with the new model" "$firebot" bench --dataset "$work/seq" --config "$work/pipelines.json" \
  --out "$work/run.json"
step "ORB-CNN has matches in the run file" "$PY" -c "
import json, sys
r = [x for x in json.load(open(sys.argv[1]))['results'] if x['pipeline'] == 'ORB-CNN'][0]
assert r['descriptor'] == 'cnn' and r['metrics']['matches']['mean'] > 10, r['metrics']['matches']
" "$work/run.json"
cat >"$work/bad.json" <<EOF
{"schema": "firebot.pipelines/1", "pipelines": [
 {"name": "ORB-CNN", "extractor": {"type": "orb"},
  "descriptor": {"type": "cnn", "params": {"model": "$work/model/tiny.onnx"}}, "matcher": {"type": "bruteforce"}}]}
EOF
"$firebot" bench --dataset "$work/seq" --config "$work/bad.json" --out "$work/bad_run.json" >"$work/out" 2>"$work/err"
rc=$?
if [[ $rc -ne 0 ]] && grep -q "64-d descriptors" "$work/err"; then pass "a descriptorSize mismatch is a clear error"
else fail "a descriptorSize mismatch is a clear error (exit $rc: $(cat "$work/err"))"; fi

echo "$passes passed, $failures failed"
[[ $failures -eq 0 ]]
