#!/usr/bin/env bash
# The main job on the built-in default data: the simulated garage with the
# hot preset (TSC 3-like), first 200 pairs, simulated once into data/; then
# the thermal preprocessing (AGC, hot mask, frozen frames) over it.
# FRAMES=0 simulates the whole drive (about 2000 pairs, several minutes).
set -euo pipefail
cd "$(dirname "$0")/.."

scripts/setup.sh
firebot=build/release/firebot
frames=${FRAMES:-200}
data=data/garage-hot-$frames
out=out/agc-garage-hot-$frames

if [[ ! -d "$data/mav0" ]]; then "$firebot" simulate --preset garage-hot --frames "$frames" --out "$data"; fi
"$firebot" agc --dataset "$data" --out "$out"
echo "run: previews in $out/cam0/preview, hot-mask overlays in $out/cam0/overlay, numbers in $out/agc.json"
