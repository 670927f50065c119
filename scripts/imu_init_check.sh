#!/usr/bin/env bash
# Thermal-inertial initialisation on every garage preset and SEEDS seeds:
# simulates the first FRAMES pairs of each drive, runs `firebot slam --imu
# --deterministic`, and prints per run the initialisation mode, its time
# after the motion started and the angle between the gravity found and the
# true one (from the ground truth's first camera pose). Fails when a run
# does not initialise within 5 s of the motion or has gravity off by more
# than 1 degree (a flipped axis would be ~180).
#
#   bash scripts/imu_init_check.sh                # 3 presets x 10 seeds, 160 pairs each
#   SEEDS=3 FRAMES=120 OUT=/tmp/ic bash scripts/imu_init_check.sh
#   STATIONARY=3 FRAMES=200 bash scripts/imu_init_check.sh   # the robot still for 3 s first (no vibration)
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
firebot="${FIREBOT:-$here/build/release/firebot}"
seeds="${SEEDS:-10}"
frames="${FRAMES:-160}"
out="${OUT:-$here/out/imu_init_check}"
mkdir -p "$out"
sim_config=()
if [[ -n "${STATIONARY:-}" ]]; then
  echo "{\"stationary_start_s\": $STATIONARY}" >"$out/stationary.json"
  sim_config=(--config "$out/stationary.json")
fi
for preset in garage-cold garage-warm garage-hot; do
  for seed in $(seq 1 "$seeds"); do
    run="$out/$preset-$seed"
    if [[ ! -f "$run/seq/scene.json" ]]; then
      "$firebot" simulate --preset "$preset" --seed "$seed" --frames "$frames" --out "$run/seq" "${sim_config[@]}" >/dev/null 2>&1
    fi
    "$firebot" slam --dataset "$run/seq" --out "$run/slam" --imu --deterministic --quiet --no-eval 2>"$run/slam.log" || true
    rm -rf "$run/seq/mav0/cam0/data" "$run/seq/mav0/cam1/data"  # keep the disk small
  done
done
python3 - "$out" <<'EOF'
import glob, json, math, os, sys
out = sys.argv[1]
rows, bad = [], 0
for run in sorted(glob.glob(os.path.join(out, "*-*"))):
    name = os.path.basename(run)
    try:
        slam = json.load(open(os.path.join(run, "slam", "slam.json")))
        gt = [l.split() for l in open(os.path.join(run, "seq", "groundtruth.tum")) if l.strip() and not l.startswith("#")]
    except (OSError, ValueError) as e:
        print(f"{name}: no result ({e})"); bad += 1; continue
    imu = slam["imu"]; init = imu["initialisation"]
    # The output world is the first tracked frame's camera; its ground-truth
    # orientation takes the true gravity (world -z) into that frame.
    first_t = next(f["t"] for f in slam["frames"] if f["state"] in ("tracking", "new_map"))
    row = min(gt, key=lambda r: abs(float(r[0]) - first_t))
    qx, qy, qz, qw = map(float, row[4:8])
    R = [[1-2*(qy*qy+qz*qz), 2*(qx*qy-qz*qw), 2*(qx*qz+qy*qw)],
         [2*(qx*qy+qz*qw), 1-2*(qx*qx+qz*qz), 2*(qy*qz-qx*qw)],
         [2*(qx*qz-qy*qw), 2*(qy*qz+qx*qw), 1-2*(qx*qx+qy*qy)]]
    g_true = [-9.81 * R[2][i] for i in range(3)]  # R^T (0, 0, -9.81)
    g = imu.get("gravity_output_frame", [0, 0, 0])
    n = math.sqrt(sum(x*x for x in g)) or 1
    angle = math.degrees(math.acos(max(-1, min(1, sum(a*b for a, b in zip(g, g_true)) / (n * 9.81)))))
    after = init.get("after_motion_s")
    ok = init["initialised"] and after is not None and after <= 5.0 and angle <= 1.0
    bad += 0 if ok else 1
    rows.append((name, init.get("mode", "-"), after, angle, imu.get("time_offset_s"), ok))
print(f"{'run':<18} {'mode':<10} {'after motion [s]':>16} {'gravity err [deg]':>18} {'offset [ms]':>12}")
for name, mode, after, angle, offset, ok in rows:
    a = f"{after:.2f}" if after is not None else "-"
    print(f"{name:<18} {mode:<10} {a:>16} {angle:>18.3f} {1000*offset:>12.1f} {'' if ok else '  FAILED'}")
worst = max((r[3] for r in rows), default=float("nan"))
late = max((r[2] for r in rows if r[2] is not None), default=float("nan"))
print(f"{len(rows)} runs, {bad} failed; worst gravity error {worst:.3f} deg, latest initialisation {late:.2f} s after motion")
sys.exit(1 if bad else 0)
EOF
