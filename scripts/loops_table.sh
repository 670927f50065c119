#!/usr/bin/env bash
# Which descriptor recognises places best (issue 15, item 4): a vocabulary
# per pipeline trained on one whole drive, `firebot loops` on another, with
# the thesis's gate (eq. 46 RMS <= 20 px) and with a geometric gate (>= 30
# matches on one epipolar geometry, no RMS limit); one Markdown table.
#   scripts/loops_table.sh [TRAIN_PRESET] [TEST_PRESET] [OUT]   (default garage-warm garage-hot out/loops_table)
#   PIPELINES="SURF-BRIEF ORB" scripts/loops_table.sh          (rows of configs/thesis.json)
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh >/dev/null
firebot=build/release/firebot
train=${1:-garage-warm}
test=${2:-garage-hot}
out=${3:-out/loops_table}
pipelines=${PIPELINES:-"SURF-BRIEF ORB ORB-BRIEF SURF-FREAK SURF SIFT"}
mkdir -p "$out" data
for preset in "$train" "$test"; do
  "$firebot" simulate --preset "$preset" --out "data/$preset" --reuse
done
for p in $pipelines; do
  voc=$out/$train-$p.voc
  [[ -f $voc ]] || "$firebot" vocab train --dataset "data/$train" --out "$voc" --pipeline-config configs/thesis.json --pipeline "$p" --quiet
  common=(--dataset "data/$test" --vocab "$voc" --pipeline-config configs/thesis.json --pipeline "$p" --min-gap 10 --quiet)
  "$firebot" loops "${common[@]}" --out "$out/$test-$p"
  "$firebot" loops "${common[@]}" --rms 1e9 --min-matches 30 --out "$out/$test-$p-geometric"
done
python3 - "$out" "$train" "$test" $pipelines <<'PY'
import json, sys
out, train, test, pipelines = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4:]
def cell(b, revisits):
    return "-" if not b else f"{b['recall']:.3f} ({b['revisits_found']}/{revisits}) at >= {b['threshold']:.4f}"
lines = [f"Vocabulary trained on {train}, tested on {test} (`--min-gap 10`); best recall of the revisits at precision 1.0",
         "", "| descriptor | words | file [MB] | RMS <= 20 px (thesis) | >= 30 epipolar inliers | score alone |", "|---|---|---|---|---|---|"]
for p in pipelines:
    d = json.load(open(f"{out}/{test}-{p}/loops.json"))
    g = json.load(open(f"{out}/{test}-{p}-geometric/loops.json"))
    v = json.load(open(f"{out}/{train}-{p}.voc.json"))
    n = d["summary"]["revisits"]
    lines.append(f"| {p} | {v.get('words', '-')} | {v.get('file_bytes', 0) / 1e6:.1f} | {cell(d['best_recall_at_precision_1'], n)} | "
                 f"{cell(g['best_recall_at_precision_1'], n)} | {cell(d['best_recall_at_precision_1_score_only'], n)} |")
open(f"{out}/loops_table.md", "w").write("\n".join(lines) + "\n")
print("\n".join(lines))
PY
