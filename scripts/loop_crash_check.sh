#!/usr/bin/env bash
# Crash check of loop closing and map merging (issue 15): the SLAM with a
# vocabulary on whole simulated drives of every garage preset and many
# seeds, each with a 5 s blackout at a seed-dependent time (so maps are lost,
# started and merged), in the default threaded mode, where races live.
# Half resolution at 5 frames per second, the drive up to 85 s (past the
# revisit at about 70 s), keep one run near 15 s here.
#
#   scripts/loop_crash_check.sh [--seeds N] [--out DIR] [--vocabulary VOC] [--frames 425] [--stride 1]
#
# Writes DIR/crash_check.json and DIR/crash_check.md (one row per run: exit
# code, maps, loops, merges, lost frames, ATE); exits 1 when any run exited
# non-zero. Without --vocabulary one is trained first on garage-warm seed 99
# (another seed than every run). Needs a built firebot (scripts/setup.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
seeds=20
out=out/loop_crash_check
vocabulary=""
frames=425
stride=1
while [[ $# -gt 0 ]]; do
  case $1 in
    --seeds) seeds=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    --vocabulary) vocabulary=$2; shift 2 ;;
    --frames) frames=$2; shift 2 ;;
    --stride) stride=$2; shift 2 ;;
    -h|--help) sed -n 2,14p "$0"; exit 0 ;;
    *) echo "error: unknown option '$1' (see --help)" >&2; exit 1 ;;
  esac
done
firebot=build/release/firebot
[[ -x $firebot ]] || { echo "error: $firebot not built (run scripts/setup.sh)" >&2; exit 1; }
mkdir -p "$out"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
# A copy, so that rebuilding during the check does not change the binary.
cp "$firebot" "$work/firebot"
firebot=$work/firebot

half='{"fps": 5, "width": 320, "height": 256, "fx": 204, "fy": 205, "cx_left": 163, "cy_left": 129, "cx_right": 157.5, "cy_right": 126.5}'
echo "$half" >"$work/half.json"

if [[ -z $vocabulary ]]; then
  vocabulary=$out/surf-brief-warm-99.voc
  if [[ ! -f $vocabulary ]]; then
    echo "== training a vocabulary on garage-warm seed 99 (half resolution)"
    $firebot simulate --preset garage-warm --seed 99 --config "$work/half.json" --out "$work/train" --quiet
    $firebot vocab train --dataset "$work/train" --out "$vocabulary" --stride 3 --quiet
    rm -rf "$work/train"
  fi
fi

rows=()
failures=0
for preset in garage-cold garage-warm garage-hot; do
  for seed in $(seq 1 "$seeds"); do
    seq_dir=$work/seq
    rm -rf "$seq_dir"
    $firebot simulate --preset $preset --seed "$seed" --frames "$frames" --config "$work/half.json" --out "$seq_dir" --quiet
    blackout_start=$((30 + (seed * 7) % 45))
    run_out=$out/$preset-$seed
    set +e
    $firebot slam --dataset "$seq_dir" --out "$run_out" --vocabulary "$vocabulary" --stride "$stride" \
      --blackout "$blackout_start:5" --quiet >"$run_out.log" 2>&1
    rc=$?
    set -e
    [[ $rc -eq 0 ]] || failures=$((failures + 1))
    row=$(python3 - "$run_out" "$preset" "$seed" "$rc" "$blackout_start" <<'PY'
import json, os, sys
out, preset, seed, rc, blackout = sys.argv[1:6]
row = {"preset": preset, "seed": int(seed), "exit": int(rc), "blackout_start_s": int(blackout)}
try:
    run = json.load(open(os.path.join(out, "slam.json")))
    t, lc = run["totals"], run.get("loop_closing", {})
    row.update(completed=run["completed"], frames=t["frames"], lost=t["lost"], maps=t["maps"],
               loops=lc.get("loops"), merges=lc.get("merges"))
except Exception as e:  # a run that died before writing slam.json
    row["error"] = str(e)
try:
    ev = json.load(open(os.path.join(out, "eval.json")))
    row["ate_rmse_m"] = ev["ate"]["rmse"]
    row["ate_percent"] = ev.get("ate_percent_of_path")
except Exception:
    pass
print(json.dumps(row))
PY
)
    rows+=("$row")
    echo "$row"
    rm -rf "$seq_dir"
  done
done

python3 - "$out" "${rows[@]}" <<'PY'
import json, sys
out, rows = sys.argv[1], [json.loads(r) for r in sys.argv[2:]]
summary = {"runs": len(rows), "nonzero_exit": sum(r["exit"] != 0 for r in rows),
           "one_map_at_end": sum(r.get("maps") == 1 for r in rows),
           "merges": sum(r.get("merges") or 0 for r in rows), "loops": sum(r.get("loops") or 0 for r in rows)}
json.dump({"schema": "firebot.loop-crash-check/1", "summary": summary, "runs": rows},
          open(f"{out}/crash_check.json", "w"), indent=1)
with open(f"{out}/crash_check.md", "w") as f:
    f.write("| preset | seed | exit | lost | maps | loops | merges | ATE [m] |\n|---|---|---|---|---|---|---|---|\n")
    for r in rows:
        ate = r.get("ate_rmse_m")
        f.write(f"| {r['preset']} | {r['seed']} | {r['exit']} | {r.get('lost', '-')} | {r.get('maps', '-')} | "
                f"{r.get('loops', '-')} | {r.get('merges', '-')} | {'-' if ate is None else f'{ate:.3f}'} |\n")
    f.write(f"\n{summary}\n")
print("crash check:", summary)
PY
exit $((failures > 0))
