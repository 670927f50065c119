#!/usr/bin/env bash
# End-to-end tests of `firebot import`: a tiny sequence written as a ROS 1
# bag and a ROS 2 bag (tests/tools/make_test_bags), imported back, compared
# with the original, run through `firebot bench`; the errors a user meets.
# Usage: import_cli_test.sh path/to/firebot path/to/make_test_bags
set -uo pipefail
firebot=$1
make_bags=$2
source "$(dirname "$0")/cli_lib.sh"
expect_error() {  # NAME CODE PATTERN CMD...: exit CODE and PATTERN in stderr
  local name=$1 code=$2 pattern=$3; shift 3
  "$@" >"$work/out" 2>"$work/err"
  local rc=$?
  if [[ $rc -eq $code ]] && grep -q -- "$pattern" "$work/err"; then pass "$name"
  else fail "$name (exit $rc, stderr: $(cat "$work/err"))"; fi
}
same() {  # same NAME FILE1 FILE2
  if cmp -s "$2" "$3"; then pass "$1"; else fail "$1 ($2 vs $3 differ)"; fi
}

expect_ok "make-tiny" "$firebot" make-tiny --out "$work/seq" --pairs 8
expect_ok "make_test_bags" "$make_bags" "$work/seq" "$work/rec.bag" "$work/ros2"
topics=(--left /cam0/image_raw --right /cam1/image_raw --imu /imu0 --left-info /cam0/camera_info --right-info /cam1/camera_info)

# ROS 1
expect_ok "import rosbag --list" "$firebot" import rosbag "$work/rec.bag" --list
grep -q "/cam0/image_raw *sensor_msgs/Image *8" "$work/out" && pass "--list: topic, type, count" || fail "--list: $(cat "$work/out")"
expect_ok "import rosbag" "$firebot" import rosbag "$work/rec.bag" --out "$work/from_ros1" "${topics[@]}" --quiet
json_check "$work/from_ros1/import.json" "d['status']=='ok' and d['summary']['pairs']==8 and d['summary']['bit_depth']==16 and d['summary']['calibration']['written']" \
  && pass "import.json: 8 pairs, 16-bit, calibration" || fail "import.json: $(cat "$work/from_ros1/import.json")"
same "ROS 1: left stamps as recorded" "$work/seq/mav0/cam0/data.csv" "$work/from_ros1/mav0/cam0/data.csv"
same "ROS 1: right stamps as recorded" "$work/seq/mav0/cam1/data.csv" "$work/from_ros1/mav0/cam1/data.csv"
same "ROS 1: IMU as recorded" "$work/seq/mav0/imu0/data.csv" "$work/from_ros1/mav0/imu0/data.csv"
expect_ok "import rosbag prints a summary" "$firebot" import rosbag "$work/rec.bag" --out "$work/from_ros1_b" "${topics[@]}"
grep -q "8 stereo pairs" "$work/out" && pass "summary names the pairs" || fail "summary: $(cat "$work/out")"

# ROS 2: the same sequence
expect_ok "import ros2bag --list" "$firebot" import ros2bag "$work/ros2" --list
grep -q "sensor_msgs/msg/Imu" "$work/out" && pass "ros2 --list: types" || fail "ros2 --list: $(cat "$work/out")"
expect_ok "import ros2bag" "$firebot" import ros2bag "$work/ros2" --out "$work/from_ros2" "${topics[@]}" --quiet
for f in cam0/data.csv cam1/data.csv imu0/data.csv cam0/sensor.yaml cam1/sensor.yaml; do
  same "ROS 2 = ROS 1: $f" "$work/from_ros1/mav0/$f" "$work/from_ros2/mav0/$f"
done

# Image folders with the sequence's own calibration files
expect_ok "import images" "$firebot" import images --left "$work/seq/mav0/cam0/data" --right "$work/seq/mav0/cam1/data" \
  --calib "$work/seq/mav0/cam0/sensor.yaml" "$work/seq/mav0/cam1/sensor.yaml" \
  --imu "$work/seq/mav0/imu0/data.csv" --imu-calib "$work/seq/mav0/imu0/sensor.yaml" --out "$work/from_images" --quiet
same "images: left stamps from the names" "$work/seq/mav0/cam0/data.csv" "$work/from_images/mav0/cam0/data.csv"
same "images: calibration kept" "$work/seq/mav0/cam0/sensor.yaml" "$work/from_images/mav0/cam0/sensor.yaml"
[[ -f "$work/from_images/mav0/imu0/sensor.yaml" ]] && pass "images: IMU calibration written" || fail "images: no imu0/sensor.yaml"

# The imported sequences run through the benchmark unchanged.
for seq in seq from_ros1 from_images; do
  expect_ok "bench on $seq" "$firebot" bench --dataset "$work/$seq" --pipelines ORB,GFTT-BRIEF --frames 6 --out "$work/$seq.json" --quiet
done
python3 - "$work/seq.json" "$work/from_ros1.json" "$work/from_images.json" <<'PY' && pass "bench: imported sequences give the original's rates" || fail "bench rates differ"
import json, sys
runs = [json.load(open(f)) for f in sys.argv[1:]]
def rates(run): return [(r['pipeline'], round(r['metrics']['recall']['mean'], 2), r['metrics']['keypoints']['mean']) for r in run['results']]
ref = rates(runs[0])
print(ref, [rates(r) for r in runs[1:]])
sys.exit(0 if all(rates(r) == ref for r in runs[1:]) else 1)
PY

# What a user gets wrong
expect_error "missing topic lists the topics" 1 "no topic '/cam2/image_raw'.*/cam0/image_raw (sensor_msgs/Image)" \
  "$firebot" import rosbag "$work/rec.bag" --out "$work/bad1" --left /cam2/image_raw --right /cam1/image_raw
[[ ! -e "$work/bad1" ]] && pass "a refused import writes nothing" || fail "a refused import left $work/bad1"
expect_error "an existing sequence is not overwritten" 1 "already holds a sequence" \
  "$firebot" import rosbag "$work/rec.bag" --out "$work/from_ros1" "${topics[@]}"
head -c 20000 "$work/rec.bag" >"$work/cut.bag"
expect_error "a truncated bag says how to repair it" 1 "cut.bag.*rosbag reindex" \
  "$firebot" import rosbag "$work/cut.bag" --out "$work/bad2" "${topics[@]}"
echo "foo: 1" >"$work/unknown.yaml"
expect_error "an unknown calibration file is named" 1 "unknown.yaml" \
  "$firebot" import images --left "$work/seq/mav0/cam0/data" --right "$work/seq/mav0/cam1/data" --calib "$work/unknown.yaml" --out "$work/bad3"
mkdir -p "$work/numbered/l" "$work/numbered/r"
i=0; for f in "$work/seq/mav0/cam0/data/"*.png; do cp "$f" "$work/numbered/l/$i.png"; cp "$f" "$work/numbered/r/$i.png"; i=$((i + 1)); done
expect_error "frame numbers are not timestamps" 1 "frame numbers.*--rate" \
  "$firebot" import images --left "$work/numbered/l" --right "$work/numbered/r" --out "$work/bad4"
expect_ok "--rate for numbered frames" "$firebot" import images --left "$work/numbered/l" --right "$work/numbered/r" --rate 20 --out "$work/bad4" --quiet
expect_error "import without a source is a usage error" 64 "" "$firebot" import

echo "import_cli_test: $passes passed, $failures failed"
[[ $failures -eq 0 ]]
