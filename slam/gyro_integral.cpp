#include "slam/gyro_integral.h"

#include <algorithm>

namespace firebot::slam {

GyroIntegral::GyroIntegral(const std::vector<ImuSample>& imu) : imu_(imu) {
  integral_.resize(imu.size(), Eigen::Vector3d::Zero());
  for (std::size_t i = 1; i < imu.size(); ++i) {
    const double h = ns_to_seconds(imu[i].t_ns - imu[i - 1].t_ns);
    integral_[i] = integral_[i - 1] + 0.5 * h * (rate(i - 1) + rate(i));
  }
}

bool GyroIntegral::covers(double t_s) const {
  return !imu_.empty() && t_s >= stamp(0) && t_s <= stamp(imu_.size() - 1);
}

Eigen::Vector3d GyroIntegral::at(double t_s) const {
  if (imu_.empty()) return Eigen::Vector3d::Zero();
  // Last sample at or before t.
  auto it = std::upper_bound(imu_.begin(), imu_.end(), t_s,
                             [](double t, const ImuSample& s) { return t < ns_to_seconds(s.t_ns); });
  std::size_t i = static_cast<std::size_t>(std::max<std::ptrdiff_t>(0, (it - imu_.begin()) - 1));
  if (i + 1 >= imu_.size()) return integral_.back();
  const double h = stamp(i + 1) - stamp(i), tau = t_s - stamp(i);
  const Eigen::Vector3d w0 = rate(i), w1 = rate(i + 1);
  return integral_[i] + w0 * tau + (w1 - w0) * (tau * tau / (2 * h));
}

double GyroIntegral::stamp(std::size_t i) const { return ns_to_seconds(imu_[i].t_ns); }

Eigen::Vector3d GyroIntegral::rate(std::size_t i) const { return {imu_[i].gyro[0], imu_[i].gyro[1], imu_[i].gyro[2]}; }

}  // namespace firebot::slam
