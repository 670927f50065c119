#!/usr/bin/env python3
"""Compares `firebot calib imu` with the simulator's truth.

Usage: calib_imu_truth.py STATIC_DIR OUT_DIR [SIX_DIR]
  STATIC_DIR: a `simulate --preset calib-imu-static` folder (its truth.json)
  OUT_DIR:    the `calib imu --out` folder (its imu_calibration.json)
  SIX_DIR:    the `simulate --preset calib-six-position` folder, if calibrated
Prints a Markdown table of truth, estimate and relative error per value.
"""
import json
import sys


def rel(est, true):
    return "-" if est is None or true == 0 else f"{100.0 * (est - true) / abs(true):+.2f} %"


def row(name, true, est):
    e = "-" if est is None else f"{est:.5g}"
    print(f"| {name} | {true:.5g} | {e} | {rel(est, true)} |")


def main():
    truth = json.load(open(sys.argv[1] + "/truth.json"))
    result = json.load(open(sys.argv[2] + "/imu_calibration.json"))
    print("| value | truth | estimate | error |\n|---|---|---|---|")
    for i, axis in enumerate(result["axes"]):
        sensor = "gyro" if i < 3 else "accel"
        t = truth["axes"][i % 3]
        n = axis["noise_density"]
        k = axis["random_walk"]
        row(f"{axis['name']} N", t[sensor + "_noise_density"], n and n["value"])
        row(f"{axis['name']} K", t[sensor + "_random_walk"], k and k["value"])
    print("\nflagged:", [d["axis"] for d in result["defects"]])
    print("timing [s]:", result["timing_s"])
    if len(sys.argv) > 3:
        six_truth = json.load(open(sys.argv[3] + "/truth.json"))
        six = result["six_position"]
        names = ["x_up", "x_down", "y_up", "y_down", "z_up", "z_down"]
        pos = six_truth["positions"]
        print("\n| value | truth | estimate | error |\n|---|---|---|---|")
        for i in range(3):
            row(f"S_a({i},{i}) least squares", six_truth["accel_T"][i][i] - 1, six["accel_least_squares"]["T"][i][i] - 1)
            row(f"S_a({i},{i}) eq. 24", six_truth["accel_scale"][i], six["accel_eqs_22_24_26"]["scale"][i])
        for i in range(3):
            row(f"b_a({i}) least squares vs 6-position mean", six_truth["accel_bias_mean"][i], six["accel_least_squares"]["bias"][i])
            pair = 0.5 * (pos[names[2 * i]]["accel_bias_mean"][i] + pos[names[2 * i + 1]]["accel_bias_mean"][i])
            row(f"b_a({i}) eq. 22 vs its pair's mean", pair, six["accel_eqs_22_24_26"]["bias"][i])
            row(f"b_a({i}) least squares vs turn-on bias", six_truth["accel_bias_initial"][i], six["accel_least_squares"]["bias"][i])
        for i in range(3):
            pair = 0.5 * (pos[names[2 * i]]["gyro_bias_mean"][i] + pos[names[2 * i + 1]]["gyro_bias_mean"][i])
            row(f"b_g({i}) eq. 23 vs its pair's mean", pair, six["gyro_eqs_23_25_27"]["bias"][i])
        for i in range(3):
            g = six["gyro_eqs_23_25_27"]
            print(f"| S_g({i},{i}) eq. 25 | {six_truth['gyro_scale'][i]:.5g} | {g['scale'][i]:.5g} ± {g['scale_se'][i]:.2g} | - |")
        for r in range(3):
            for c in range(3):
                if r != c:
                    row(f"T_a({r},{c}) least squares", six_truth["accel_T"][r][c], six["accel_least_squares"]["T"][r][c])
        print("gyro scale determinable:", six["gyro_scale_determinable"])


if __name__ == "__main__":
    main()
