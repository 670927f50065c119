// Ground truth in both frames (issue 16 item 7): the ASL body ground truth
// with EuRoC's 17 columns, the camera's in TUM, each derived from the other
// through cam0's T_BS; the simulator's body = IMU convention, its biases and
// velocities; the stationary start; `firebot eval` in the body frame.

#include <catch2/catch.hpp>
#include <cmath>
#include <fstream>
#include <opencv2/calib3d.hpp>

#include "core/calibration.h"
#include "core/error.h"
#include "datasets/asl_dataset.h"
#include "datasets/sim/simulator.h"
#include "slam/evaluation.h"
#include "tests/sim_fixtures.h"
#include "tests/tests_support.h"

using namespace firebot;
namespace fs = std::filesystem;

namespace {

void write_text(const fs::path& file, const std::string& text) {
  std::ofstream out(file, std::ios::binary);
  out << text;
}

cv::Matx33d rotation_of(const cv::Vec4d& q) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  return {1 - 2 * (y * y + z * z), 2 * (x * y - w * z),     2 * (x * z + w * y),
          2 * (x * y + w * z),     1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
          2 * (x * z - w * y),     2 * (y * z + w * x),     1 - 2 * (x * x + y * y)};
}

cv::Matx44d matrix_of(const PoseStamped& p) {
  const cv::Matx33d R = rotation_of(p.quaternion_wxyz);
  cv::Matx44d T = cv::Matx44d::eye();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) T(r, c) = R(r, c);
    T(r, 3) = p.position[r];
  }
  return T;
}

double max_abs_difference(cv::Matx44d a, cv::Matx44d b) {
  double worst = 0;
  for (int k = 0; k < 16; ++k) worst = std::max(worst, std::abs(a.val[k] - b.val[k]));
  return worst;
}

// A rigid transform with every entry non-trivial, like the simulator's IMU mounting.
cv::Matx44d some_T_BS() {
  cv::Matx33d R;
  cv::Rodrigues(cv::Vec3d(0.3, -1.2, 0.7), R);
  cv::Matx44d T = cv::Matx44d::eye();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) T(r, c) = R(r, c);
  T(0, 3) = 0.05, T(1, 3) = -0.007, T(2, 3) = 0.015;
  return T;
}

CameraModel pinhole() {
  CameraModel cam;
  cam.resolution = cv::Size(64, 48);
  cam.K = cv::Matx33d(50, 0, 32, 0, 50, 24, 0, 0, 1);
  cam.distortion = {0, 0, 0, 0, 0};
  cam.rate_hz = 20;
  return cam;
}

std::vector<BodyState> moving_body(int n) {
  std::vector<BodyState> states;
  for (int k = 0; k < n; ++k) {
    BodyState s;
    s.t_ns = 1'000'000'000 + k * 10'000'000LL;
    s.position = {0.1 * k, std::sin(0.1 * k), 1.0 / 3.0};
    const cv::Vec4d q(0.9, 0.02 * k, -0.2, 0.05);
    s.quaternion_wxyz = q / cv::norm(q);
    s.velocity = {10.0, std::cos(0.1 * k) * 10.0, 0.0};
    s.gyro_bias = {1e-3, -2e-3, 3e-3 * k};
    s.accel_bias = {0.01, 0.02, -0.03};
    s.has_velocity = s.has_bias = true;
    states.push_back(s);
  }
  return states;
}

sim::SimOptions tiny(Json overrides) {
  Json o = testing::half_resolution(0);  // the whole drive unless `overrides` say otherwise
  for (const auto& [key, value] : overrides.items()) o[key] = value;
  return sim::resolve_options("tiny", o);
}

}  // namespace

TEST_CASE("ASL ground truth: 8 columns give poses, EuRoC's 17 also velocity and biases", "[groundtruth][dataset]") {
  testing::TempDir dir("firebot-gt");
  const fs::path old_file = dir.path() / "old.csv", euroc = dir.path() / "euroc.csv";
  write_text(old_file, "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], q_RS_z []\n"
                       "100,1,2,3,1,0,0,0\n200,1,2,4,1,0,0,0\n");
  write_text(euroc, "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], q_RS_z [], "
                    "v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], b_w_RS_S_x [rad s^-1], "
                    "b_w_RS_S_y [rad s^-1], b_w_RS_S_z [rad s^-1], b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], "
                    "b_a_RS_S_z [m s^-2]\n"
                    "1403636579758555392,4.688319,-1.786938,0.783338,0.534108,-0.153029,-0.827383,-0.082152,"
                    "-0.027876,0.033207,0.800006,-0.003172,0.021267,0.078502,-0.025266,0.136696,0.075593\n");
  const auto old_states = read_body_groundtruth_asl(old_file);
  REQUIRE(old_states.size() == 2);
  CHECK_FALSE(old_states[0].has_velocity);
  CHECK_FALSE(old_states[0].has_bias);
  CHECK(old_states[1].position == cv::Vec3d(1, 2, 4));

  const auto states = read_body_groundtruth_asl(euroc);
  REQUIRE(states.size() == 1);
  CHECK(states[0].t_ns == 1403636579758555392LL);
  CHECK(states[0].has_velocity);
  CHECK(states[0].has_bias);
  CHECK(states[0].velocity == cv::Vec3d(-0.027876, 0.033207, 0.800006));
  CHECK(states[0].gyro_bias == cv::Vec3d(-0.003172, 0.021267, 0.078502));
  CHECK(states[0].accel_bias == cv::Vec3d(-0.025266, 0.136696, 0.075593));
  CHECK(read_groundtruth_asl(euroc).size() == 1);
}

TEST_CASE("AslWriter: the body ground truth round-trips with EuRoC's 17 columns", "[groundtruth][dataset]") {
  testing::TempDir dir("firebot-gt");
  const std::vector<BodyState> states = moving_body(5);
  {
    AslWriter writer(dir.path());
    writer.write_body_groundtruth(states);
  }
  const fs::path asl = dir.path() / "mav0" / "state_groundtruth_estimate0" / "data.csv";
  std::ifstream in(asl);
  std::string header;
  std::getline(in, header);
  CHECK(header.find("v_RS_R_x [m s^-1]") != std::string::npos);
  CHECK(header.find("b_a_RS_S_z [m s^-2]") != std::string::npos);
  const auto back = read_body_groundtruth_asl(asl);
  REQUIRE(back.size() == states.size());
  for (std::size_t k = 0; k < states.size(); ++k) {
    CHECK(back[k].t_ns == states[k].t_ns);
    CHECK(back[k].position == states[k].position);
    CHECK(back[k].velocity == states[k].velocity);
    CHECK(back[k].gyro_bias == states[k].gyro_bias);
    CHECK(back[k].accel_bias == states[k].accel_bias);
    CHECK(back[k].has_bias);
  }
  // Without velocity and bias only the 8 pose columns are written.
  std::vector<BodyState> poses_only = states;
  poses_only[2].has_velocity = false;
  {
    AslWriter writer(dir.path());
    writer.write_body_groundtruth(poses_only);
  }
  CHECK_FALSE(read_body_groundtruth_asl(asl)[0].has_velocity);
}

TEST_CASE("ground truth of one frame derives the other through cam0's T_BS", "[groundtruth][dataset]") {
  testing::TempDir dir("firebot-gt");
  const cv::Matx44d T_BS = some_T_BS();
  StereoCalibration stereo;
  stereo.left = pinhole();
  stereo.right = pinhole();
  stereo.left.T_BS = T_BS;
  stereo.T = cv::Vec3d(-0.1, 0, 0);
  const std::vector<BodyState> body = moving_body(6);
  {
    AslWriter writer(dir.path());
    writer.add_image(0, 1'000'000'000, cv::Mat(48, 64, CV_16UC1, cv::Scalar(1000)));
    writer.add_image(1, 1'000'000'000, cv::Mat(48, 64, CV_16UC1, cv::Scalar(1000)));
    writer.write_calibration(stereo);
    writer.write_body_groundtruth(body);
  }
  CHECK(max_abs_difference(read_cam0_T_BS(dir.path()), T_BS) < 1e-15);

  const AslDataset dataset(dir.path());
  const auto& camera = dataset.camera_groundtruth();
  REQUIRE(camera.size() == body.size());
  for (std::size_t k = 0; k < body.size(); ++k) {
    CHECK(camera[k].t_ns == body[k].t_ns);
    const cv::Matx44d expected = matrix_of(body[k].pose()) * T_BS;
    CHECK(max_abs_difference(matrix_of(camera[k]), expected) < 1e-9);
  }
  // The body file itself is kept with its extra columns.
  REQUIRE(dataset.body_groundtruth().size() == body.size());
  CHECK(dataset.body_groundtruth()[2].has_bias);

  // The camera's file alone gives the body back: T_w_body = T_w_cam * T_BS^-1.
  {
    AslWriter writer(dir.path() / "camera-only");
    writer.write_calibration(stereo);
    writer.write_camera_groundtruth(camera);
  }
  const SequenceGroundTruth back = read_sequence_groundtruth(dir.path() / "camera-only", T_BS);
  CHECK(back.body_derived);
  CHECK_FALSE(back.camera_derived);
  REQUIRE(back.body.size() == body.size());
  for (std::size_t k = 0; k < body.size(); ++k) {
    CHECK(max_abs_difference(matrix_of(back.body[k].pose()), matrix_of(body[k].pose())) < 1e-9);
    CHECK_FALSE(back.body[k].has_velocity);
  }
}

TEST_CASE("simulator: body = IMU, cam0 T_BS the camera in it, the stereo pair unchanged", "[groundtruth][simulator]") {
  testing::TempDir dir("firebot-gt-sim");
  const sim::Simulator sim(tiny({{"frames", 4}}));
  sim.write(dir.path());
  const AslDataset data(dir.path());
  REQUIRE(data.imu_model().has_value());
  CHECK(max_abs_difference(data.imu_model()->T_BS, cv::Matx44d::eye()) == 0.0);
  REQUIRE(data.calibration().has_value());
  const StereoCalibration cal = *data.calibration();  // calibration() returns a copy
  CHECK(max_abs_difference(cal.left.T_BS, sim.T_imu_cam0()) < 1e-15);
  CHECK(cv::norm(cal.R - sim.calibration().R) < 1e-12);
  CHECK(cv::norm(cal.T - sim.calibration().T) < 1e-12);
  // The camera in the IMU frame: applied to the IMU's pose it gives the camera's.
  const double t = sim.frame_time_s(2);
  const sim::ImuTruth imu = sim.imu_truth(t);
  cv::Matx33d R_wc;
  cv::Vec3d c;
  sim.camera_pose(0, t, R_wc, c);
  cv::Matx44d T_wi = cv::Matx44d::eye(), T_wc = cv::Matx44d::eye();
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) T_wi(r, k) = imu.R_wi(r, k), T_wc(r, k) = R_wc(r, k);
    T_wi(r, 3) = imu.position[r], T_wc(r, 3) = c[r];
  }
  const cv::Matx44d T_wc_from_imu = T_wi * cal.left.T_BS;
  CHECK(max_abs_difference(T_wc_from_imu, T_wc) < 1e-12);
}

TEST_CASE("simulator body ground truth: IMU rate, camera GT = body GT * T_BS, velocity, true biases",
          "[groundtruth][simulator]") {
  testing::TempDir dir("firebot-gt-sim");
  // No white noise: a noisy sample minus the clean one is then its bias alone.
  const sim::SimOptions o = tiny({{"frames", 12},
                                  {"timestamp_jitter_ms", 0.0},
                                  {"gyro_noise_density", 0.0},
                                  {"accel_noise_density", 0.0},
                                  {"gyro_random_walk", 1e-3},
                                  {"accel_random_walk", 1e-2}});
  const sim::Simulator sim(o);
  sim.write(dir.path());
  const AslDataset data(dir.path());
  const auto& body = data.body_groundtruth();
  const auto& camera = data.camera_groundtruth();
  REQUIRE(body.size() == data.imu().size());
  REQUIRE(camera.size() == 12);
  for (std::size_t k = 0; k < body.size(); ++k) {
    CHECK(body[k].t_ns == data.imu()[k].t_ns);
    REQUIRE(body[k].has_velocity);
    REQUIRE(body[k].has_bias);
  }

  SECTION("camera poses are the body's composed with cam0's T_BS") {
    const cv::Matx44d T_BS = data.calibration()->left.T_BS;
    std::size_t compared = 0;
    for (const PoseStamped& cam : camera)
      for (const BodyState& b : body)
        if (b.t_ns == cam.t_ns) {  // without jitter the images lie on the IMU's grid
          const cv::Matx44d expected = matrix_of(b.pose()) * T_BS;
          CHECK(max_abs_difference(expected, matrix_of(cam)) < 1e-9);
          ++compared;
        }
    CHECK(compared == camera.size());
  }
  SECTION("the velocity column is the derivative of the positions") {
    for (std::size_t k = 1; k + 1 < body.size(); ++k) {
      const double dt = static_cast<double>(body[k + 1].t_ns - body[k - 1].t_ns) * 1e-9;
      const cv::Vec3d v = (body[k + 1].position - body[k - 1].position) / dt;
      CHECK(cv::norm(v - body[k].velocity) < 1e-4);
    }
  }
  SECTION("the bias columns are what the noisy samples add to the clean ones") {
    const std::vector<ImuSample> clean = sim.imu_samples(false);
    REQUIRE(clean.size() == body.size());
    double largest = 0;
    for (std::size_t k = 0; k < body.size(); ++k) {
      CHECK(cv::norm(data.imu()[k].gyro - clean[k].gyro - body[k].gyro_bias) < 1e-12);
      CHECK(cv::norm(data.imu()[k].accel - clean[k].accel - body[k].accel_bias) < 1e-12);
      largest = std::max(largest, cv::norm(body[k].accel_bias));
    }
    CHECK(largest > 1e-3);  // a bias was drawn at all
    // The same random numbers with or without the biases asked for.
    std::vector<sim::ImuBias> biases;
    const std::vector<ImuSample> again = sim.imu_samples(true, &biases);
    REQUIRE(again.size() == data.imu().size());
    CHECK(again.back().accel == sim.imu_samples(true).back().accel);
  }
}

TEST_CASE("simulator stationary start: no motion for its seconds, then the same drive later", "[groundtruth][simulator]") {
  const double standstill = 2.0;
  const sim::SimOptions still_options = tiny({{"stationary_start_s", standstill}});
  const sim::Simulator still(still_options);
  const sim::Simulator moving(tiny(Json::object()));
  CHECK(still.trajectory().duration() == Approx(moving.trajectory().duration() + standstill));
  CHECK(std::abs(still.frame_count() - moving.frame_count() - 40) <= 1);

  const std::vector<BodyState> body = still.body_groundtruth();
  const std::vector<ImuSample> clean = still.imu_samples(false);
  REQUIRE(body.size() == clean.size());
  std::size_t standing = 0;
  for (std::size_t k = 0; k < body.size(); ++k) {
    const double t = static_cast<double>(body[k].t_ns - sim::Simulator::kStartNs) * 1e-9;
    if (t >= standstill) break;
    ++standing;
    CHECK(body[k].position == body[0].position);
    CHECK(body[k].quaternion_wxyz == body[0].quaternion_wxyz);
    CHECK(cv::norm(body[k].velocity) == 0.0);
    // A sample stamped t measures t - imu_time_offset_s, still standing.
    CHECK(cv::norm(clean[k].gyro) == 0.0);
    CHECK(cv::norm(clean[k].accel) == Approx(9.81).epsilon(1e-12));
  }
  CHECK(standing >= 190);
  // After it, the drive as without a standstill, 2 s later.
  for (double t : {0.0, 0.7, 2.5}) {
    const sim::CameraState a = still.trajectory().state(t + standstill), b = moving.trajectory().state(t);
    CHECK(cv::norm(a.position - b.position) < 1e-12);
    CHECK(cv::norm(a.velocity - b.velocity) < 1e-12);
  }
}

TEST_CASE("stationary_start_s is an option with a range", "[groundtruth][simulator]") {
  CHECK(sim::resolve_options("tiny", Json::object()).stationary_start_s == 0.0);
  CHECK(sim::resolve_options("garage-cold", Json{{"stationary_start_s", 5.0}}).stationary_start_s == 5.0);
  CHECK_THROWS_AS(sim::resolve_options("tiny", Json{{"stationary_start_s", -1.0}}), ConfigError);
  CHECK(sim::to_json(sim::resolve_options("tiny", Json::object())).contains("stationary_start_s"));
}

TEST_CASE("eval: the frame from the file name, the body's ground truth interpolated to the estimate", "[groundtruth][eval]") {
  using namespace firebot::slam;
  CHECK(frame_of_file("out/trajectory_body.tum") == TrajectoryFrame::Body);
  CHECK(frame_of_file("out/trajectory.tum") == TrajectoryFrame::Camera);
  CHECK(frame_of_file("body.tum") == TrajectoryFrame::Camera);
  CHECK(parse_frame("Body") == TrajectoryFrame::Body);
  CHECK_THROWS_AS(parse_frame("imu"), ConfigError);

  SECTION("interpolation: exact stamps copied, between two poses linear, none across a gap, ends if near") {
    std::vector<StampedPose> gt(3), est(7);
    for (int k = 0; k < 3; ++k) gt[k].t_ns = 100 + k * 10, gt[k].position = Eigen::Vector3d(k, 0, 0);
    gt[2].t_ns = 200;
    const TimestampNs stamps[7] = {50, 95, 100, 105, 150, 208, 209};
    for (int k = 0; k < 7; ++k) est[k].t_ns = stamps[k];
    const auto at = interpolate_groundtruth(gt, est, 10);  // gaps up to 20 interpolated
    REQUIRE(at.size() == 3);
    CHECK(at[0].t_ns == 100);  // 95: the first pose itself (50 is too far), which 100 then shares
    CHECK(at[1].t_ns == 105);
    CHECK(at[1].position.x() == Approx(0.5));
    CHECK(at[2].t_ns == 200);  // 150 lies in a gap of 90; 208 and 209 share the last pose
  }

  SECTION("a body trajectory at the image stamps against the simulator's body ground truth") {
    testing::TempDir dir("firebot-gt-eval");
    const sim::Simulator sim(tiny({{"frames", 30}}));  // jittered image stamps: between the IMU's
    {
      AslWriter writer(dir.path() / "seq");
      writer.write_calibration(sim.calibration());
      writer.write_body_groundtruth(sim.body_groundtruth());
    }
    std::vector<StampedPose> body, camera;
    for (int i = 0; i < sim.frame_count(); ++i) {
      const sim::ImuTruth imu = sim.imu_truth(sim.frame_time_s(i));
      StampedPose p;
      p.t_ns = sim.frame_stamp_ns(i);
      p.position = Eigen::Vector3d(imu.position[0], imu.position[1], imu.position[2]);
      Eigen::Matrix3d R;
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) R(r, c) = imu.R_wi(r, c);
      p.orientation = Eigen::Quaterniond(R);
      body.push_back(p);
      cv::Matx33d R_wc;
      cv::Vec3d centre;
      sim.camera_pose(0, sim.frame_time_s(i), R_wc, centre);
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) R(r, c) = R_wc(r, c);
      p.position = Eigen::Vector3d(centre[0], centre[1], centre[2]);
      p.orientation = Eigen::Quaterniond(R);
      camera.push_back(p);
    }
    write_tum(dir.path() / "trajectory_body.tum", body);
    write_tum(dir.path() / "trajectory.tum", camera);

    EvalOptions options;
    options.estimate = dir.path() / "trajectory_body.tum";
    options.groundtruth = dir.path() / "seq";
    options.frame = frame_of_file(options.estimate);
    options.write_svg = false;
    const Json e = evaluate_files(options);
    CHECK(e["frame"] == "body");
    CHECK(e["groundtruth_interpolated"] == true);
    CHECK_FALSE(e["groundtruth_derived"].get<bool>());
    CHECK(e["associated"] == 30);
    CHECK(e["ate"]["rmse"].get<double>() < 1e-4);  // 10 ms interpolation of a slow drive

    // The camera trajectory against the camera ground truth derived through T_BS.
    options.estimate = dir.path() / "trajectory.tum";
    options.frame = TrajectoryFrame::Camera;
    options.settings.max_difference_ns = 6'000'000;  // the nearest IMU-rate pose
    const Json c = evaluate_files(options);
    CHECK(c["frame"] == "camera");
    CHECK(c["groundtruth_derived"] == true);
    CHECK(c["associated"].get<int>() >= 29);
  }
}

TEST_CASE("simulator imu_vibration_mps2: the IMU feels it, the poses move by microns", "[groundtruth][simulator]") {
  const double amplitude = 0.5;
  const sim::Simulator shaking(tiny({{"frames", 20}, {"imu_vibration_mps2", amplitude}}));
  const sim::Simulator calm(tiny({{"frames", 20}}));
  const std::vector<ImuSample> a = shaking.imu_samples(false), b = calm.imu_samples(false);
  REQUIRE(a.size() == b.size());
  double largest = 0;
  for (std::size_t k = 0; k < a.size(); ++k) {
    const double d = cv::norm(a[k].accel - b[k].accel);
    CHECK(d <= amplitude * std::sqrt(3.0) + 1e-9);
    largest = std::max(largest, d);
  }
  CHECK(largest > 0.5 * amplitude);
  for (double t : {0.3, 0.61, 0.9}) {
    const sim::CameraState s = shaking.trajectory().state(t), c = calm.trajectory().state(t);
    CHECK(cv::norm(s.position - c.position) < 1e-4);
    CHECK(cv::norm(s.position - c.position) > 0.0);
    // The velocity is the derivative of the position (a central difference over 0.1 ms).
    const double h = 5e-5;
    const cv::Vec3d v = (shaking.trajectory().state(t + h).position - shaking.trajectory().state(t - h).position) / (2 * h);
    CHECK(cv::norm(v - s.velocity) < 1e-4);
  }
}
