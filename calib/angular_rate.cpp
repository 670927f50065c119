#include "calib/angular_rate.h"

#include <algorithm>
#include <cmath>

namespace firebot::calib {

std::optional<Eigen::Matrix3d> rate_matrix(const Eigen::Matrix3d& A, double dt, double max_angle_rad) {
  if (!(dt > 0) || !A.allFinite()) return std::nullopt;
  // Eq. 32; rounding can put the cosine a hair outside [-1, 1].
  const double cosine = std::clamp((A.trace() - 1.0) / 2.0, -1.0, 1.0);
  const double theta = std::acos(cosine);
  if (theta > max_angle_rad) return std::nullopt;
  // theta / sin(theta), with its series where both go to zero.
  const double ratio = theta < 1e-4 ? 1.0 + theta * theta / 6.0 : theta / std::sin(theta);
  return Eigen::Matrix3d((ratio / (2.0 * dt)) * (A - A.transpose()));  // eq. 30
}

Eigen::Vector3d rate_vector(const Eigen::Matrix3d& Omega) {
  // Eq. 33 with the thesis's 1-based (row, column): Omega(2,3) is (1, 2) here.
  return {-Omega(1, 2), Omega(0, 2), -Omega(0, 1)};
}

std::optional<Eigen::Vector3d> camera_rate(const Eigen::Matrix3d& R_wc_prev, const Eigen::Matrix3d& R_wc_next, double dt) {
  const auto Omega = rate_matrix(R_wc_prev.transpose() * R_wc_next, dt);
  if (!Omega) return std::nullopt;
  return rate_vector(*Omega);
}

}  // namespace firebot::calib
