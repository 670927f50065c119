#include "slam/imu_health.h"

#include <algorithm>
#include <cmath>

namespace firebot::slam {
namespace {

// Per-pose rotation noise of stereo tracking: about a tenth of a pixel over
// a few hundred pixels of focal length, spread over the image.
constexpr double kVisualRotationNoiseRad = 0.002;
const char* kAxis[3] = {"x", "y", "z"};

// The pose nearest to time t.
const BodyPose& nearest(const std::deque<BodyPose>& poses, double t_s) {
  const BodyPose* best = &poses.front();
  for (const BodyPose& p : poses)
    if (std::abs(ns_to_seconds(p.t_ns) - t_s) < std::abs(ns_to_seconds(best->t_ns) - t_s)) best = &p;
  return *best;
}

}  // namespace

Json to_json(const ImuFault& f) {
  return {{"t_s", f.t_s},     {"sensor", f.sensor}, {"axis", f.axis >= 0 ? kAxis[f.axis] : "-"},
          {"kind", f.kind},   {"value", f.value},   {"limit", f.limit},
          {"message", f.message}};
}

BiasResidual bias_residual(const BodyPose& i, const BodyPose& m, const BodyPose& j, const std::vector<ImuSample>& imu,
                           const Eigen::Vector3d& g, const ImuBias& bias, const ImuNoise& noise, double position_noise_m) {
  const Preintegration a = preintegrate(imu, i.t_ns, m.t_ns, bias, noise);
  const Preintegration b = preintegrate(imu, m.t_ns, j.t_ns, bias, noise);
  const double dt1 = a.dt(), dt2 = b.dt();
  const Eigen::Vector3d e = (j.p_wb - m.p_wb) - dt2 / dt1 * (m.p_wb - i.p_wb - 0.5 * g * dt1 * dt1 - i.R_wb * a.delta_P()) -
                            dt2 * (g * dt1 + i.R_wb * a.delta_V()) - 0.5 * g * dt2 * dt2 - m.R_wb * b.delta_P();
  const double gain = 0.5 * dt2 * (dt1 + dt2);
  BiasResidual r;
  r.accel = -m.R_wb.transpose() * e / gain;
  const double ratio = dt2 / dt1;
  const double visual = position_noise_m * std::sqrt(1 + (1 + ratio) * (1 + ratio) + ratio * ratio) / gain;
  // The preintegration's own noise: dP of both halves and dV of the first.
  const double imu_part =
      std::sqrt(a.covariance().block<3, 3>(6, 6).trace() / 3 * ratio * ratio + b.covariance().block<3, 3>(6, 6).trace() / 3 +
                a.covariance().block<3, 3>(3, 3).trace() / 3 * dt2 * dt2) / gain;
  r.accel_sigma.setConstant(std::hypot(visual, imu_part));

  // Gyro: the rotation from i to j; a bias error db turns it by about -db dt.
  // (the two halves' rotations compose: no third integration)
  const double dt = dt1 + dt2;
  const Eigen::Vector3d rot = log_so3((a.delta_R() * b.delta_R()).transpose() * i.R_wb.transpose() * j.R_wb);
  r.gyro = -rot / dt;
  const double gyro_sigma =
      std::hypot(std::sqrt(2.0) * kVisualRotationNoiseRad / dt, noise.gyro_noise_density / std::sqrt(dt));
  r.gyro_sigma.setConstant(gyro_sigma);
  return r;
}

ImuHealthGuard::ImuHealthGuard(const ImuParams& params, const ImuNoise& noise, double rate_hz, const ImuBias& initial_bias,
                               double initial_accel_sigma)
    : params_(params), noise_(noise), rate_hz_(rate_hz), bias_(initial_bias) {
  accel_var_.setConstant(initial_accel_sigma * initial_accel_sigma);
  gyro_var_.setConstant(1e-6);  // the initialisation measured it over its whole window
}

std::optional<ImuFault> ImuHealthGuard::residual_test(double now_s, const std::deque<BodyPose>& poses,
                                                      const std::vector<ImuSample>& imu, const Eigen::Vector3d& g) {
  const double span = params_.health_window_s;
  if (poses.size() < 3 || now_s - last_residual_s_ < span) return std::nullopt;
  const BodyPose& j = poses.back();
  const double tj = ns_to_seconds(j.t_ns);
  if (tj - ns_to_seconds(poses.front().t_ns) < 2 * span * 0.9) return std::nullopt;
  const BodyPose& m = nearest(poses, tj - span);
  const BodyPose& i = nearest(poses, tj - 2 * span);
  if (!(m.t_ns > i.t_ns && j.t_ns > m.t_ns)) return std::nullopt;
  last_residual_s_ = now_s;
  const BiasResidual r = bias_residual(i, m, j, imu, g, bias_, noise_, params_.visual_position_noise_m);
  ran_ = true;
  ++tests_;
  const double dt = 2 * span;
  std::optional<ImuFault> fault;
  // One Kalman step per axis: bias error measured as r with variance sigma^2.
  auto step = [&](const char* sensor, Eigen::Vector3d& bias, Eigen::Vector3d& var, const Eigen::Vector3d& z,
                  const Eigen::Vector3d& sigma, double random_walk, double max_bias) {
    for (int a = 0; a < 3; ++a) {
      var[a] += random_walk * random_walk * dt;
      const double s = var[a] + sigma[a] * sigma[a];
      const double innovation_sigma = std::abs(z[a]) / std::sqrt(s);
      worst_innovation_sigma_ = std::max(worst_innovation_sigma_, innovation_sigma);
      if (innovation_sigma > params_.health_sigma && !fault)
        fault = ImuFault{now_s, sensor, a, "bias_jump", innovation_sigma, params_.health_sigma,
                         std::string(sensor) + " " + kAxis[a] + ": the motion misfit is " + std::to_string(innovation_sigma) +
                             " sigma (its bias moves faster than its random walk allows)"};
      const double k = var[a] / s;
      bias[a] += k * z[a];
      var[a] *= 1 - k;
      if (std::abs(bias[a]) > max_bias && !fault)
        fault = ImuFault{now_s, sensor, a, "bias_limit", std::abs(bias[a]), max_bias,
                         std::string(sensor) + " " + kAxis[a] + ": bias " + std::to_string(bias[a]) + " beyond " +
                             std::to_string(max_bias)};
    }
  };
  step("accelerometer", bias_.accel, accel_var_, r.accel, r.accel_sigma, noise_.accel_random_walk, params_.health_max_accel_bias);
  step("gyroscope", bias_.gyro, gyro_var_, r.gyro, r.gyro_sigma, noise_.gyro_random_walk, params_.health_max_gyro_bias);
  return fault;
}

std::optional<ImuFault> ImuHealthGuard::signal_test(double now_s, const std::vector<ImuSample>& imu) {
  const double span = params_.health_window_s;
  if (now_s - last_signal_s_ < span) return std::nullopt;
  last_signal_s_ = now_s;
  ran_ = true;
  const TimestampNs end = static_cast<TimestampNs>(std::llround(now_s * 1e9));
  const TimestampNs begin = end - static_cast<TimestampNs>(std::llround(span * 1e9));
  auto first = std::lower_bound(imu.begin(), imu.end(), begin, [](const ImuSample& s, TimestampNs t) { return s.t_ns < t; });
  auto last = std::upper_bound(imu.begin(), imu.end(), end, [](TimestampNs t, const ImuSample& s) { return t < s.t_ns; });
  const auto n = last - first;
  if (n < 20) return std::nullopt;
  for (int sensor = 0; sensor < 2; ++sensor) {
    const double density = sensor == 0 ? noise_.accel_noise_density : noise_.gyro_noise_density;
    if (!(density > 0)) continue;
    const double model = density * std::sqrt(rate_hz_);
    Eigen::Vector3d ratio, repeated;
    for (int a = 0; a < 3; ++a) {
      double sum = 0;
      int same = 0;
      for (auto it = first + 1; it + 1 < last; ++it) {
        const auto value = [&](decltype(it) s) { return sensor == 0 ? s->accel[a] : s->gyro[a]; };
        const double d2 = value(it + 1) - 2 * value(it) + value(it - 1);
        sum += d2 * d2;
        same += value(it) == value(it - 1) ? 1 : 0;
      }
      ratio[a] = std::sqrt(sum / static_cast<double>(n - 2) / 6.0) / model;
      repeated[a] = static_cast<double>(same) / static_cast<double>(n - 2);
    }
    const char* name = sensor == 0 ? "accelerometer" : "gyroscope";
    for (int a = 0; a < 3; ++a) {
      if (sensor == 0) worst_noise_ratio_[a] = std::max(worst_noise_ratio_[a], ratio[a]);
      if (repeated[a] > 0.5)
        return ImuFault{now_s, name, a, "stuck", repeated[a], 0.5,
                        std::string(name) + " " + kAxis[a] + ": " + std::to_string(static_cast<int>(100 * repeated[a])) +
                            " % of its readings repeat exactly (stuck or clipped at saturation)"};
      const double others = std::min(ratio[(a + 1) % 3], ratio[(a + 2) % 3]);
      if (ratio[a] > params_.health_noise_ratio * std::max(1.0, others))
        return ImuFault{now_s, name, a, "noise", ratio[a], params_.health_noise_ratio,
                        std::string(name) + " " + kAxis[a] + ": white noise " + std::to_string(ratio[a]) +
                            " times its density, the other axes " + std::to_string(others) + " times"};
    }
  }
  return std::nullopt;
}

std::optional<ImuFault> ImuHealthGuard::update(double now_s, const std::deque<BodyPose>& poses,
                                               const std::vector<ImuSample>& imu, const Eigen::Vector3d& g) {
  if (flagged_) return std::nullopt;
  // Each test keeps its own verdict until it runs again, so one test passing
  // never clears the other's pending fault.
  ran_ = false;
  std::optional<ImuFault> fault = signal_test(now_s, imu);
  if (ran_) signal_pending_ = fault;
  ran_ = false;
  try {
    fault = residual_test(now_s, poses, imu, g);
    if (ran_) residual_pending_ = fault;
  } catch (const std::exception&) {
    // An IMU gap inside the window: no test this time (the gap is reported elsewhere).
  }
  const std::optional<ImuFault>& pending = signal_pending_ ? signal_pending_ : residual_pending_;
  if (!pending) {
    fault_since_s_.reset();
    return std::nullopt;
  }
  if (!fault_since_s_) fault_since_s_ = now_s;
  if (now_s - *fault_since_s_ < params_.health_flag_after_s) return std::nullopt;
  flagged_ = pending;
  flagged_->t_s = now_s;
  return flagged_;
}

Json ImuHealthGuard::report() const {
  Json j = {{"healthy", !flagged_},
            {"tests", tests_},
            {"worst_innovation_sigma", worst_innovation_sigma_},
            {"worst_accel_noise_ratio", {worst_noise_ratio_[0], worst_noise_ratio_[1], worst_noise_ratio_[2]}},
            {"accel_bias", {bias_.accel[0], bias_.accel[1], bias_.accel[2]}},
            {"gyro_bias", {bias_.gyro[0], bias_.gyro[1], bias_.gyro[2]}}};
  if (flagged_) j["fault"] = to_json(*flagged_);
  return j;
}

}  // namespace firebot::slam
