#!/usr/bin/env bash
# The main job on the built-in default data. Until the garage simulator lands
# (issue 3) that is the tiny synthetic sequence: write it once, then run the
# thermal preprocessing (AGC, hot mask, frozen frames) over it.
set -euo pipefail
cd "$(dirname "$0")/.."

scripts/setup.sh
firebot=build/release/firebot
data=data/tiny
out=out/agc-tiny

if [[ ! -d "$data/mav0" ]]; then "$firebot" make-tiny --out "$data"; fi
"$firebot" agc --dataset "$data" --out "$out"
echo "run: previews in $out/cam0/preview, hot-mask overlays in $out/cam0/overlay, numbers in $out/agc.json"
