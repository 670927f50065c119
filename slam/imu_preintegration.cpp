#include "slam/imu_preintegration.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <Eigen/Geometry>

#include "core/error.h"
#include "slam/so3_jacobians.h"

namespace firebot::slam {

ImuNoise noise_of(const ImuModel& model) {
  ImuNoise n;
  n.gyro_noise_density = model.gyroscope_noise_density;
  n.accel_noise_density = model.accelerometer_noise_density;
  n.gyro_random_walk = model.gyroscope_random_walk;
  n.accel_random_walk = model.accelerometer_random_walk;
  return n;
}


namespace {

Eigen::Vector3d to_eigen(const cv::Vec3d& v) { return {v[0], v[1], v[2]}; }

// A product of thousands of rotations drifts off SO(3) by rounding.
Eigen::Matrix3d orthonormalised(const Eigen::Matrix3d& R) {
  return Eigen::Quaterniond(R).normalized().toRotationMatrix();
}

}  // namespace

Preintegration::Preintegration(const ImuBias& linearisation_bias, const ImuNoise& noise)
    : bias_(linearisation_bias), noise_(noise) {}

// The step, with the readings corrected by the linearisation bias:
//   w = (gyro0 + gyro1) / 2,  E = Exp(w dt),  R1 = R0 E,
//   a = (R0 accel0 + R1 accel1) / 2,  P += V dt + a dt^2 / 2,  V += a dt.
// Its exact linearisation gives both the error propagation (A, B below) and
// the bias Jacobians, so the first-order bias correction matches the
// re-integration to second order. Inputs of B: the gyro error (3) and one
// accelerometer error shared by both ends (3).
void Preintegration::integrate(const Eigen::Vector3d& gyro0, const Eigen::Vector3d& accel0,
                               const Eigen::Vector3d& gyro1, const Eigen::Vector3d& accel1, double dt) {
  if (!(dt > 0) || !std::isfinite(dt))
    throw Error("IMU preintegration: step of " + std::to_string(dt) + " s (must be positive and finite)");
  const Eigen::Vector3d w = 0.5 * (gyro0 + gyro1) - bias_.gyro;
  const Eigen::Vector3d a0 = accel0 - bias_.accel, a1 = accel1 - bias_.accel;
  const Eigen::Vector3d angle = w * dt;
  const Eigen::Matrix3d E = exp_so3(angle);
  const Eigen::Matrix3d Jr = right_jacobian_so3(angle);
  const Eigen::Matrix3d R0 = dR_, R1 = dR_ * E;
  const Eigen::Vector3d a = 0.5 * (R0 * a0 + R1 * a1);

  // d a / d(rotation error at the start): both ends' rotations depend on it.
  const Eigen::Matrix3d M = -0.5 * (R0 * skew(a0) + R1 * skew(a1) * E.transpose());
  Matrix9d A = Matrix9d::Identity();
  A.block<3, 3>(0, 0) = E.transpose();
  A.block<3, 3>(3, 0) = M * dt;
  A.block<3, 3>(6, 0) = 0.5 * M * dt * dt;
  A.block<3, 3>(6, 3) = Eigen::Matrix3d::Identity() * dt;

  // Only the end's rotation depends on the gyro error: through Jr dt.
  const Eigen::Matrix3d da_dgyro = -0.5 * R1 * skew(a1) * Jr * dt;
  const Eigen::Matrix3d da_daccel = 0.5 * (R0 + R1);
  Eigen::Matrix<double, 9, 6> B;
  B.block<3, 3>(0, 0) = Jr * dt;
  B.block<3, 3>(0, 3).setZero();
  B.block<3, 3>(3, 0) = da_dgyro * dt;
  B.block<3, 3>(3, 3) = da_daccel * dt;
  B.block<3, 3>(6, 0) = 0.5 * da_dgyro * dt * dt;
  B.block<3, 3>(6, 3) = 0.5 * da_daccel * dt * dt;

  // A bias increment is a measurement error of the opposite sign.
  bias_jacobian_ = A * bias_jacobian_ - B;

  const double gyro_var = noise_.gyro_noise_density * noise_.gyro_noise_density / dt;
  const double accel_var = noise_.accel_noise_density * noise_.accel_noise_density / dt;
  Eigen::Matrix<double, 6, 1> q;
  q << gyro_var, gyro_var, gyro_var, accel_var, accel_var, accel_var;
  covariance_ = A * covariance_ * A.transpose() + B * q.asDiagonal() * B.transpose();
  // Keep it exactly symmetric: rounding would slowly skew it over thousands of steps.
  covariance_ = 0.5 * (covariance_ + covariance_.transpose()).eval();

  dP_ += dV_ * dt + 0.5 * a * dt * dt;
  dV_ += a * dt;
  dR_ = orthonormalised(R1);
  dt_ += dt;
  ++steps_;
}

Eigen::Matrix3d Preintegration::corrected_delta_R(const ImuBias& b) const {
  return dR_ * exp_so3(dR_dbg() * (b.gyro - bias_.gyro));
}

Eigen::Vector3d Preintegration::corrected_delta_V(const ImuBias& b) const {
  return dV_ + dV_dbg() * (b.gyro - bias_.gyro) + dV_dba() * (b.accel - bias_.accel);
}

Eigen::Vector3d Preintegration::corrected_delta_P(const ImuBias& b) const {
  return dP_ + dP_dbg() * (b.gyro - bias_.gyro) + dP_dba() * (b.accel - bias_.accel);
}

Matrix6d Preintegration::bias_walk_covariance() const {
  const double g = noise_.gyro_random_walk * noise_.gyro_random_walk * dt_;
  const double a = noise_.accel_random_walk * noise_.accel_random_walk * dt_;
  Eigen::Matrix<double, 6, 1> d;
  d << g, g, g, a, a, a;
  return d.asDiagonal();
}

// ---- over a sample sequence ----------------------------------------------------

namespace {

std::string interval_name(TimestampNs t0_ns, TimestampNs t1_ns) {
  return "IMU preintegration over [" + std::to_string(t0_ns) + ", " + std::to_string(t1_ns) + "] ns";
}

// Seconds from a to b (b >= a) without overflowing the nanosecond difference.
double seconds_between(TimestampNs a, TimestampNs b) {
  TimestampNs diff = 0;
  if (__builtin_sub_overflow(b, a, &diff)) return static_cast<double>(b) * 1e-9 - static_cast<double>(a) * 1e-9;
  return ns_to_seconds(diff);
}

// A reading at time t between two samples (t within [a.t_ns, b.t_ns]).
struct Reading {
  TimestampNs t_ns = 0;
  Eigen::Vector3d gyro, accel;
};

Reading interpolate(const ImuSample& a, const ImuSample& b, TimestampNs t_ns) {
  const double span = seconds_between(a.t_ns, b.t_ns);
  const double s = span > 0 ? seconds_between(a.t_ns, t_ns) / span : 0.0;
  Reading r;
  r.t_ns = t_ns;
  r.gyro = (1 - s) * to_eigen(a.gyro) + s * to_eigen(b.gyro);
  r.accel = (1 - s) * to_eigen(a.accel) + s * to_eigen(b.accel);
  return r;
}

Reading reading(const ImuSample& s) { return {s.t_ns, to_eigen(s.gyro), to_eigen(s.accel)}; }

// The readings that cover [t0, t1]: the interpolated ends and every sample strictly inside.
std::vector<Reading> readings_over(const std::vector<ImuSample>& samples, TimestampNs t0_ns, TimestampNs t1_ns,
                                   double max_gap_s) {
  const std::string name = interval_name(t0_ns, t1_ns);
  if (samples.empty()) throw Error(name + ": no IMU samples");
  if (t1_ns <= t0_ns) throw Error(name + ": the interval is empty or reversed");
  const auto by_time = [](const ImuSample& s, TimestampNs t) { return s.t_ns < t; };
  // first: the last sample at or before t0; last: the first sample at or after t1.
  const auto after_t0 = std::upper_bound(samples.begin(), samples.end(), t0_ns,
                                         [](TimestampNs t, const ImuSample& s) { return t < s.t_ns; });
  if (after_t0 == samples.begin())
    throw Error(name + ": no IMU sample at or before the start (the first is at " +
                std::to_string(samples.front().t_ns) + " ns)");
  const auto last = std::lower_bound(samples.begin(), samples.end(), t1_ns, by_time);
  if (last == samples.end())
    throw Error(name + ": no IMU sample at or after the end (the last is at " + std::to_string(samples.back().t_ns) +
                " ns)");
  const auto first = after_t0 - 1;
  for (auto it = first; it != last; ++it) {
    const double gap = seconds_between(it->t_ns, (it + 1)->t_ns);
    if (gap > max_gap_s)
      throw Error(name + ": gap of " + std::to_string(gap) + " s in the IMU samples between " +
                  std::to_string(it->t_ns) + " and " + std::to_string((it + 1)->t_ns) + " ns (more than " +
                  std::to_string(max_gap_s) + " s)");
  }
  std::vector<Reading> out;
  // after_t0 <= last since t1 > t0, so both ends have a sample on either side.
  out.push_back(interpolate(*first, *after_t0, t0_ns));
  for (auto it = after_t0; it != last; ++it) out.push_back(reading(*it));
  out.push_back(interpolate(*(last - 1), *last, t1_ns));
  return out;
}

}  // namespace

Preintegration preintegrate(const std::vector<ImuSample>& samples, TimestampNs t0_ns, TimestampNs t1_ns,
                            const ImuBias& bias, const ImuNoise& noise, double max_gap_s) {
  const std::vector<Reading> readings = readings_over(samples, t0_ns, t1_ns, max_gap_s);
  Preintegration pim(bias, noise);
  for (std::size_t k = 0; k + 1 < readings.size(); ++k) {
    const Reading& r0 = readings[k];
    const Reading& r1 = readings[k + 1];
    const double dt = seconds_between(r0.t_ns, r1.t_ns);
    if (dt > 0) pim.integrate(r0.gyro, r0.accel, r1.gyro, r1.accel, dt);
  }
  return pim;
}

NavState predict(const NavState& state, const Preintegration& pim, const Eigen::Vector3d& gravity_w,
                 const ImuBias& bias) {
  const double dt = pim.dt();
  NavState out;
  out.R_wb = state.R_wb * pim.corrected_delta_R(bias);
  out.v_wb = state.v_wb + gravity_w * dt + state.R_wb * pim.corrected_delta_V(bias);
  out.p_wb = state.p_wb + state.v_wb * dt + 0.5 * gravity_w * dt * dt + state.R_wb * pim.corrected_delta_P(bias);
  return out;
}

}  // namespace firebot::slam
