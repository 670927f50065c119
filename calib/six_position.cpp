#include "calib/six_position.h"

#include <Eigen/Dense>
#include <cmath>

namespace firebot::calib {
namespace {

// Positions of axis i: up (p) and down (n).
std::size_t up(int i) { return static_cast<std::size_t>(2 * i); }
std::size_t down(int i) { return static_cast<std::size_t>(2 * i + 1); }

double hypot2(double a, double b) { return std::sqrt(a * a + b * b); }

}  // namespace

ThesisSixPosition thesis_six_position(const SensorPositions& s, double ref) {
  ThesisSixPosition r;
  for (int i = 0; i < 3; ++i) {
    const cv::Vec3d &p = s.mean[up(i)], &n = s.mean[down(i)];
    const cv::Vec3d &sp = s.se[up(i)], &sn = s.se[down(i)];
    r.bias[i] = (p[i] + n[i]) / 2.0;                      // eq. 22 / 23
    r.bias_se[i] = hypot2(sp[i], sn[i]) / 2.0;
    r.scale[i] = (p[i] - n[i] - 2.0 * ref) / (2.0 * ref);  // eq. 24 / 25
    r.scale_se[i] = hypot2(sp[i], sn[i]) / (2.0 * std::abs(ref));
    for (int j = 0; j < 3; ++j) {
      if (j == i) continue;  // M(i, i) = 0
      r.misalignment(i, j) = (p[j] - n[j]) / (2.0 * ref);  // eq. 26 / 27
      r.misalignment_se(i, j) = hypot2(sp[j], sn[j]) / (2.0 * std::abs(ref));
    }
  }
  return r;
}

LeastSquaresSixPosition least_squares_six_position(const SensorPositions& s, double ref) {
  LeastSquaresSixPosition r;
  double squared = 0.0;
  // Each measured axis (row of T and its bias) is its own 6 x 4 problem:
  // m_k(row) = ref T(row, :) u_k + b(row), u_k = ±e_i the nominal up axis.
  for (int row = 0; row < 3; ++row) {
    Eigen::Matrix<double, 6, 4> A = Eigen::Matrix<double, 6, 4>::Zero();
    Eigen::Matrix<double, 6, 1> y, w;
    for (int k = 0; k < 6; ++k) {
      A(k, k / 2) = (k % 2 == 0 ? 1.0 : -1.0) * ref;
      A(k, 3) = 1.0;
      y(k) = s.mean[static_cast<std::size_t>(k)][row];
      const double se = s.se[static_cast<std::size_t>(k)][row];
      w(k) = se > 0 ? 1.0 / (se * se) : 1.0;
    }
    const Eigen::Matrix4d normal = A.transpose() * w.asDiagonal() * A;
    const Eigen::Matrix4d covariance = normal.inverse();
    const Eigen::Vector4d x = covariance * (A.transpose() * w.asDiagonal() * y);
    for (int c = 0; c < 3; ++c) {
      r.T(row, c) = x(c);
      r.T_se(row, c) = std::sqrt(covariance(c, c));
    }
    r.bias[row] = x(3);
    r.bias_se[row] = std::sqrt(covariance(3, 3));
    squared += (A * x - y).squaredNorm();
  }
  r.residual_rms = std::sqrt(squared / 18.0);
  return r;
}

}  // namespace firebot::calib
