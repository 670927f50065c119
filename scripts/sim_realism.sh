#!/usr/bin/env bash
# Realism check of the simulator against the thesis's real fire data: mean
# keypoints per left frame of OpenCV SIFT, ORB, FAST and GFTT at the thesis
# settings (sec. 4.4.1) on AGC'd, masked, rectified 8-bit frames of
# garage-cold/-warm/-hot, next to tables 10/11/12 (TSC 1/2/3).
#   FRAMES=300 STRIDE=5 scripts/sim_realism.sh   (defaults)
# Needs a built tree (scripts/setup.sh). Sequences are cached in data/realism/.
set -euo pipefail
cd "$(dirname "$0")/.."
firebot=${FIREBOT:-build/release/firebot}
frames=${FRAMES:-300}
stride=${STRIDE:-5}
mkdir -p data/realism out
for heat in cold warm hot; do
  seq=data/realism/garage-$heat-$frames
  if [[ ! -d $seq/mav0 ]]; then "$firebot" simulate --preset garage-$heat --frames "$frames" --out "$seq" --quiet; fi
done
"$firebot" keypoints --quiet --stride "$stride" --json out/sim_realism.json \
  --dataset data/realism/garage-cold-$frames --dataset data/realism/garage-warm-$frames \
  --dataset data/realism/garage-hot-$frames
echo
echo "thesis (tables 10/11/12, mean keypoints per left frame): SIFT 580/521/479, ORB 1795/1700/1682, FAST 1789/923/844, GFTT 1484/1433/1492"
