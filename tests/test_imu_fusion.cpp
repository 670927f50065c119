// Thermal-inertial mode: time offset, initialisation, health guard and the
// fusion's prediction, on a synthetic ground vehicle with an exact IMU.
#include <catch2/catch.hpp>

#include "slam/imu_fusion.h"
#include "slam/imu_health.h"
#include "slam/imu_time_offset.h"
#include "slam/inertial_initialisation.h"
#include "slam/optimizer.h"
#include "tests/ground_vehicle_imu.h"
#include "tests/slam_fixtures.h"

using namespace firebot;
using namespace firebot::slam;
using firebot::test::GroundMotion;
using firebot::test::ImuNoiseSpec;

namespace {

constexpr double kRate = 100.0;

// The simulator's (table 2) densities, as sensor.yaml gives them, and as
// preintegration takes them.
ImuModel table2_model() {
  ImuModel m;
  m.gyroscope_noise_density = 1.07e-4;
  m.accelerometer_noise_density = 4.38e-4;
  m.gyroscope_random_walk = 1.54e-6;
  m.accelerometer_random_walk = 1.13e-5;
  m.rate_hz = kRate;
  return m;
}

ImuNoise table2_noise() { return noise_of(table2_model()); }

ImuNoiseSpec table2_spec(unsigned seed) {
  ImuNoiseSpec s;
  s.gyro_sigma = table2_model().gyroscope_noise_density * std::sqrt(kRate);
  s.accel_sigma = table2_model().accelerometer_noise_density * std::sqrt(kRate);
  s.gyro_bias = Eigen::Vector3d(0.002, -0.001, 0.0015);
  s.accel_bias = Eigen::Vector3d(0.01, -0.02, 0.015);
  s.seed = seed;
  return s;
}

std::vector<VisualRotation> rotations(const std::vector<BodyPose>& poses) {
  std::vector<VisualRotation> out;
  for (const BodyPose& p : poses) out.push_back({p.t_ns, p.R_wb});
  return out;
}

}  // namespace

TEST_CASE("time offset: a 63 ms lag of the IMU is recovered within 2 ms from turns and vibration") {
  GroundMotion motion;
  const auto imu = test::imu_samples(motion, 0, 12, kRate, table2_spec(3), 0.063);
  const auto poses = test::body_poses(motion, 0.5, 10.5, 20, 0.002, 0.0005);
  const TimeOffsetEstimate e = estimate_time_offset(rotations(poses), imu, 0.0, 0.15);
  INFO(e.reason << " contrast " << e.contrast);
  REQUIRE(e.ok);
  CHECK(std::abs(e.offset_s - 0.063) < 0.002);
  CHECK(e.contrast > 1.5);
}

TEST_CASE("time offset: a body that never turns gives no estimate, with the reason") {
  GroundMotion motion;
  motion.still = true;
  const auto imu = test::imu_samples(motion, 0, 12, kRate, table2_spec(4), 0.05);
  const auto poses = test::body_poses(motion, 0.5, 10.5, 20, 0.002, 0.0005);
  const TimeOffsetEstimate e = estimate_time_offset(rotations(poses), imu, 0.0, 0.15);
  INFO("contrast " << e.contrast);
  CHECK_FALSE(e.ok);
  CHECK(e.contrast < 1.1);
  CHECK_FALSE(e.reason.empty());
}

TEST_CASE("time offset: too few frames is refused") {
  GroundMotion motion;
  const auto imu = test::imu_samples(motion, 0, 2, kRate);
  const auto poses = test::body_poses(motion, 0.5, 1.0, 20);
  const TimeOffsetEstimate e = estimate_time_offset(rotations(poses), imu, 0.0, 0.1);
  CHECK_FALSE(e.ok);
  CHECK_THAT(e.reason, Catch::Contains("too few"));
}

TEST_CASE("initialisation at rest: gravity within 1 degree and the gyro bias, over 10 seeds") {
  GroundMotion motion;
  motion.still = true;
  for (unsigned seed = 1; seed <= 10; ++seed) {
    const ImuNoiseSpec spec = table2_spec(seed);
    const auto imu = test::imu_samples(motion, 0, 2, kRate, spec);
    const auto poses = test::body_poses(motion, 0.2, 1.7, 20, 0.001, 0.0003, seed);
    const InertialInitialisation r = initialise_at_rest(poses, imu);
    REQUIRE(r.ok);
    CHECK(r.mode == "stationary");
    CHECK(test::angle_deg(r.gravity_w, test::kGravityW) < 1.0);
    CHECK(std::abs(r.gravity_w.norm() - kStandardGravity) < 1e-9);
    // The mean of 150 samples of sigma 1.07e-3: about 1e-4 per axis.
    CHECK((r.bias.gyro - spec.gyro_bias).norm() < 6e-4);
    CHECK(r.gravity_vs_specific_force_deg < 1.0);
  }
}

TEST_CASE("initialisation at rest refuses an accelerometer that does not see gravity") {
  GroundMotion motion;
  motion.still = true;
  auto imu = test::imu_samples(motion, 0, 2, kRate);
  for (auto& s : imu) s.accel /= 9.81;  // in g, not m/s^2
  const auto poses = test::body_poses(motion, 0.2, 1.7, 20);
  const InertialInitialisation r = initialise_at_rest(poses, imu);
  CHECK_FALSE(r.ok);
  CHECK_THAT(r.reason, Catch::Contains("not gravity"));
}

TEST_CASE("initialisation moving: gravity within 1 degree, never flipped, gyro bias recovered, over 10 seeds") {
  GroundMotion motion;
  for (unsigned seed = 1; seed <= 10; ++seed) {
    const ImuNoiseSpec spec = table2_spec(seed);
    const auto imu = test::imu_samples(motion, 0, 6, kRate, spec);
    std::vector<BodyPose> poses;
    for (const BodyPose& p : test::body_poses(motion, 2.0, 3.5, 20, 0.003, 0.0005, seed + 100))
      if (poses.empty() || p.t_ns - poses.back().t_ns >= 100'000'000) poses.push_back(p);
    const InertialInitialisation r = initialise_moving(poses, imu, table2_noise());
    INFO("seed " << seed << ": " << r.reason);
    REQUIRE(r.ok);
    CHECK(test::angle_deg(r.gravity_w, test::kGravityW) < 1.0);
    CHECK(r.gravity_vs_specific_force_deg < 10.0);
    // Tracking's rotation noise (0.5 mrad per pose) over 0.1 s intervals is
    // 7e-3 rad/s per interval; 15 intervals average it to about 2e-3.
    CHECK((r.bias.gyro - spec.gyro_bias).norm() < 4e-3);
    // The velocity at the end against the truth.
    CHECK((r.velocities.back() - motion.velocity(ns_to_seconds(poses.back().t_ns))).norm() < 0.05);
  }
}

TEST_CASE("gyro bias from rotations: exact data give the bias to 1e-5") {
  GroundMotion motion;
  ImuNoiseSpec spec;
  spec.gyro_bias = Eigen::Vector3d(0.01, -0.02, 0.005);
  const auto imu = test::imu_samples(motion, 0, 5, kRate, spec);
  std::vector<BodyPose> poses;
  for (const BodyPose& p : test::body_poses(motion, 1.0, 3.0, 10)) poses.push_back(p);
  const Eigen::Vector3d bg = gyro_bias_from_rotations(poses, imu, table2_noise());
  CHECK((bg - spec.gyro_bias).norm() < 1e-5);
}

TEST_CASE("bias residual: three exact poses show the accelerometer bias error by hand") {
  // A 0.05 m/s^2 bias on x that the state does not know: the residual must
  // report it (within the interpolation error of 100 Hz sampling).
  GroundMotion motion;
  ImuNoiseSpec spec;
  spec.accel_bias = Eigen::Vector3d(0.05, 0, 0);
  const auto imu = test::imu_samples(motion, 0, 6, kRate, spec);
  const auto poses = test::body_poses(motion, 2.0, 4.0, 20);
  const BiasResidual r = bias_residual(poses.front(), poses[poses.size() / 2], poses.back(), imu, test::kGravityW,
                                       ImuBias{}, table2_noise(), 0.005);
  CHECK(std::abs(r.accel.x() - 0.05) < 0.005);
  CHECK(std::abs(r.accel.y()) < 0.005);
  CHECK(std::abs(r.accel.z()) < 0.005);
  CHECK(r.gyro.norm() < 1e-4);
  // Visual sigma of e by hand: 0.005 * sqrt(1 + 4 + 1) over dt^2 = 1 s^2.
  CHECK(r.accel_sigma.x() == Approx(0.005 * std::sqrt(6.0)).epsilon(0.05));
}

namespace {

// Runs the guard over `seconds` of the motion with these IMU errors;
// returns the fault (if any).
std::optional<ImuFault> run_guard(const ImuNoiseSpec& spec, double seconds) {
  GroundMotion motion;
  const auto imu = test::imu_samples(motion, 0, seconds + 1, kRate, spec);
  const auto poses = test::body_poses(motion, 0.5, seconds, 20, 0.002, 0.0005, spec.seed + 50);
  ImuParams params = slam_config_from_json(Json::object(), "test").imu;
  ImuBias start;
  start.gyro = spec.gyro_bias;
  ImuHealthGuard guard(params, table2_noise(), kRate, start, 0.1);
  std::deque<BodyPose> window;
  for (const BodyPose& p : poses) {
    window.push_back(p);
    while (ns_to_seconds(p.t_ns - window.front().t_ns) > 4.0) window.pop_front();
    if (auto f = guard.update(ns_to_seconds(p.t_ns), window, imu, test::kGravityW)) return f;
  }
  // The motion test ran about once per health window.
  CHECK(guard.tests() > static_cast<int>(seconds / params.health_window_s) / 2);
  UNSCOPED_INFO("guard: " << guard.report().dump());
  return std::nullopt;
}

}  // namespace

TEST_CASE("health guard: a healthy IMU is not flagged over 120 s, 5 seeds") {
  for (unsigned seed = 1; seed <= 5; ++seed) {
    const auto fault = run_guard(table2_spec(seed), 120);
    INFO("seed " << seed << ": " << (fault ? fault->message : ""));
    CHECK_FALSE(fault);
  }
}

TEST_CASE("health guard: the simulator's faulty accelerometer axis is flagged within 10 s") {
  for (int axis = 0; axis < 3; ++axis) {
    ImuNoiseSpec spec = table2_spec(11);
    spec.faulty_accel_axis = axis;
    const auto fault = run_guard(spec, 30);
    REQUIRE(fault);
    CHECK(fault->sensor == "accelerometer");
    CHECK(fault->axis == axis);
    CHECK(fault->t_s < 10.5);
  }
}

TEST_CASE("health guard: a stuck accelerometer axis is flagged as stuck") {
  ImuNoiseSpec spec = table2_spec(12);
  spec.stuck_accel_axis = 1;
  const auto fault = run_guard(spec, 30);
  REQUIRE(fault);
  CHECK(fault->kind == "stuck");
  CHECK(fault->axis == 1);
}

TEST_CASE("health guard: an accelerometer bias beyond the limit is flagged") {
  ImuNoiseSpec spec = table2_spec(13);
  spec.accel_bias = Eigen::Vector3d(0, 0.9, 0);
  const auto fault = run_guard(spec, 30);
  REQUIRE(fault);
  CHECK(fault->axis == 1);
}

namespace {

BodyPose true_pose(const GroundMotion& m, TimestampNs t_ns) {
  const double t = ns_to_seconds(t_ns);
  return {t_ns, m.R_wb(t), m.p_wb(t)};
}

Pose camera_pose(const BodyPose& b, const Pose& T_cb) {
  Pose T_wb = Pose::Identity();
  T_wb.linear() = b.R_wb;
  T_wb.translation() = b.p_wb;
  return (T_wb * T_cb.inverse()).inverse();
}

}  // namespace

TEST_CASE("fusion: initialises while moving, predicts the next frame and bridges a 3 s blackout within 0.3 m") {
  GroundMotion motion;
  const ImuNoiseSpec spec = table2_spec(21);
  auto imu = test::imu_samples(motion, 0, 20, kRate, spec, 0.063);
  Pose T_cb = Pose::Identity();  // camera <- body: a lever arm and a rotation
  T_cb.linear() = exp_so3(Eigen::Vector3d(1.4, -0.2, 0.1));
  T_cb.translation() = Eigen::Vector3d(0.05, -0.01, 0.02);
  ImuParams params = slam_config_from_json(Json::object(), "test").imu;
  params.enabled = true;
  ImuFusion fusion(params, table2_model(), imu, "synthetic", T_cb);
  const auto poses = test::body_poses(motion, 0.0, 19.0, 20, 0.002, 0.0005, 5);
  bool checked_prediction = false;
  double blackout_error = 0;
  for (std::size_t k = 0; k < poses.size(); ++k) {
    const double t = ns_to_seconds(poses[k].t_ns);
    const bool dark = t >= 12.0 && t < 15.0;
    if (dark) {
      const auto predicted = fusion.predict(poses[k].t_ns);
      REQUIRE(predicted);
      const Pose truth = camera_pose(true_pose(motion, poses[k].t_ns), T_cb);
      blackout_error = std::max(blackout_error, (predicted->inverse().translation() - truth.inverse().translation()).norm());
    } else if (fusion.usable() && k + 1 < poses.size() && !checked_prediction && t > 8) {
      fusion.on_frame(poses[k].t_ns, camera_pose(poses[k], T_cb), 1);
      const auto next = fusion.predict(poses[k + 1].t_ns);
      REQUIRE(next);
      const Pose truth = camera_pose(true_pose(motion, poses[k + 1].t_ns), T_cb);
      CHECK((next->inverse().translation() - truth.inverse().translation()).norm() < 0.01);
      checked_prediction = true;
      continue;
    }
    fusion.on_frame(poses[k].t_ns, dark ? std::nullopt : std::optional<Pose>(camera_pose(poses[k], T_cb)), 1);
  }
  REQUIRE(fusion.initialised());
  CHECK(fusion.usable());
  CHECK(checked_prediction);
  CHECK(blackout_error < 0.3);
  CHECK(std::abs(fusion.time_offset_s() - 0.063) < 0.005);
  CHECK(test::angle_deg(fusion.gravity_w(), test::kGravityW) < 1.0);
  const Json report = fusion.report();
  CHECK(report["initialisation"]["initialised"] == true);
  CHECK(report["initialisation"]["after_motion_s"].get<double>() < 5.0);
  INFO("blackout error " << blackout_error);
}

TEST_CASE("fusion: a camera that turns 0.5 % more than the gyro is warned about, an exact one is not") {
  // A camera model that does not fit the lens (the left lens's own k1
  // error) makes the tracked rotation longer or shorter than the true one:
  // on the simulated garage-hot drive +0.32 % for k1 -0.008. Here the
  // visual poses' rotation since the first frame is scaled by 1.005, the
  // positions and the IMU stay true; 60 s of swinging by +-1.2 rad turn
  // the gyro by about 20 rad, beyond the full turn the warning needs.
  GroundMotion motion;
  motion.turn = 1.2;
  const ImuNoiseSpec spec = table2_spec(31);
  const auto imu = test::imu_samples(motion, 0, 62, kRate, spec, 0.0);
  Pose T_cb = Pose::Identity();
  T_cb.linear() = exp_so3(Eigen::Vector3d(1.4, -0.2, 0.1));
  ImuParams params = slam_config_from_json(Json::object(), "test").imu;
  params.enabled = true;
  params.estimate_time_offset = false;
  const auto poses = test::body_poses(motion, 0.0, 60.0, 20, 0.001, 0.0002, 9);
  auto run = [&](double scale) {
    ImuFusion fusion(params, table2_model(), imu, "synthetic", T_cb);
    const Eigen::Matrix3d R0 = poses.front().R_wb;
    for (BodyPose p : poses) {
      p.R_wb = R0 * exp_so3(scale * log_so3(R0.transpose() * p.R_wb));
      fusion.on_frame(p.t_ns, camera_pose(p, T_cb), 1);
    }
    REQUIRE(fusion.usable());
    return std::make_pair(fusion.rotation_ratio(), fusion.rotation_warning());
  };
  const auto [exact_ratio, exact_warning] = run(1.0);
  CHECK(exact_ratio == Approx(1.0).margin(0.001));
  CHECK_FALSE(exact_warning);
  const auto [long_ratio, long_warning] = run(1.005);
  CHECK(long_ratio == Approx(1.005).margin(0.001));
  REQUIRE(long_warning);
  CHECK_THAT(*long_warning, Catch::Contains("0.5") && Catch::Contains("more than the gyro"));
}

TEST_CASE("fusion: an empty IMU file is a clear error naming it") {
  ImuParams params = slam_config_from_json(Json::object(), "test").imu;
  CHECK_THROWS_WITH(ImuFusion(params, table2_model(), {}, "seq/mav0/imu0/data.csv", Pose::Identity()),
                    Catch::Contains("seq/mav0/imu0/data.csv") && Catch::Contains("no"));
}

TEST_CASE("camera_from_imu composes T_BS of cam0 and imu0 with the rectification") {
  StereoCalibration cal;
  ImuModel imu;
  // Body = IMU (EuRoC): cam0 sits 0.1 m along the body's x, rotated 90 deg about z.
  cal.left.T_BS = cv::Matx44d(0, -1, 0, 0.1, 1, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1);
  const Eigen::Matrix3d R1 = exp_so3(Eigen::Vector3d(0, 0.01, 0));
  const Pose T_cb = camera_from_imu(cal, imu, R1);
  // The IMU origin in the camera: -R_bc^T t = (0, 0.1, 0) before rectification.
  const Eigen::Vector3d expected = R1 * Eigen::Vector3d(0, 0.1, 0);
  CHECK((T_cb.translation() - expected).norm() < 1e-12);
}

TEST_CASE("visual-inertial bundle adjustment: IMU edges alone pull perturbed poses back to the motion") {
  // Four keyframes 0.5 s apart; the first is fixed with its true velocity
  // and bias, the others start 5 cm and 1 degree off. No points: only the
  // preintegrated IMU can move them back.
  GroundMotion motion;
  ImuNoiseSpec spec;
  spec.gyro_bias = Eigen::Vector3d(0.001, 0, -0.002);
  const auto imu = test::imu_samples(motion, 0, 6, kRate, spec);
  Pose T_cb = Pose::Identity();
  T_cb.linear() = exp_so3(Eigen::Vector3d(1.2, 0.1, -0.3));
  T_cb.translation() = Eigen::Vector3d(0.04, 0.01, -0.02);
  BaProblem problem;
  problem.T_cb = T_cb;
  problem.gravity_w = test::kGravityW;
  std::vector<Pose> truth;
  for (int k = 0; k < 4; ++k) {
    const TimestampNs t = static_cast<TimestampNs>((2.0 + 0.5 * k) * 1e9);
    truth.push_back(camera_pose(true_pose(motion, t), T_cb));
    Pose start = truth.back();
    if (k > 0) {
      start.linear() = exp_so3(Eigen::Vector3d(0.0, 0.0175, 0.0)) * start.linear();
      start.translation() += Eigen::Vector3d(0.05, -0.03, 0.02);
    }
    problem.poses.push_back(start);
    problem.pose_fixed.push_back(k == 0);
    problem.has_inertial.push_back(true);
    problem.velocities.push_back(k == 0 ? motion.velocity(ns_to_seconds(t)) : Eigen::Vector3d::Zero());
    ImuBias b;
    b.gyro = spec.gyro_bias;
    problem.biases.push_back(b);
    if (k > 0) {
      const TimestampNs t0 = static_cast<TimestampNs>((2.0 + 0.5 * (k - 1)) * 1e9);
      problem.inertial_edges.push_back({k - 1, k, preintegrate(imu, t0, t, b, table2_noise())});
    }
  }
  local_bundle_adjustment(testing::test_camera(), problem, 30);
  for (int k = 1; k < 4; ++k) {
    const Pose& T = problem.poses[static_cast<std::size_t>(k)];
    INFO("keyframe " << k);
    CHECK((T.inverse().translation() - truth[static_cast<std::size_t>(k)].inverse().translation()).norm() < 0.005);
    CHECK(log_so3(T.rotation() * truth[static_cast<std::size_t>(k)].rotation().transpose()).norm() < 0.002);
  }
}
