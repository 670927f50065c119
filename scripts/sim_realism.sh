#!/usr/bin/env bash
# Realism check of the simulator against the thesis's real fire data
# (tables 10/11/12 = TSC 1/2/3 = garage-cold/-warm/-hot):
#  1. mean keypoints per left frame of OpenCV SIFT, ORB, FAST and GFTT at the
#     thesis settings (sec. 4.4.1) on AGC'd, masked, rectified 8-bit frames,
#     next to the thesis's, with the deviation (out/sim_realism.txt,
#     out/sim_realism_keypoints.json);
#  2. `firebot bench` with every classical row of the tables (not the CNN
#     rows) and `firebot image-stats` on the same sequences, then `firebot
#     realism`: per heat level our keypoints, match rate, recall and
#     efficiency against the thesis's with deltas and counts, the thesis's
#     trends checked on both, and the image statistics (out/sim_realism.md,
#     out/sim_realism.json; the run file out/sim_realism_bench.json).
#   FRAMES=300 STRIDE=5 scripts/sim_realism.sh   (defaults: the first 15 s)
#   FRAMES=0 STRIDE=20 scripts/sim_realism.sh    (the whole drives, as the thesis's tables)
#   FRAMES=60 STRIDE=10 scripts/sim_realism.sh   (a check that it runs: seconds)
#   SIM_CONFIG=my.json scripts/sim_realism.sh    (`firebot simulate --config` for every
#                                                 preset; its sequences are cached apart)
# The first seconds are the entry, looking down the garage; the whole drives
# also look at walls, objects and fires from close by, so only they compare
# with the thesis's averages over whole runs.
# Needs a built tree (scripts/setup.sh; FIREBOT=path/to/firebot to choose)
# and python3 (to list the tables' rows). Sequences are cached in
# data/realism/ by preset and length, and simulated again when the
# simulator's options change (`firebot simulate --reuse`).
set -euo pipefail
cd "$(dirname "$0")/.."
firebot=${FIREBOT:-build/release/firebot}
frames=${FRAMES:-300}
stride=${STRIDE:-5}
thesis=reports/thesis_tables.json
mkdir -p data/realism out
sequences=()
sim_config=()
tag=""
if [[ -n ${SIM_CONFIG:-} ]]; then
  sim_config=(--config "$SIM_CONFIG")
  tag=-$(basename "$SIM_CONFIG" .json)
fi
for heat in cold warm hot; do
  seq=data/realism/garage-$heat-$frames$tag
  "$firebot" simulate --preset garage-$heat --frames "$frames" "${sim_config[@]}" --out "$seq" --quiet --reuse
  sequences+=(--dataset "$seq")
done
"$firebot" keypoints --quiet --stride "$stride" --json out/sim_realism${tag}_keypoints.json "${sequences[@]}" \
  | tee out/sim_realism${tag}.txt
echo
echo "ours vs thesis (tables 10/11/12 = TSC 1/2/3 = cold/warm/hot), mean keypoints per left frame:"
awk 'BEGIN {
       t["sift","cold"] = 580;  t["sift","warm"] = 521;  t["sift","hot"] = 479
       t["orb","cold"] = 1795;  t["orb","warm"] = 1700;  t["orb","hot"] = 1682
       t["fast","cold"] = 1789; t["fast","warm"] = 923;  t["fast","hot"] = 844
       t["gftt","cold"] = 1484; t["gftt","warm"] = 1433; t["gftt","hot"] = 1492
     }
     match($1, /(cold|warm|hot)/) && (($2, substr($1, RSTART, RLENGTH)) in t) {
       heat = substr($1, RSTART, RLENGTH); thesis = t[$2, heat]
       printf "  %-5s %-4s %7.0f  thesis %5d  %+4.0f %%\n", $2, heat, $4, thesis, 100 * ($4 / thesis - 1)
     }' out/sim_realism${tag}.txt
echo

# The CNN rows need their ONNX models and take seconds per pair: the
# classical rows are what the simulator is tuned against.
pipelines=$(python3 -c 'import json, sys
rows = [r["pipeline"] for t in json.load(open(sys.argv[1]))["tables"] for r in t["rows"] if not r["cnn"]]
print(",".join(dict.fromkeys(rows)))' "$thesis")
# The table goes to a file; progress stays on the terminal.
"$firebot" bench --stride "$stride" --pipelines "$pipelines" --out out/sim_realism${tag}_bench.json "${sequences[@]}" \
  >out/sim_realism${tag}_bench.txt
"$firebot" image-stats --quiet --stride "$stride" --json out/sim_realism${tag}_image_stats.json "${sequences[@]}"
"$firebot" realism out/sim_realism${tag}_bench.json --thesis "$thesis" --image-stats out/sim_realism${tag}_image_stats.json \
  --markdown out/sim_realism${tag}.md --json out/sim_realism${tag}.json
echo
echo "wrote out/sim_realism${tag}.md, out/sim_realism${tag}.json (run file out/sim_realism${tag}_bench.json)"
