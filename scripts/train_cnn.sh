#!/usr/bin/env bash
# Trains the shipped CNN descriptors (cnn/models/cnn32_d128.onnx and
# cnn32_d256.onnx, thesis sec. 4.3) from scratch on this machine:
#   1. simulates garage sequences with ground-truth depth: garage-cold and
#      garage-warm, seeds 11 and 12 for training, seed 13 for validation, and
#      garage-hot seed 13 as the heat level the model never sees;
#   2. exports matching stereo patch pairs (`firebot cnn-patches`);
#   3. trains both descriptor sizes with cnn/train.py (Debian's python3-torch),
#      writing the ONNX model, <model>.json (AUC, ROC, history) and
#      <model>.check.json (torch's descriptors of a few patches, for the tests).
#
#   bash scripts/train_cnn.sh                   # the shipped configuration
#   FRAMES=40 EPOCHS=2 bash scripts/train_cnn.sh   # smaller and faster
#
# Environment (defaults = the shipped models):
#   FIREBOT      the executable (build/release/firebot)
#   WORK         simulated data and patches (data/cnn-train; patch folders are reused)
#   FRAMES FPS DEPTH_EVERY   pairs per sequence, camera rate, depth every N-th pair (100, 5, 2)
#   EPOCHS LOSS WIDTHS       3, triplet (or contrastive), 8,16,32 (16,32,64: 2.5x slower per patch,
#                            see cnn/models/README.md)
#   SIZES THREADS PARALLEL   descriptor sizes ("128 256"), torch threads per model (1),
#                            1 = train the sizes at once (logs in $WORK/train_d<size>.log)
#   OUT NICE STAGE           model folder (cnn/models), niceness (10), data | train | all
set -euo pipefail
cd "$(dirname "$0")/.."

FIREBOT=${FIREBOT:-build/release/firebot}
WORK=${WORK:-data/cnn-train}
FRAMES=${FRAMES:-100}
FPS=${FPS:-5}
DEPTH_EVERY=${DEPTH_EVERY:-2}
EPOCHS=${EPOCHS:-3}
THREADS=${THREADS:-1}
PARALLEL=${PARALLEL:-1}
SIZES=${SIZES:-128 256}
OUT=${OUT:-cnn/models}
LOSS=${LOSS:-triplet}
WIDTHS=${WIDTHS:-8,16,32}
NICE=${NICE:-10}
STAGE=${STAGE:-all}  # data | train | all
PY=/usr/bin/python3  # Debian's interpreter: the one that sees python3-torch

if [[ ! -x "$FIREBOT" ]]; then
  echo "train_cnn: $FIREBOT not found; build it first (bash scripts/setup.sh)" >&2
  exit 1
fi
mkdir -p "$WORK"
# A low frame rate spreads the pairs over more of the drive (more distinct
# views per simulated pair); the simulator renders every pair.
echo "{\"depth_every\": $DEPTH_EVERY, \"fps\": $FPS}" > "$WORK/sim.json"

# name preset seed
SETS=(
  "cold-11 garage-cold 11" "cold-12 garage-cold 12" "warm-11 garage-warm 11" "warm-12 garage-warm 12"
  "cold-13 garage-cold 13" "warm-13 garage-warm 13" "hot-13 garage-hot 13"
)
for set in "${SETS[@]}"; do
  [[ "$STAGE" == train ]] && break
  read -r name preset seed <<<"$set"
  if [[ ! -f "$WORK/patches/$name/meta.json" ]]; then
    echo "train_cnn: simulating $preset seed $seed ($FRAMES pairs) and exporting patches"
    nice -n "$NICE" "$FIREBOT" simulate --preset "$preset" --frames "$FRAMES" --seed "$seed" --config "$WORK/sim.json" \
      --out "$WORK/sim/$name" >/dev/null
    nice -n "$NICE" "$FIREBOT" cnn-patches --dataset "$WORK/sim/$name" --out "$WORK/patches/$name" --extractors surf,orb \
      --max-per-pair 150 --seed "$seed" --quiet
    rm -rf "$WORK/sim/$name"  # the patches are all training needs
  fi
done

[[ "$STAGE" == data ]] && exit 0
P="$WORK/patches"
pids=()
for size in $SIZES; do
  train=(nice -n "$NICE" "$PY" cnn/train.py --train "$P/cold-11" "$P/cold-12" "$P/warm-11" "$P/warm-12"
    --val "$P/cold-13" "$P/warm-13" --unseen "$P/hot-13" --descriptor-size "$size" --loss "$LOSS"
    --widths "$WIDTHS" --epochs "$EPOCHS" --threads "$THREADS" --seed 1 --out "$OUT/cnn32_d$size.onnx")
  if [[ "$PARALLEL" == 1 ]]; then
    "${train[@]}" >"$WORK/train_d$size.log" 2>&1 &
    pids+=($!)
  else
    "${train[@]}"
  fi
done
status=0
for pid in "${pids[@]}"; do wait "$pid" || status=1; done
if ((${#pids[@]} > 0)); then tail -n 4 "$WORK"/train_d*.log; fi
exit $status
