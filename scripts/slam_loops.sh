#!/usr/bin/env bash
# Loop closing on the three whole simulated drives (issue 15's table): each
# drive with the stereo SLAM alone and with loop closing, the vocabulary
# trained on another drive (cold and hot runs: on garage-warm; the warm
# run: on garage-hot), plus one garage-hot run with a 5 s blackout before
# the revisit (its maps must merge). Deterministic runs, so the numbers do
# not depend on the machine's load. Drives and vocabularies are made once
# into data/ and reused.
#   scripts/slam_loops.sh [OUT]        (default out/slam_loops)
# Writes OUT/slam_loops.md and OUT/slam_loops.json.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh >/dev/null
firebot=build/release/firebot
out=${1:-out/slam_loops}
mkdir -p "$out" data

for preset in cold warm hot; do
  "$firebot" simulate --preset garage-$preset --out data/garage-$preset --reuse
done
for preset in warm hot; do
  voc=data/surf-brief-$preset.voc
  [[ -f $voc ]] || "$firebot" vocab train --dataset data/garage-$preset --out "$voc"
done

run() {  # name dataset [slam options...]
  local name=$1 dataset=$2
  shift 2
  "$firebot" slam --dataset "$dataset" --out "$out/$name" --deterministic --quiet "$@"
}
for preset in cold warm hot; do
  voc=data/surf-brief-warm.voc
  [[ $preset == warm ]] && voc=data/surf-brief-hot.voc
  run $preset-stereo data/garage-$preset
  run $preset-loops data/garage-$preset --vocabulary "$voc"
done
run hot-blackout data/garage-hot --vocabulary data/surf-brief-warm.voc --blackout 62:5

python3 - "$out" <<'PY'
import json, sys
out = sys.argv[1]
rows = []
for name in ["cold-stereo", "cold-loops", "warm-stereo", "warm-loops", "hot-stereo", "hot-loops", "hot-blackout"]:
    run = json.load(open(f"{out}/{name}/slam.json"))
    ev = json.load(open(f"{out}/{name}/eval.json"))
    lc = run.get("loop_closing", {})
    rows.append({"run": name, "frames": run["totals"]["frames"], "tracked": run["totals"]["tracked"],
                 "lost": run["totals"]["lost"], "maps": run["totals"]["maps"],
                 "loops": lc.get("loops", 0), "merges": lc.get("merges", 0),
                 "ate_rmse_m": ev["ate"]["rmse"], "ate_percent": ev["ate_percent_of_path"],
                 "path_m": ev["path_length_m"], "events": lc.get("events", [])})
json.dump({"schema": "firebot.slam-loops/1", "runs": rows}, open(f"{out}/slam_loops.json", "w"), indent=1)
with open(f"{out}/slam_loops.md", "w") as f:
    f.write("| run | frames | tracked | lost | maps | loops | merges | ATE RMSE [m] | % of path |\n")
    f.write("|---|---|---|---|---|---|---|---|---|\n")
    for r in rows:
        f.write(f"| {r['run']} | {r['frames']} | {r['tracked']} | {r['lost']} | {r['maps']} | {r['loops']} | "
                f"{r['merges']} | {r['ate_rmse_m']:.3f} | {r['ate_percent']:.2f} |\n")
print(open(f"{out}/slam_loops.md").read())
PY
