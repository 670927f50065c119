#include "slam/inertial_initialisation.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace firebot::slam {
namespace {

constexpr double kMaxFlipAngleDeg = 10.0;

Eigen::Vector3d vec(const cv::Vec3d& v) { return {v[0], v[1], v[2]}; }

// Samples in [t0, t1].
std::vector<const ImuSample*> samples_within(const std::vector<ImuSample>& imu, TimestampNs t0, TimestampNs t1) {
  std::vector<const ImuSample*> out;
  auto it = std::lower_bound(imu.begin(), imu.end(), t0, [](const ImuSample& s, TimestampNs t) { return s.t_ns < t; });
  for (; it != imu.end() && it->t_ns <= t1; ++it) out.push_back(&*it);
  return out;
}

// The orientation of the pose nearest in time.
const Eigen::Matrix3d& nearest_rotation(const std::vector<BodyPose>& poses, TimestampNs t) {
  auto it = std::lower_bound(poses.begin(), poses.end(), t, [](const BodyPose& p, TimestampNs x) { return p.t_ns < x; });
  if (it == poses.end()) return poses.back().R_wb;
  if (it != poses.begin() && (t - std::prev(it)->t_ns) < (it->t_ns - t)) --it;
  return it->R_wb;
}

}  // namespace

double gravity_specific_force_angle_deg(const Eigen::Vector3d& gravity_w, const std::vector<BodyPose>& poses,
                                        const std::vector<ImuSample>& imu) {
  if (poses.empty()) return 180.0;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const ImuSample* s : samples_within(imu, poses.front().t_ns, poses.back().t_ns))
    mean += nearest_rotation(poses, s->t_ns) * vec(s->accel);
  if (mean.norm() == 0 || gravity_w.norm() == 0) return 180.0;
  const double c = std::clamp((-mean).normalized().dot(gravity_w.normalized()), -1.0, 1.0);
  return std::acos(c) * 180.0 / M_PI;
}

InertialInitialisation initialise_at_rest(const std::vector<BodyPose>& poses, const std::vector<ImuSample>& imu) {
  InertialInitialisation r;
  r.mode = "stationary";
  if (poses.size() < 2) {
    r.reason = "fewer than two poses at rest";
    return r;
  }
  const auto samples = samples_within(imu, poses.front().t_ns, poses.back().t_ns);
  if (samples.size() < 10) {
    r.reason = "fewer than 10 IMU samples over the rest (" + std::to_string(samples.size()) + ")";
    return r;
  }
  Eigen::Vector3d gyro = Eigen::Vector3d::Zero(), accel = Eigen::Vector3d::Zero();
  for (const ImuSample* s : samples) {
    gyro += vec(s->gyro);
    accel += vec(s->accel);
  }
  gyro /= static_cast<double>(samples.size());
  accel /= static_cast<double>(samples.size());
  if (accel.norm() < 0.5 * kStandardGravity || accel.norm() > 1.5 * kStandardGravity) {
    r.reason = "the mean acceleration at rest is " + std::to_string(accel.norm()) +
               " m/s^2, not gravity's 9.81 (wrong units or a broken accelerometer?)";
    return r;
  }
  // At rest the accelerometer measures -g: gravity is the mean's opposite,
  // and only the bias component along it is observable (|f| - g).
  const Eigen::Vector3d up_b = accel.normalized();
  const Eigen::Matrix3d& R_wb = poses[poses.size() / 2].R_wb;
  r.gravity_w = -kStandardGravity * (R_wb * up_b);
  r.bias.gyro = gyro;
  r.bias.accel = accel - kStandardGravity * up_b;
  r.velocities.assign(poses.size(), Eigen::Vector3d::Zero());
  r.gravity_vs_specific_force_deg = gravity_specific_force_angle_deg(r.gravity_w, poses, imu);
  r.ok = true;
  return r;
}

Eigen::Vector3d gyro_bias_from_rotations(const std::vector<BodyPose>& poses, const std::vector<ImuSample>& imu,
                                         const ImuNoise& noise) {
  ImuBias bias;
  for (int iteration = 0; iteration < 5; ++iteration) {
    Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
    Eigen::Vector3d b = Eigen::Vector3d::Zero();
    for (std::size_t k = 1; k < poses.size(); ++k) {
      const Preintegration pim = preintegrate(imu, poses[k - 1].t_ns, poses[k].t_ns, bias, noise);
      // R_i^T R_j = dR Exp(J dbg): the residual rotation is J dbg.
      const Eigen::Vector3d r = log_so3(pim.delta_R().transpose() * poses[k - 1].R_wb.transpose() * poses[k].R_wb);
      const Eigen::Matrix3d J = pim.dR_dbg();
      H += J.transpose() * J;
      b += J.transpose() * r;
    }
    if (H.determinant() <= 0) break;
    const Eigen::Vector3d step = H.ldlt().solve(b);
    bias.gyro += step;
    if (step.norm() < 1e-8) break;
  }
  return bias.gyro;
}

namespace {

// Weighted linear least squares for velocities (3 per pose), then gravity
// (3, unless given), then the accelerometer bias (3).
struct LinearInit {
  std::vector<Eigen::Vector3d> velocities;
  Eigen::Vector3d gravity, accel_bias;
};

LinearInit solve_linear(const std::vector<BodyPose>& poses, const std::vector<Preintegration>& pims,
                        const MovingInitOptions& options, const Eigen::Vector3d* fixed_gravity,
                        const Eigen::Vector3d* planar_up) {
  const int n = static_cast<int>(poses.size());
  const int gravity_cols = fixed_gravity ? 0 : 3;
  const int g0 = 3 * n, b0 = 3 * n + gravity_cols, cols = b0 + 3;
  const int rows = 6 * (n - 1) + 3 + (planar_up ? n : 0);
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(rows, cols);
  Eigen::VectorXd y = Eigen::VectorXd::Zero(rows);
  int row = 0;
  const double w_p = 1.0 / (options.position_noise_m * std::sqrt(2.0));
  for (int k = 0; k + 1 < n; ++k) {
    const Preintegration& pim = pims[static_cast<std::size_t>(k)];
    const Eigen::Matrix3d& R = poses[static_cast<std::size_t>(k)].R_wb;
    const double dt = pim.dt();
    const double sigma_v = std::max(1e-3, std::sqrt(pim.covariance().block<3, 3>(3, 3).trace() / 3.0));
    const double w_v = 1.0 / sigma_v;
    const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
    // v_j - v_i - g dt - R dV/dba ba = R dV
    A.block<3, 3>(row, 3 * (k + 1)) = w_v * I;
    A.block<3, 3>(row, 3 * k) = -w_v * I;
    Eigen::Vector3d rhs = R * pim.delta_V();
    if (fixed_gravity) rhs += *fixed_gravity * dt;
    else A.block<3, 3>(row, g0) = -w_v * dt * I;
    A.block<3, 3>(row, b0) = -w_v * R * pim.dV_dba();
    y.segment<3>(row) = w_v * rhs;
    row += 3;
    // v_i dt + 1/2 g dt^2 + R dP/dba ba = p_j - p_i - R dP
    A.block<3, 3>(row, 3 * k) = w_p * dt * I;
    rhs = poses[static_cast<std::size_t>(k + 1)].p_wb - poses[static_cast<std::size_t>(k)].p_wb - R * pim.delta_P();
    if (fixed_gravity) rhs -= 0.5 * dt * dt * *fixed_gravity;
    else A.block<3, 3>(row, g0) = w_p * 0.5 * dt * dt * I;
    A.block<3, 3>(row, b0) = w_p * R * pim.dP_dba();
    y.segment<3>(row) = w_p * rhs;
    row += 3;
  }
  A.block<3, 3>(row, b0) = Eigen::Matrix3d::Identity() / options.accel_bias_prior;  // bias ~ 0
  row += 3;
  if (planar_up)
    for (int k = 0; k < n; ++k, ++row) A.block<1, 3>(row, 3 * k) = planar_up->transpose() / options.planar_velocity_prior;
  const Eigen::VectorXd x = A.colPivHouseholderQr().solve(y);
  LinearInit out;
  for (int k = 0; k < n; ++k) out.velocities.push_back(x.segment<3>(3 * k));
  out.gravity = fixed_gravity ? *fixed_gravity : Eigen::Vector3d(x.segment<3>(g0));
  out.accel_bias = x.segment<3>(b0);
  return out;
}

}  // namespace

InertialInitialisation initialise_moving(const std::vector<BodyPose>& poses, const std::vector<ImuSample>& imu,
                                         const ImuNoise& noise, const MovingInitOptions& options) {
  InertialInitialisation r;
  r.mode = "moving";
  if (poses.size() < 4) {
    r.reason = "fewer than four poses (" + std::to_string(poses.size()) + ")";
    return r;
  }
  try {
    r.bias.gyro = gyro_bias_from_rotations(poses, imu, noise);
    ImuBias at_gyro;
    at_gyro.gyro = r.bias.gyro;
    std::vector<Preintegration> pims;
    for (std::size_t k = 1; k < poses.size(); ++k) pims.push_back(preintegrate(imu, poses[k - 1].t_ns, poses[k].t_ns, at_gyro, noise));
    // Free gravity first, then |g| fixed and the planar prior about it.
    const LinearInit free = solve_linear(poses, pims, options, nullptr, nullptr);
    if (!free.gravity.allFinite() || free.gravity.norm() < 0.5 * kStandardGravity || free.gravity.norm() > 1.5 * kStandardGravity) {
      r.reason = "the gravity solved for has |g| = " + std::to_string(free.gravity.norm()) + " m/s^2";
      return r;
    }
    const Eigen::Vector3d g = kStandardGravity * free.gravity.normalized();
    const Eigen::Vector3d up = -g.normalized();
    const LinearInit fixed = solve_linear(poses, pims, options, &g, &up);
    r.gravity_w = g;
    r.bias.accel = fixed.accel_bias;
    r.velocities = fixed.velocities;
  } catch (const std::exception& e) {
    r.reason = e.what();
    return r;
  }
  r.gravity_vs_specific_force_deg = gravity_specific_force_angle_deg(r.gravity_w, poses, imu);
  if (!(r.gravity_vs_specific_force_deg <= kMaxFlipAngleDeg)) {
    r.reason = "gravity disagrees with the mean specific force by " + std::to_string(r.gravity_vs_specific_force_deg) + " deg";
    return r;
  }
  r.ok = true;
  return r;
}

}  // namespace firebot::slam
