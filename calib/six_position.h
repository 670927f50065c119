#pragma once
// Six-position calibration of an IMU's bias, scale factor and misalignment
// (thesis sec. 4.1.4, eqs. 20-27): the IMU at rest with each axis up (p) and
// down (n); the accelerometer's reference is local gravity g_l, the
// gyroscope's the vertical Earth rate ω_e sin ψ_l.
//
// Two solutions:
// - thesis_six_position(): eqs. 22-27 exactly as written. Note the index
//   order of eqs. 26/27: M(i, j) is the mean of axis j with axis i up minus
//   with it down, i.e. how much true axis i leaks into measured axis j. In
//   the matrix of eqs. 20/21 (row = measured, column = true) that is element
//   (j, i): the thesis's M is the transpose of eq. 20's.
// - least_squares_six_position(): the full 3x3 T = I + S + M (eq. 20's
//   convention) and the bias, weighted least squares over all six positions
//   (18 equations, 12 unknowns), with standard errors and the residual. With
//   exactly nominal positions its T equals eqs. 24/26 and its bias is the
//   mean of all six positions; its residual shows how far the positions
//   disagree with the model (placement, drift between positions). Its T is
//   the reported accelerometer scale and misalignment. Its bias is not: in
//   four of the six positions an axis is horizontal, where a tilt of the box
//   by ε adds g ε (first order; 0.5° gave 0.01-0.04 m/s² in the simulator),
//   while eq. 22 uses only the two where the axis is vertical (g (1 - cos ε),
//   second order). The reported accelerometer bias is therefore eq. 22's.
//   A placement tilt is indistinguishable from misalignment with six
//   positions: it enters M at first order and S only at second.
//
// The gyroscope's reference, ω_e sin ψ ≈ 5.7e-5 rad/s at 52°, is tiny: with
// a consumer gyro the standard errors of eqs. 25/27 are usually far larger
// than any real scale factor (the thesis found S_g of 1.9-18.9, table 5).
// Every value therefore carries its standard error, and
// gyro_scale_determinable() says whether it means anything.

#include <array>
#include <opencv2/core.hpp>

namespace firebot::calib {

// Mean and standard error of each axis of one sensor in each position, in
// the order x_up x_down y_up y_down z_up z_down.
struct SensorPositions {
  std::array<cv::Vec3d, 6> mean;
  std::array<cv::Vec3d, 6> se;
};

// Eqs. 22-27 for one sensor (22, 24, 26 with g_l; 23, 25, 27 with ω_e sin ψ).
struct ThesisSixPosition {
  cv::Vec3d bias, bias_se;            // eqs. 22 / 23
  cv::Vec3d scale, scale_se;          // S(i, i), eqs. 24 / 25
  cv::Matx33d misalignment, misalignment_se;  // M(i, j) indexed as eqs. 26 / 27 (zero diagonal)
};
ThesisSixPosition thesis_six_position(const SensorPositions& positions, double reference);

struct LeastSquaresSixPosition {
  cv::Matx33d T, T_se;  // I + S + M, row = measured axis, column = true axis
  cv::Vec3d bias, bias_se;
  double residual_rms = 0.0;  // [unit], over the 18 equations
};
LeastSquaresSixPosition least_squares_six_position(const SensorPositions& positions, double reference);

// Whether a scale factor with this standard error says anything: a real
// scale error is below ~1e-2, so a standard error above `limit` does not.
inline bool scale_determinable(double standard_error, double limit = 0.01) { return standard_error <= limit; }

}  // namespace firebot::calib
