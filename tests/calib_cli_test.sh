#!/usr/bin/env bash
# End-to-end tests of `firebot calib stereo|imu|cam-imu|rows` on short simulated
# calibration recordings (calib-board, calib-imu-static, calib-six-position,
# calib-rotation): outputs against the simulator's truth, and what each
# command refuses. Its own script (and CTest entry, with its own timeout)
# because the three run a calibration each, which the sanitizer build slows
# most.
# Usage: calib_cli_test.sh path/to/firebot
set -uo pipefail
firebot=$1
source "$(dirname "$0")/cli_lib.sh"
expect_error() {  # NAME PATTERN CMD...: a non-zero exit and PATTERN (grep regex) in stderr
  local name=$1 pattern=$2; shift 2
  "$@" >"$work/out" 2>"$work/err"
  local rc=$?
  if [[ $rc -ne 0 ]] && grep -q -- "$pattern" "$work/err"; then pass "$name"
  else fail "$name (exit $rc, stderr: $(cat "$work/err"))"; fi
}

for sub in stereo imu cam-imu; do expect_ok "firebot calib $sub --help" "$firebot" calib "$sub" --help; done
grep -q -- "--translation" "$work/out" && pass "calib cam-imu --help lists --translation" || fail "calib cam-imu --help: $(cat "$work/out")"

# calib stereo: a short calib-board recording; a garage drive without a board.
expect_ok "make-tiny 8-bit" "$firebot" make-tiny --out "$work/tiny8" --pairs 4 --bit-depth 8
expect_ok "simulate a short calibration-board recording" "$firebot" simulate --preset calib-board --frames 14 --seed 4 --out "$work/board" --quiet
[[ -f "$work/board/truth/stereo.yaml" && ! -e "$work/board/mav0/cam0/sensor.yaml" ]] && pass "board truth written, no calibration in mav0" || fail "board truth written, no calibration in mav0"
expect_ok "calib stereo on the board recording" "$firebot" calib stereo --dataset "$work/board" --out "$work/board_cal" --max-frames 8 --compare "$work/board/truth/stereo.yaml" --quiet
json_check "$work/board_cal/stereo_calibration.json" "d['result']['held_out_eq19_dy_rms_px'] < 0.5 and len(d['table4']) == 4 and abs(d['result']['versus_reference']['baseline_percent']) < 2" \
  && pass "calib stereo report: dy, table 4, baseline" || fail "calib stereo report: dy, table 4, baseline"
expect_ok "the calibrated cameras read back" "$firebot" calib --opencv "$work/board_cal/stereo.yaml" --out "$work/board_rect.yaml"
expect_error "calib stereo: no board in a garage drive" "was found in none of" "$firebot" calib stereo --dataset "$work/tiny8" --out "$work/nocal" --quiet
expect_error "calib stereo: a malformed --grid" "is not COLUMNSxROWS" "$firebot" calib stereo --dataset "$work/board" --grid 4by11 --out "$work/nocal" --quiet

# calib imu (issue 17): a short simulated static log (600 s at 100 Hz) and six positions.
echo '{"duration_s": 600, "rate_hz": 100}' >"$work/imu_static.json"
echo '{"duration_s": 30, "rate_hz": 100}' >"$work/imu_six.json"
expect_ok "simulate calib-imu-static" "$firebot" simulate --preset calib-imu-static --config "$work/imu_static.json" --out "$work/imu_static" --quiet
expect_ok "simulate calib-six-position" "$firebot" simulate --preset calib-six-position --config "$work/imu_six.json" --out "$work/imu_six" --quiet
expect_ok "calib imu: static log and six positions" "$firebot" calib imu --static "$work/imu_static" --six-position "$work/imu_six" --out "$work/imu_cal"
json_check "$work/imu_cal/imu_calibration.json" "len(d['axes'])==6 and all(a['noise_density'] is not None for a in d['axes']) and d['defects']==[] and d['six_position']['gyro_scale_determinable']==False" \
  && [[ -s "$work/imu_cal/imu0/sensor.yaml" && -s "$work/imu_cal/allan.svg" && -s "$work/imu_cal/imu_calibration.md" ]] \
  && pass "calib imu: json, sensor.yaml, allan.svg and the summary written" || fail "calib imu outputs: $(head -c 300 "$work/imu_cal/imu_calibration.json" 2>/dev/null)"
echo '{"duraton_s": 600}' >"$work/imu_typo.json"
expect_error "simulate calib-imu: unknown option lists the valid ones" "duration_s" "$firebot" simulate --preset calib-imu-static --config "$work/imu_typo.json" --out "$work/x"
expect_error "calib imu: too short log says how long it is and what is needed" "600.0 s long.*at least 3600 s" "$firebot" calib imu --static "$work/imu_static" --min-duration 3600
rm -r "$work/imu_six/z_down"
expect_error "calib imu: a missing position is named" "z_down" "$firebot" calib imu --static "$work/imu_static" --six-position "$work/imu_six"

# firebot calib cam-imu: a short calib-rotation recording at 320 x 256 with
# an ideal detector (8 s: 2 s still, 6 s turning); its T_BS against the
# simulator's truth.json; the new sensor.yaml files load; what it refuses.
echo '{"width": 320, "height": 256, "fx": 204, "fy": 205, "cx_left": 163, "cy_left": 129, "cx_right": 157.5, "cy_right": 126.5, "thermal_time_constant_ms": 0}' >"$work/rot.json"
expect_ok "simulate calib-rotation, 160 pairs at 320 x 256" "$firebot" simulate --preset calib-rotation --frames 160 --config "$work/rot.json" --out "$work/rot" --quiet
expect_ok "calib cam-imu on it" "$firebot" calib cam-imu --dataset "$work/rot" --out "$work/camimu" --quiet
python3 - "$work/camimu/cam_imu.json" "$work/rot/truth.json" <<'PY' && pass "calib cam-imu: rotation within 1 deg and offset within 5 ms of truth.json" || fail "calib cam-imu: $(head -c 600 "$work/camimu/cam_imu.json")"
import json, math, sys
d, t = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
R, T = d['rotation']['R_cam0_imu'], t['R_cam0_imu']
trace = sum(R[i][j] * T[i][j] for i in range(3) for j in range(3))
angle = math.degrees(math.acos(max(-1.0, min(1.0, (trace - 1) / 2))))
ok = angle < 1.0 and abs(d['time_offset']['offset_s'] - t['imu_time_offset_s']) < 0.005
ok = ok and not d['translation']['estimated'] and abs(d['rotation']['determinant'] - 1) < 1e-9
sys.exit(0 if ok else 1)
PY
for f in cam0/sensor.yaml cam1/sensor.yaml cam_imu.md cam_imu_rates.svg; do
  [[ -s "$work/camimu/$f" ]] && pass "calib cam-imu wrote $f" || fail "calib cam-imu did not write $f"
done
cp -r "$work/rot" "$work/rot_new" && cp "$work/camimu/cam0/sensor.yaml" "$work/rot_new/mav0/cam0/" && cp "$work/camimu/cam1/sensor.yaml" "$work/rot_new/mav0/cam1/"
expect_ok "calib cam-imu's sensor.yaml files load as a stereo calibration" "$firebot" calib --dataset "$work/rot_new" --out "$work/rot_new.yaml"
rm -rf "$work/rot_new/mav0/imu0"
expect_error "calib cam-imu: no IMU" "no IMU samples" "$firebot" calib cam-imu --dataset "$work/rot_new" --out "$work/x" --quiet
python3 -c "import json,sys; d=json.load(open(sys.argv[1])); d['vibration_deg']=0; json.dump(d,open(sys.argv[1],'w'))" "$work/rot.json"
expect_ok "simulate calib-rotation about the vertical only" "$firebot" simulate --preset calib-rotation --frames 120 --config "$work/rot.json" --out "$work/yaw" --quiet
expect_error "calib cam-imu: rotation about one axis is refused" "rotation about one axis only" "$firebot" calib cam-imu --dataset "$work/yaw" --out "$work/x" --quiet
expect_error "calib cam-imu: a bad --translation" "expected x,y,z" "$firebot" calib cam-imu --dataset "$work/rot" --translation 1,2 --out "$work/x" --quiet

# firebot calib rows: a garage drive whose sensor.yaml carries the error of
# configs/sim/calibration-error.json; the corrected files then fit.
echo '{"calibration_error_left": [-0.008, 0, 0, 0, 0], "calibration_error_right": [0.024, -0.008, 0, 0, 0]}' >"$work/rows_error.json"
expect_ok "simulate garage-hot with a calibration error" "$firebot" simulate --preset garage-hot --frames 30 --config "$work/rows_error.json" --out "$work/rows" --quiet
expect_ok "calib rows on it" "$firebot" calib rows --dataset "$work/rows" --out "$work/rows_cal" --frames 10 --quiet
json_check "$work/rows_cal/rows.json" "d['applied'] and -0.045 < d['right_camera']['delta_k1'] < -0.02 and d['median_abs_row_difference_px']['after'] < 0.5 * d['median_abs_row_difference_px']['before']" \
  && pass "calib rows: the lenses' k1 difference found, the rows brought together" || fail "calib rows: $(head -c 600 "$work/rows_cal/rows.json")"
cp -rs "$work/rows" "$work/rows_fixed" && for c in cam0 cam1; do rm "$work/rows_fixed/mav0/$c/sensor.yaml" && cp "$work/rows_cal/$c/sensor.yaml" "$work/rows_fixed/mav0/$c/"; done
expect_ok "calib rows on the corrected files" "$firebot" calib rows --dataset "$work/rows_fixed" --out "$work/rows_again" --frames 10 --quiet
json_check "$work/rows_again/rows.json" "not d['applied'] and d['median_abs_row_difference_px']['before'] < 0.3" \
  && pass "calib rows: the corrected sensor.yaml files fit" || fail "calib rows again: $(head -c 600 "$work/rows_again/rows.json")"
expect_error "calib rows: a recording without a calibration" "no stereo calibration" "$firebot" calib rows --dataset "$work/board" --out "$work/x" --quiet

echo "$passes passed, $failures failed"
[[ $failures -eq 0 ]]
