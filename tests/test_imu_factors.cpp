// The inertial Ceres factors (slam/imu_factors.h): analytic Jacobians against
// central differences in the tangent space at a random state with a
// non-identity camera-IMU transform, a zero residual at the true state of a
// simulated motion, and a small problem that recovers a known IMU bias.

// slam/ceres_factors.h includes Ceres and glog, whose CHECK clashes with
// Catch's: it comes first and its CHECK is dropped (tests/test_slam_optimizer.cpp).
#include "slam/ceres_factors.h"  // first: glog's CHECK, then Catch's
#undef CHECK
#include "slam/factor_jacobian_check.h"
#include "slam/imu_factors.h"

#include <array>
#include <catch2/catch.hpp>
#include <random>
#include <vector>

#include "core/error.h"
#include "slam/optimizer.h"
#include "tests/imu_fixtures.h"
#include "tests/slam_fixtures.h"

namespace firebot::slam {
namespace {

using testing::euroc_noise;
using testing::kGravity;
using testing::seconds_to_ns;
using testing::SyntheticMotion;
using testing::uniform;

// Camera <- body: a rotated and offset IMU, as on a real rig.
Pose camera_from_body() {
  Pose T = Pose::Identity();
  T.linear() = exp_so3(Eigen::Vector3d(1.2, -0.3, 0.5));
  T.translation() = Eigen::Vector3d(0.05, -0.12, 0.03);
  return T;
}

Eigen::Vector3d random_vector(std::mt19937_64& rng, double scale) {
  return Eigen::Vector3d(uniform(rng, -1, 1), uniform(rng, -1, 1), uniform(rng, -1, 1)) * scale;
}

NavState perturbed(const NavState& s, std::mt19937_64& rng) {
  NavState out = s;
  out.R_wb = s.R_wb * exp_so3(random_vector(rng, 0.2));
  out.p_wb += random_vector(rng, 0.3);
  out.v_wb += random_vector(rng, 0.3);
  return out;
}

void expect_jacobians_match(const std::vector<BlockJacobianCheck>& checks, const std::vector<BlockKind>& kinds) {
  for (std::size_t k = 0; k < checks.size(); ++k) {
    INFO("block " << k << ": max error " << checks[k].max_abs_error << ", max |J| " << checks[k].max_abs_jacobian);
    CHECK(checks[k].relative_error() < 1e-8);
    if (kinds[k] == BlockKind::pose) CHECK(checks[k].seventh_column_zero);
  }
}

// ---- Jacobians -------------------------------------------------------------------

TEST_CASE("inertial factor: analytic Jacobians agree with numeric ones in the tangent space", "[slam][imu]") {
  SyntheticMotion motion;
  const std::vector<ImuSample> samples = motion.samples(1.0, 200);
  ImuBias linearisation;
  linearisation.gyro = Eigen::Vector3d(0.01, -0.02, 0.005);
  linearisation.accel = Eigen::Vector3d(0.1, 0.2, -0.1);
  const Preintegration pim = preintegrate(samples, seconds_to_ns(0.1), seconds_to_ns(0.8), linearisation, euroc_noise());
  const Pose T_cb = camera_from_body();
  const InertialFactor factor(pim, T_cb, kGravity);

  std::mt19937_64 rng(7);
  for (int trial = 0; trial < 5; ++trial) {
    // A random state away from the truth, and a bias away from the linearisation point.
    const NavState si = perturbed(motion.state(0.1), rng), sj = perturbed(motion.state(0.8), rng);
    ImuBias bi = linearisation, bj;
    bi.gyro += random_vector(rng, 0.02);
    bi.accel += random_vector(rng, 0.2);
    bj.gyro = random_vector(rng, 0.02);
    double pose_i[7], vel_i[3], bias_i[6], pose_j[7], vel_j[3], bias_j[6];
    pose_to_array(camera_pose(si, T_cb), pose_i);
    pose_to_array(camera_pose(sj, T_cb), pose_j);
    for (int d = 0; d < 3; ++d) {
      vel_i[d] = si.v_wb[d];
      vel_j[d] = sj.v_wb[d];
    }
    bias_to_array(bi, bias_i);
    bias_to_array(bj, bias_j);
    const std::vector<BlockKind> kinds = {BlockKind::pose, BlockKind::euclidean, BlockKind::euclidean,
                                          BlockKind::pose, BlockKind::euclidean, BlockKind::euclidean};
    const auto checks = check_tangent_jacobians(factor, {pose_i, vel_i, bias_i, pose_j, vel_j, bias_j}, kinds);
    expect_jacobians_match(checks, kinds);
    CHECK(checks[5].max_abs_jacobian == 0.0);  // bias_j enters through the walk factor only
    CHECK(checks[0].max_abs_jacobian > 1.0);   // a real check, not 0 == 0
  }
}

TEST_CASE("bias walk and prior factors: analytic Jacobians agree with numeric ones", "[slam][imu]") {
  Preintegration pim({}, euroc_noise());
  pim.integrate(Eigen::Vector3d::Zero(), -kGravity, Eigen::Vector3d::Zero(), -kGravity, 0.25);
  const BiasWalkFactor walk(pim.bias_walk_covariance());
  const double bi[6] = {0.01, -0.02, 0.03, 0.1, -0.2, 0.05}, bj[6] = {0.012, -0.018, 0.031, 0.12, -0.19, 0.04};
  const std::vector<BlockKind> two = {BlockKind::euclidean, BlockKind::euclidean};
  expect_jacobians_match(check_tangent_jacobians(walk, {bi, bj}, two), two);
  // r = S (b_j - b_i) with S = diag(1 / (rw sqrt(dt))).
  double r[6];
  const double* blocks[2] = {bi, bj};
  walk.Evaluate(blocks, r, nullptr);
  const double sg = euroc_noise().gyro_random_walk * std::sqrt(0.25);
  const double sa = euroc_noise().accel_random_walk * std::sqrt(0.25);
  CHECK(std::abs(r[0]) == Approx(std::abs(bj[0] - bi[0]) / sg));
  CHECK(std::abs(r[4]) == Approx(std::abs(bj[4] - bi[4]) / sa));

  const BiasPriorFactor bias_prior(bias_from_array(bi), Matrix6d::Identity() * 1e-4);
  const std::vector<BlockKind> one = {BlockKind::euclidean};
  expect_jacobians_match(check_tangent_jacobians(bias_prior, {bj}, one), one);
  const VelocityPriorFactor velocity_prior(Eigen::Vector3d(1, 2, 3), Eigen::Matrix3d::Identity() * 0.01);
  const double v[3] = {1.5, 1.0, 3.2};
  expect_jacobians_match(check_tangent_jacobians(velocity_prior, {v}, one), one);
}

TEST_CASE("imu factors: a zero covariance is an error, not a NaN", "[slam][imu]") {
  Preintegration pim({}, ImuNoise{});
  pim.integrate(Eigen::Vector3d::Zero(), -kGravity, Eigen::Vector3d::Zero(), -kGravity, 0.1);
  CHECK_THROWS_AS(InertialFactor(pim, Pose::Identity(), kGravity), Error);
  CHECK_THROWS_WITH(BiasWalkFactor(pim.bias_walk_covariance()), Catch::Contains("covariance is zero"));
  // A rank-deficient covariance (one step: velocity and position share the
  // accelerometer noise) is floored, not inverted blindly.
  Preintegration one_step({}, euroc_noise());
  one_step.integrate(Eigen::Vector3d::Zero(), -kGravity, Eigen::Vector3d::Zero(), -kGravity, 0.005);
  const Eigen::MatrixXd S = sqrt_information(one_step.covariance(), "test");
  CHECK(S.allFinite());
}

// ---- at the true state --------------------------------------------------------------------

TEST_CASE("inertial factor: the residual vanishes at the true state of a simulated motion", "[slam][imu]") {
  SyntheticMotion motion;
  motion.bias.gyro = Eigen::Vector3d(0.004, -0.003, 0.002);
  motion.bias.accel = Eigen::Vector3d(0.05, 0.02, -0.04);
  const std::vector<ImuSample> samples = motion.samples(2.0, 200);
  const double t0 = 0.3, t1 = 1.1;
  const Preintegration pim = preintegrate(samples, seconds_to_ns(t0), seconds_to_ns(t1), motion.bias, euroc_noise());
  const NavState si = motion.state(t0), sj = motion.state(t1);
  const Eigen::Matrix<double, 9, 1> raw = inertial_residual(pim, si, sj, motion.bias, kGravity);
  CHECK(raw.segment<3>(0).norm() < 1e-9);
  CHECK(raw.segment<3>(3).norm() < 1e-4);
  CHECK(raw.segment<3>(6).norm() < 1e-4);

  const Pose T_cb = camera_from_body();
  const InertialFactor factor(pim, T_cb, kGravity);
  double pose_i[7], pose_j[7], bias_i[6], bias_j[6];
  pose_to_array(camera_pose(si, T_cb), pose_i);
  pose_to_array(camera_pose(sj, T_cb), pose_j);
  bias_to_array(motion.bias, bias_i);
  bias_to_array(motion.bias, bias_j);
  // body_state and camera_pose are inverses.
  const NavState back = body_state(pose_from_array(pose_i), T_cb, si.v_wb);
  CHECK((back.p_wb - si.p_wb).norm() < 1e-12);
  const double* blocks[6] = {pose_i, si.v_wb.data(), bias_i, pose_j, sj.v_wb.data(), bias_j};
  Eigen::Matrix<double, 9, 1> weighted;
  factor.Evaluate(blocks, weighted.data(), nullptr);
  // Far below the chi-square scale of 9 degrees of freedom.
  CHECK(weighted.squaredNorm() < 1e-2);
}

// ---- a small problem -----------------------------------------------------------------------

TEST_CASE("inertial factors: 5 keyframes with fixed poses recover a known IMU bias", "[slam][imu]") {
  SyntheticMotion motion;
  motion.bias.gyro = Eigen::Vector3d(0.008, -0.006, 0.004);
  motion.bias.accel = Eigen::Vector3d(0.08, -0.05, 0.06);
  const std::vector<ImuSample> samples = motion.samples(2.5, 400);
  const Pose T_cb = camera_from_body();
  const int n = 5;
  const double spacing = 0.5;

  std::vector<std::array<double, 7>> poses(n);
  std::vector<std::array<double, 3>> velocities(n);
  std::vector<std::array<double, 6>> biases(n);
  for (int k = 0; k < n; ++k) {
    pose_to_array(camera_pose(motion.state(k * spacing), T_cb), poses[static_cast<std::size_t>(k)].data());
    velocities[static_cast<std::size_t>(k)] = {0, 0, 0};  // unknown: start at rest
    biases[static_cast<std::size_t>(k)] = {0, 0, 0, 0, 0, 0};
  }

  ceres::Problem::Options problem_options;
  problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  PoseManifold manifold;
  for (auto& pose : poses) {
    problem.AddParameterBlock(pose.data(), 7, &manifold);
    problem.SetParameterBlockConstant(pose.data());
  }
  for (int k = 0; k + 1 < n; ++k) {
    const auto i = static_cast<std::size_t>(k), j = i + 1;
    // Linearised at zero bias, far from the truth: the bias correction does the work.
    const Preintegration pim =
        preintegrate(samples, seconds_to_ns(k * spacing), seconds_to_ns((k + 1) * spacing), {}, euroc_noise());
    problem.AddResidualBlock(new InertialFactor(pim, T_cb, kGravity), nullptr, poses[i].data(),
                             velocities[i].data(), biases[i].data(), poses[j].data(), velocities[j].data(),
                             biases[j].data());
    problem.AddResidualBlock(new BiasWalkFactor(pim.bias_walk_covariance()), nullptr, biases[i].data(),
                             biases[j].data());
  }
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = 50;
  options.num_threads = 1;
  options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  INFO(summary.BriefReport());
  REQUIRE(summary.IsSolutionUsable());
  for (int k = 0; k < n; ++k) {
    const ImuBias b = bias_from_array(biases[static_cast<std::size_t>(k)].data());
    INFO("keyframe " << k << ": gyro bias " << b.gyro.transpose() << ", accel bias " << b.accel.transpose());
    // Started 1e-2 (gyro) and 1e-1 (accel) away; what is left is the
    // first-order bias correction's and the midpoint rule's error.
    CHECK((b.gyro - motion.bias.gyro).norm() < 1e-5);
    CHECK((b.accel - motion.bias.accel).norm() < 5e-4);
    const Eigen::Vector3d v(velocities[static_cast<std::size_t>(k)].data());
    CHECK((v - motion.v(k * spacing)).norm() < 1e-4);
  }
}

}  // namespace
}  // namespace firebot::slam
