#pragma once
// The Allan deviation plot of `firebot calib imu` (allan.svg): two log-log
// panels (gyroscope, accelerometer), each with its three axes' curves, the
// fitted -1/2 and +1/2 lines over their fit ranges, and the datasheet's
// lines N/sqrt(tau) and K sqrt(tau/3) when given. Self-contained SVG.

#include <string>

#include "calib/imu_calibration.h"

namespace firebot::report {

std::string allan_plot_svg(const calib::ImuCalibrationResult& result);

}  // namespace firebot::report
