#!/usr/bin/env bash
# Stereo vs thermal-inertial on simulated garage drives, the numbers of the
# thermal-inertial closing note: per preset ATE, RPE (1 s), maps, median ms
# per frame and the initialisation; a 3 s blackout in the middle of the hot
# drive (both modes, with the largest position error inside the blackout);
# the faulty accelerometer axis of sec. 5.2.2 (when the guard flagged it,
# ATE against stereo only).
#
#   bash scripts/imu_drives.sh                     # whole drives in data/
#   FRAMES=600 DATA=/tmp/d OUT=/tmp/o bash scripts/imu_drives.sh
#   REUSE=1 bash scripts/imu_drives.sh             # keep the runs already done
# Drives are simulated into DATA when missing (about 1.5 GB each).
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
firebot="${FIREBOT:-$here/build/release/firebot}"
data="${DATA:-$here/data}"
out="${OUT:-$here/out/imu_drives}"
frames="${FRAMES:-0}"
blackout="${BLACKOUT:-60:3}"
mkdir -p "$data" "$out"
limit=()
[[ "$frames" != 0 ]] && limit=(--frames "$frames")

simulate() {  # preset folder [config]  (--reuse: again only when the options changed)
  local extra=()
  [[ -n "${3:-}" ]] && extra=(--config "$3")
  "$firebot" simulate --preset "$1" --out "$2" "${extra[@]}" --reuse >/dev/null
}
run() {  # name dataset args...  (REUSE=1 keeps a run that has its slam.json)
  local name=$1 dataset=$2; shift 2
  [[ "${REUSE:-0}" == 1 && -f "$out/$name/slam.json" ]] && return 0
  "$firebot" slam --dataset "$dataset" --out "$out/$name" --deterministic --quiet "${limit[@]}" "$@" 2>"$out/$name.log" || true
}

for preset in cold warm hot; do
  simulate "garage-$preset" "$data/garage-$preset"
  run "$preset-stereo" "$data/garage-$preset"
  run "$preset-imu" "$data/garage-$preset" --imu
done
run "hot-stereo-blackout" "$data/garage-hot" --blackout "$blackout"
run "hot-imu-blackout" "$data/garage-hot" --imu --blackout "$blackout"
echo '{"imu_faulty_axis": 2}' >"$out/faulty.json"
simulate garage-hot "$data/garage-hot-faulty-z" "$out/faulty.json"
run "faulty-stereo" "$data/garage-hot-faulty-z"
run "faulty-imu" "$data/garage-hot-faulty-z" --imu

python3 - "$out" "$blackout" "$data" <<'EOF'
import json, os, sys
out, blackout, data = sys.argv[1], sys.argv[2], sys.argv[3]
b_start, b_len = map(float, blackout.split(":"))

def load(name):
    d = os.path.join(out, name)
    try:
        return json.load(open(os.path.join(d, "slam.json"))), json.load(open(os.path.join(d, "eval.json")))
    except (OSError, ValueError):
        return None, None

def read_tum(path):
    rows = []
    for line in open(path):
        if line.strip() and not line.startswith("#"):
            v = [float(x) for x in line.split()]
            rows.append((v[0], v[1:4]))
    return rows

def blackout_error(name, gt_dir):
    """Largest position error of the frames inside the blackout, after eval's SE3 alignment of the whole run."""
    align = json.load(open(os.path.join(out, name, "eval.json")))["alignment"]
    R, t, sc = align["rotation"], align["translation"], align["scale"]
    est = read_tum(os.path.join(out, name, "trajectory.tum"))
    gt = read_tum(os.path.join(gt_dir, "groundtruth.tum"))
    t0, worst, inside = est[0][0], 0.0, 0
    for stamp, p in est:
        if not (b_start <= stamp - t0 < b_start + b_len):
            continue
        g = min(gt, key=lambda r: abs(r[0] - stamp))
        if abs(g[0] - stamp) > 0.02:
            continue
        q = [sc * sum(R[i][k] * p[k] for k in range(3)) + t[i] for i in range(3)]
        worst = max(worst, sum((q[i] - g[1][i]) ** 2 for i in range(3)) ** 0.5)
        inside += 1
    return worst, inside

print("| run | ATE RMSE [m] | ATE [% path] | RPE 1 s [m] | maps | bridged | median ms/frame | init | after motion [s] | offset [ms] | IMU fault |")
print("|---|---|---|---|---|---|---|---|---|---|---|")
for name in ["cold-stereo", "cold-imu", "warm-stereo", "warm-imu", "hot-stereo", "hot-imu",
             "hot-stereo-blackout", "hot-imu-blackout", "faulty-stereo", "faulty-imu"]:
    s, e = load(name)
    if s is None:
        print(f"| {name} | (no result) |"); continue
    timing = s.get("timing") or json.load(open(os.path.join(out, name, "timing.json")))
    imu = s["imu"]; init = imu.get("initialisation", {})
    fault = (imu.get("health") or {}).get("fault")
    print(f"| {name} | {e['ate']['rmse']:.4f} | {e['ate_percent_of_path']:.3f} | {e['rpe']['1s']['translation_m']['rmse']:.4f} | "
          f"{s['totals']['maps']} | {s['totals'].get('bridged', 0)} | {timing['median_ms_per_frame']:.1f} | {init.get('mode', '-')} | "
          f"{init.get('after_motion_s', float('nan')):.2f} | {1000 * imu.get('time_offset_s', float('nan')):.1f} | "
          f"{(fault['message'] + ' at ' + format(imu['fallback_s'], '.2f') + ' s') if fault else '-'} |")
for name, gt in [("hot-stereo-blackout", "garage-hot"), ("hot-imu-blackout", "garage-hot")]:
    try:
        worst, n = blackout_error(name, os.path.join(data, gt))
        print(f"{name}: largest position error over the blackout {worst:.3f} m ({n} poses inside)")
    except Exception as ex:  # no trajectory
        print(f"{name}: {ex}")
EOF
