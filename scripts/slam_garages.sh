#!/usr/bin/env bash
# The stereo SLAM on the three simulated garages (garage-cold, -warm, -hot,
# like TSC 1-3) with three feature pipelines, then one table of tracking,
# trajectory accuracy, map accuracy and speed:
#   - simulates each preset once into data/garages/<preset>-<FRAMES> (the
#     folders and settings of scripts/bench_garages.sh: ground-truth depth on
#     every 5th pair; FRAMES=0 is the whole drive, data/garages/<preset>-0);
#     a shorter run reuses an existing whole drive instead of simulating;
#   - `firebot slam` per preset and pipeline into
#     out/slam-garages/<preset>/<pipeline>/ (trajectory, map, slam.json, and
#     eval.json / eval.svg against the ground truth), log in slam.log;
#   - `firebot eval-map` on each map (eval_map.json);
#   - prints one table and writes it as out/slam-garages/table.md and
#     table.json (slam.json, timing.json when deterministic, eval.json,
#     eval_map.json of every run), and `firebot report` of all runs into
#     out/slam-garages/report/ (trajectory plots, the same numbers).
# Pipelines: SURF-BRIEF is the default config (configs/slam/default.json);
# any other name is a row of configs/thesis.json (--pipeline-config).
#
#   FRAMES=0 PRESETS="garage-cold garage-warm garage-hot" \
#   PIPELINES="SURF-BRIEF,ORB,GFTT-BRIEF" JOBS=1 scripts/slam_garages.sh   (defaults)
#   PRESETS=garage-hot FRAMES=150 scripts/slam_garages.sh                  (a quick look)
#
# FIREBOT=path/to/firebot (default build/release/firebot; needs a built tree,
# scripts/setup.sh). JOBS=N runs N SLAM runs at once: faster, but the times
# per frame are then taken under load (the table says so). A whole drive
# takes about 3 min per preset and pipeline on 2 cores. Existing outputs are
# recomputed; the sequences are cached. OUT=dir changes out/slam-garages.
# Exit code: 0 when every run completed, 1 when one failed (its row says so).
set -euo pipefail
cd "$(dirname "$0")/.."
firebot=${FIREBOT:-build/release/firebot}
frames=${FRAMES:-0}
presets=${PRESETS:-garage-cold garage-warm garage-hot}
pipelines=${PIPELINES:-SURF-BRIEF,ORB,GFTT-BRIEF}
jobs=${JOBS:-1}
out=${OUT:-out/slam-garages}
python=/usr/bin/python3

if [[ ! -x $firebot ]]; then
  echo "slam_garages: no firebot at $firebot (build it: scripts/setup.sh, or FIREBOT=...)" >&2
  exit 1
fi
[[ $frames =~ ^[0-9]+$ ]] || { echo "slam_garages: FRAMES must be a number (0 = whole drive)" >&2; exit 1; }
[[ $jobs =~ ^[1-9][0-9]*$ ]] || { echo "slam_garages: JOBS must be a positive number" >&2; exit 1; }

# Pipeline names, comma-separated (names may hold spaces); "default" = SURF-BRIEF.
IFS=',' read -r -a pipeline_list <<<"$pipelines"
dir_name() { echo "$1" | sed 's/[^A-Za-z0-9._-]/_/g'; }

mkdir -p data/garages "$out"
echo '{"depth_every": 5}' >data/garages/sim-depth5.json

# ---- sequences ---------------------------------------------------------------
declare -A sequence
for preset in $presets; do
  seq=data/garages/$preset-$frames
  seq_frames=$frames
  if [[ ! -d $seq/mav0 && $frames != 0 && -d data/garages/$preset-0/mav0 ]]; then
    seq=data/garages/$preset-0  # the whole drive is there: run its first FRAMES pairs
    seq_frames=0
  fi
  # --reuse: simulated again only when missing or the simulator's options changed.
  "$firebot" simulate --preset "$preset" --frames "$seq_frames" --config data/garages/sim-depth5.json --out "$seq" --quiet --reuse
  sequence[$preset]=$seq
done

# ---- runs --------------------------------------------------------------------
run_one() {  # preset pipeline dir
  local preset=$1 pipeline=$2 dir=$3 seq=${sequence[$1]}
  local args=(slam --dataset "$seq" --out "$dir" --frames "$frames")
  if [[ $pipeline != SURF-BRIEF ]]; then
    args+=(--pipeline-config configs/thesis.json --pipeline "$pipeline")
  fi
  rm -rf "$dir"
  mkdir -p "$dir"
  local rc=0
  "$firebot" "${args[@]}" >"$dir/slam.log" 2>&1 || rc=$?
  if [[ $rc == 0 && -f $dir/map.ply && -f $dir/trajectory.tum ]]; then
    "$firebot" eval-map "$dir/map.ply" --trajectory "$dir/trajectory.tum" --gt "$seq" --out "$dir" --quiet \
      >>"$dir/slam.log" 2>&1 || rc=$?
  fi
  echo "$rc" >"$dir/exit_code"
  echo "slam_garages: $preset $pipeline: $( ((rc == 0)) && echo done || echo "FAILED (exit $rc, see $dir/slam.log)")"
}

entries=()
running=0
for preset in $presets; do
  for pipeline in "${pipeline_list[@]}"; do
    [[ $pipeline == default ]] && pipeline=SURF-BRIEF
    dir=$out/$preset/$(dir_name "$pipeline")
    entries+=("$preset"$'\t'"$pipeline"$'\t'"$dir")
    echo "slam_garages: $preset $pipeline -> $dir"
    if ((jobs > 1)); then
      run_one "$preset" "$pipeline" "$dir" &
      running=$((running + 1))
      if ((running >= jobs)); then
        wait -n || true
        running=$((running - 1))
      fi
    else
      run_one "$preset" "$pipeline" "$dir"
    fi
  done
done
wait || true

# ---- table and report ---------------------------------------------------------
printf '%s\n' "${entries[@]}" >"$out/runs.tsv"
report_dirs=()
for entry in "${entries[@]}"; do
  dir=${entry##*$'\t'}
  [[ -f $dir/slam.json ]] && report_dirs+=("$dir")
done
if ((${#report_dirs[@]})); then
  "$firebot" report "${report_dirs[@]}" --out "$out/report" >/dev/null \
    && echo "slam_garages: report in $out/report/report.html" \
    || echo "slam_garages: firebot report failed (the table below does not need it)" >&2
fi
table_rc=0
"$python" - "$out" "$frames" "$jobs" <<'EOF' || table_rc=$?
import json, math, os, sys

out, frames, jobs = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])

def load(path):
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError):
        return None

def at(j, *path):
    for key in path:
        if not isinstance(j, dict) or key not in j:
            return None
        j = j[key]
    return j if isinstance(j, (int, float)) and not isinstance(j, bool) else None

columns = [  # key, header, decimals
    ("preset", "Preset", None), ("pipeline", "Pipeline", None), ("status", "Status", None),
    ("frames", "Frames", 0), ("tracked", "Tracked", 0), ("frozen", "Frozen", 0), ("lost", "Lost", 0),
    ("maps", "Maps", 0), ("keyframes", "Keyframes", 0), ("map_points", "Map points", 0),
    ("ate_rmse_m", "ATE RMSE [m]", 3), ("ate_percent_of_path", "ATE [% of path]", 2),
    ("rpe_1s_translation_rmse_m", "RPE 1 s [m]", 3), ("rpe_1m_translation_rmse_m", "RPE 1 m [m]", 3),
    ("map_median_distance_m", "Map median [m]", 3), ("map_within_10cm_percent", "Map within 10 cm [%]", 1),
    ("median_ms_per_frame", "Median [ms/frame]", 1), ("mean_ms_per_frame", "Mean [ms/frame]", 1),
    ("peak_rss_mib", "Peak RSS [MiB]", 0),
]

rows = []
with open(os.path.join(out, "runs.tsv")) as f:
    entries = [line.rstrip("\n").split("\t") for line in f if line.strip()]
for preset, pipeline, d in entries:
    slam = load(os.path.join(d, "slam.json"))
    ev = load(os.path.join(d, "eval.json"))
    em = load(os.path.join(d, "eval_map.json"))
    timing = (slam or {}).get("timing") or load(os.path.join(d, "timing.json")) or {}
    try:
        rc = int(open(os.path.join(d, "exit_code")).read().strip())
    except (OSError, ValueError):
        rc = None
    if slam is None:
        status = "failed (no slam.json)"
    elif not slam.get("completed", False):
        status = "incomplete: " + str(slam.get("error") or "stopped")
    elif rc:
        status = "failed (exit %d)" % rc
    else:
        status = "ok"
    t = (slam or {}).get("totals", {})
    rss = at(timing, "peak_rss_bytes")
    within = at(em, "within_10cm")
    rows.append({
        "preset": preset, "pipeline": pipeline, "status": status, "dir": d,
        "frames": at(t, "frames"), "tracked": at(t, "tracked"), "frozen": at(t, "frozen"), "lost": at(t, "lost"),
        "maps": at(t, "maps"), "keyframes": at(t, "keyframes"), "map_points": at(t, "map_points"),
        "ate_rmse_m": at(ev, "ate", "rmse"), "ate_percent_of_path": at(ev, "ate_percent_of_path"),
        "path_length_m": at(ev, "path_length_m"),
        "rpe_1s_translation_rmse_m": at(ev, "rpe", "1s", "translation_m", "rmse"),
        "rpe_1m_translation_rmse_m": at(ev, "rpe", "1m", "translation_m", "rmse"),
        "map_median_distance_m": at(em, "distance_m", "median"),
        "map_within_10cm_percent": None if within is None else 100.0 * within,
        "median_ms_per_frame": at(timing, "median_ms_per_frame"), "mean_ms_per_frame": at(timing, "mean_ms_per_frame"),
        "peak_rss_mib": None if rss is None else rss / 1048576.0,
    })

def cell(v, decimals):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    if decimals is None:
        return str(v)
    return "%.*f" % (decimals, v)

header = [c[1] for c in columns]
body = [[cell(r[k], dec) for k, _, dec in columns] for r in rows]
notes = ["frames: %s per drive" % ("all" if frames == 0 else frames),
         "tracked excludes frozen (propagated) frames; RPE is the translation RMSE over 1 s / 1 m of path; "
         "map distances are point-to-surface after the SE3 alignment of the trajectory (eval_map.json)"]
if jobs > 1:
    notes.append("timings under load: %d SLAM runs in parallel" % jobs)

widths = [max(len(h), *(len(b[i]) for b in body)) if body else len(h) for i, h in enumerate(header)]
print()
print("  ".join(h.ljust(w) if i < 3 else h.rjust(w) for i, (h, w) in enumerate(zip(header, widths))))
for b in body:
    print("  ".join(c.ljust(w) if i < 3 else c.rjust(w) for i, (c, w) in enumerate(zip(b, widths))))
for n in notes:
    print("(" + n + ")")

with open(os.path.join(out, "table.md"), "w") as f:
    f.write("# SLAM on the simulated garages\n\n")
    f.write("| " + " | ".join(header) + " |\n")
    f.write("|" + "|".join("---" if i < 3 else "---:" for i in range(len(header))) + "|\n")
    for b in body:
        f.write("| " + " | ".join(b) + " |\n")
    f.write("\n" + "".join("- " + n + "\n" for n in notes))
with open(os.path.join(out, "table.json"), "w") as f:
    json.dump({"schema": "firebot.slam-garages/1", "frames": frames, "jobs": jobs, "timing_under_load": jobs > 1,
               "columns": [{"key": k, "header": h} for k, h, _ in columns], "rows": rows}, f, indent=1)
    f.write("\n")
print("slam_garages: table in %s/table.md and %s/table.json" % (out, out))
sys.exit(0 if all(r["status"] == "ok" for r in rows) else 1)
EOF
exit "$table_rc"
