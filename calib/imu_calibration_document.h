#pragma once
// What `firebot calib imu` writes besides sensor.yaml and the plot: every
// number as JSON (imu_calibration.json) and a readable Markdown summary
// (imu_calibration.md), and the per-axis lines it prints.

#include <string>

#include "calib/imu_calibration.h"
#include "core/params.h"

namespace firebot::calib {

Json to_json(const ImuCalibrationResult& result);
std::string to_markdown(const ImuCalibrationResult& result);
// One line per axis: N and K with their fit ranges (or why K is missing).
std::string noise_summary(const ImuCalibrationResult& result);

}  // namespace firebot::calib
