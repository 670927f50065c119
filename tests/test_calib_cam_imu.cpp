// The camera-IMU calibration (calib/camera_imu.h, thesis sec. 4.1.5): eqs.
// 30-33 on hand-computed rotations, the FFT time offset on shifted signals,
// Procrustes (eqs. 34-35) with noise and the mirror case, the whole
// estimate on the simulator's exact orientations and IMU, what it refuses,
// and end to end on a rendered calib-rotation recording through the stereo
// tracking.

#include <Eigen/Geometry>
#include <catch2/catch.hpp>
#include <cmath>
#include <functional>
#include <random>

#include "calib/angular_rate.h"
#include "calib/cam_imu_extrinsics.h"
#include "calib/camera_imu.h"
#include "calib/camera_tracking.h"
#include "calib/procrustes.h"
#include "calib/rate_series.h"
#include "calib/time_offset_fft.h"
#include "core/error.h"
#include "datasets/sim/simulator.h"
#include "reports/svg_line_chart.h"
#include "slam/slam_config.h"
#include "tests/sim_fixtures.h"
#include "tests/tests_support.h"

namespace firebot::calib {
namespace {

namespace fs = std::filesystem;
constexpr double kDeg = M_PI / 180.0;

Eigen::Matrix3d rot(const Eigen::Vector3d& axis_angle) {
  const double a = axis_angle.norm();
  if (a == 0) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(a, axis_angle / a).toRotationMatrix();
}

Eigen::Matrix3d eigen(const cv::Matx33d& R) {
  Eigen::Matrix3d M;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) M(r, c) = R(r, c);
  return M;
}

// ---- eqs. 30-33 ---------------------------------------------------------------

TEST_CASE("eqs. 30-33: a turn of 0.1 rad about z in 50 ms is 2 rad/s about z", "[calib][cam-imu]") {
  // A = Rz(0.1): tr A = 1 + 2 cos 0.1, so theta = 0.1 (eq. 32); A - A^T has
  // -+2 sin 0.1 at (1,2) / (2,1), times theta / sin theta / (2 * 0.05)
  // (eq. 30) that is -+2; eq. 33 reads omega_z = -Omega(1,2) = 2.
  const Eigen::Matrix3d A = rot({0, 0, 0.1});
  const auto Omega = rate_matrix(A, 0.05);
  REQUIRE(Omega);
  CHECK((*Omega)(0, 1) == Approx(-2.0).epsilon(1e-12));
  CHECK((*Omega)(1, 0) == Approx(2.0).epsilon(1e-12));
  CHECK((*Omega)(2, 2) == 0.0);
  const Eigen::Vector3d w = rate_vector(*Omega);
  CHECK(w[0] == Approx(0.0).margin(1e-12));
  CHECK(w[1] == Approx(0.0).margin(1e-12));
  CHECK(w[2] == Approx(2.0).epsilon(1e-12));
}

TEST_CASE("eqs. 30-33: eq. 33's components on a hand-made skew matrix", "[calib][cam-imu]") {
  Eigen::Matrix3d Omega;
  Omega << 0, -3, 2,  //
      3, 0, -1,       //
      -2, 1, 0;       // [w]x of w = (1, 2, 3)
  const Eigen::Vector3d w = rate_vector(Omega);
  CHECK(w == Eigen::Vector3d(1, 2, 3));
}

TEST_CASE("eqs. 30-33: the rate is in the camera's axes, exact for any axis, and finite as theta -> 0",
          "[calib][cam-imu]") {
  // The camera (camera -> world R_wc) pitched 90 deg about world x, then
  // turning about its own z: the world sees the turn about -y, the camera
  // (and an IMU on it) about z.
  const Eigen::Matrix3d R0 = rot({M_PI / 2, 0, 0});
  const auto w = camera_rate(R0, R0 * rot({0, 0, 0.1}), 0.05);
  REQUIRE(w);
  CHECK((*w - Eigen::Vector3d(0, 0, 2)).norm() < 1e-12);
  // Eqs. 30-33 are the exact logarithm: any rate comes back.
  const Eigen::Vector3d omega(0.3, -0.2, 0.5);
  const auto w2 = camera_rate(R0, R0 * rot(omega * 0.05), 0.05);
  REQUIRE(w2);
  CHECK((*w2 - omega).norm() < 1e-12);
  // theta -> 0: theta / sin theta -> 1, no NaN.
  const auto still = camera_rate(R0, R0, 0.05);
  REQUIRE(still);
  CHECK(still->norm() == 0.0);
  const auto tiny = camera_rate(R0, R0 * rot({1e-9, 0, 0}), 0.05);
  REQUIRE(tiny);
  CHECK((*tiny)[0] == Approx(2e-8).epsilon(1e-6));
  // Over 90 deg between two frames is a tracking failure, not a rate; dt <= 0 has none.
  CHECK_FALSE(camera_rate(R0, R0 * rot({0, 2.0, 0}), 0.05));
  CHECK_FALSE(camera_rate(R0, R0, 0.0));
}

// ---- the FFT time offset --------------------------------------------------------

// A smooth, aperiodic positive signal like |omega|.
double signal(double t) {
  return 1.0 + 0.5 * std::sin(2.1 * t) + 0.3 * std::sin(5.3 * t + 1.0) + 0.2 * std::sin(0.77 * t + 2.0) +
         0.15 * std::sin(11.7 * t + 0.4);
}

UniformSeries sampled(double t0, double step, int n, double delay) {
  UniformSeries s;
  s.t0_s = t0;
  s.step_s = step;
  for (int i = 0; i < n; ++i) {
    s.values.push_back(signal(t0 + i * step - delay));
    s.valid.push_back(1);
  }
  return s;
}

TEST_CASE("parabola vertex: through (-1, 1), (0, 3), (1, 2) at +1/6", "[calib][cam-imu]") {
  CHECK(parabola_vertex(1, 3, 2) == Approx(1.0 / 6.0));
  CHECK(parabola_vertex(2, 3, 2) == 0.0);
  CHECK(parabola_vertex(1, 1, 1) == 0.0);  // flat: no refinement
}

TEST_CASE("FFT offset: integer and fractional shifts come back within 0.1 sample", "[calib][cam-imu]") {
  const double step = 0.005;
  const int n = 4000;  // 20 s
  for (double shift : {0.0, 12.0, -7.0, 7.37, -3.62, 12.6}) {
    const UniformSeries a = sampled(0, step, n, 0.0), b = sampled(0, step, n, shift * step);
    const CorrelationPeak p = correlate_fft(a, b, 0.5);
    INFO("shift " << shift << " samples: found " << p.lag_samples);
    REQUIRE(p.found);
    CHECK(std::abs(p.lag_samples - shift) < 0.1);
    CHECK(p.lag_s == Approx(p.lag_samples * step));
    CHECK(p.correlation > 0.99);
    CHECK(p.second_correlation < p.correlation - 0.05);
  }
}

TEST_CASE("FFT offset: missing samples (gaps) neither move nor weaken the peak", "[calib][cam-imu]") {
  const double step = 0.005;
  UniformSeries a = sampled(0, step, 4000, 0.0);
  const UniformSeries b = sampled(0, step, 4000, 0.063);
  for (int i = 1000; i < 1300; ++i) a.valid[static_cast<std::size_t>(i)] = 0, a.values[static_cast<std::size_t>(i)] = 99;
  for (int i = 3000; i < 3100; ++i) a.valid[static_cast<std::size_t>(i)] = 0;
  const CorrelationPeak p = correlate_fft(a, b, 0.5);
  REQUIRE(p.found);
  CHECK(std::abs(p.lag_s - 0.063) < 0.1 * step);
  CHECK(p.correlation > 0.99);
}

TEST_CASE("FFT offset: unrelated signals correlate weakly, and series on different grids are refused", "[calib][cam-imu]") {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> noise(0.0, 1.0);
  UniformSeries a = sampled(0, 0.005, 4000, 0.0), b = a;
  for (double& v : b.values) v = noise(rng);
  const CorrelationPeak p = correlate_fft(a, b, 0.5);
  REQUIRE(p.found);
  CHECK(p.correlation < 0.2);
  UniformSeries c = a;
  c.t0_s = 0.001;
  CHECK_THROWS_AS(correlate_fft(a, c, 0.5), ConfigError);
}

// ---- Procrustes (eqs. 34-35) --------------------------------------------------

TEST_CASE("eqs. 34-35: two vectors turned 90 deg about z give exactly that rotation", "[calib][cam-imu]") {
  const std::vector<Eigen::Vector3d> b = {{1, 0, 0}, {0, 1, 0}}, c = {{0, 1, 0}, {-1, 0, 0}};
  const ProcrustesResult r = procrustes_rotation(c, b);
  Eigen::Matrix3d expected;
  expected << 0, -1, 0, 1, 0, 0, 0, 0, 1;
  CHECK((r.R - expected).norm() < 1e-12);
  CHECK_FALSE(r.reflection_prevented);
  CHECK_THROWS_AS(procrustes_rotation({{1, 0, 0}}, {{1, 0, 0}}), ConfigError);
}

TEST_CASE("eqs. 34-35: rotated noisy rates give the rotation within 0.1 deg, with a bias", "[calib][cam-imu]") {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> unit(0.0, 1.0);
  const Eigen::Matrix3d R0 = rot({0.3, -1.2, 2.0});
  const Eigen::Vector3d bias(0.01, -0.02, 0.005);
  std::vector<Eigen::Vector3d> b, c;
  for (int i = 0; i < 400; ++i) {
    const Eigen::Vector3d w(0.4 * unit(rng), 0.3 * unit(rng), 0.2 * unit(rng));
    b.push_back(w + bias);
    c.push_back(R0 * w + Eigen::Vector3d(unit(rng), unit(rng), unit(rng)) * 0.01);
  }
  const ProcrustesWithBias fit = procrustes_rotation_with_bias(c, b);
  CHECK(rotation_angle_between(fit.rotation.R, R0) < 0.1 * kDeg);
  CHECK(fit.rotation.R.determinant() == Approx(1.0));
  CHECK((fit.bias - bias).norm() < 0.003);
  // Without the bias term the same data fits worse.
  CHECK(rotation_angle_between(procrustes_rotation(c, b).R, R0) > rotation_angle_between(fit.rotation.R, R0));
}

TEST_CASE("eq. 35: the mirror case gives the best rotation, not the reflection", "[calib][cam-imu]") {
  // c = -b is a reflection (det -1). With the spread largest along x and
  // smallest along z, the best rotation turns x and y over and keeps z:
  // diag(-1, -1, 1), the D of eq. 35 flipping the weakest axis.
  const std::vector<Eigen::Vector3d> b = {{3, 0, 0}, {-3, 0, 0}, {0, 2, 0}, {0, -2, 0}, {0, 0, 0.5}, {0, 0, -0.5}};
  std::vector<Eigen::Vector3d> c;
  for (const auto& v : b) c.push_back(-v);
  const ProcrustesResult r = procrustes_rotation(c, b);
  CHECK(r.reflection_prevented);
  CHECK(r.R.determinant() == Approx(1.0));
  CHECK((r.R - Eigen::Vector3d(-1, -1, 1).asDiagonal().toDenseMatrix()).norm() < 1e-9);
}

TEST_CASE("excitation: RMS along the principal axes tells one axis from three", "[calib][cam-imu]") {
  std::vector<Eigen::Vector3d> one, three;
  const Eigen::Vector3d axis = Eigen::Vector3d(1, 2, 2) / 3.0;
  for (int i = 0; i < 200; ++i) {
    const double s = std::sin(0.1 * i);
    one.push_back(axis * s);
    three.emplace_back(s, std::cos(0.23 * i), 0.5 * std::sin(0.37 * i + 1));
  }
  const Eigen::Vector3d e1 = excitation(one), e3 = excitation(three);
  CHECK(e1[0] > 0.5);
  CHECK(e1[1] < 1e-6);  // zero but for the eigen solver's rounding (its square root)
  CHECK(e3[2] > 0.2);
}

TEST_CASE("T_BS: the estimated rotation with the translation kept or given, cam1 through the stereo extrinsics",
          "[calib][cam-imu]") {
  const Eigen::Matrix3d R_cam_imu = rot({0.1, -0.2, 1.5});
  cv::Matx44d current = cv::Matx44d::eye();
  current(0, 3) = 0.05, current(1, 3) = -0.01, current(2, 3) = 0.02;
  const cv::Matx44d kept = cam0_body_pose(R_cam_imu, cv::Matx44d::eye(), current, std::nullopt);
  for (int r = 0; r < 3; ++r) {
    CHECK(kept(r, 3) == current(r, 3));
    for (int c = 0; c < 3; ++c) CHECK(kept(r, c) == Approx(R_cam_imu(c, r)));
  }
  // Eq. 53's t: the IMU's origin in cam0. cam0's origin in the IMU then maps back onto it.
  const Eigen::Vector3d t(0.0477, -0.0068, -0.01524);
  const cv::Matx44d given = cam0_body_pose(R_cam_imu, cv::Matx44d::eye(), current, t);
  const Eigen::Vector3d cam_in_imu(given(0, 3), given(1, 3), given(2, 3));
  CHECK((R_cam_imu * cam_in_imu + t).norm() < 1e-12);
  StereoCalibration stereo;
  stereo.R = cv::Matx33d::eye();
  stereo.T = cv::Vec3d(-0.08, 0, 0);
  const cv::Matx44d right = cam1_body_pose(kept, stereo);
  // cam1's centre is 8 cm along cam0's x.
  const cv::Vec4d expected = kept * cv::Vec4d(0.08, 0, 0, 1);
  for (int r = 0; r < 3; ++r) CHECK(right(r, 3) == Approx(expected[r]));
}

// ---- the whole estimate on the simulator's exact motion -----------------------

struct Recording {
  std::vector<CameraOrientation> camera;
  std::vector<ImuSample> imu;
  Eigen::Matrix3d R_cam_imu;
  double offset_s = 0;
};

// The true cam0 orientations at the image stamps and the simulated IMU (noise, bias, 63 ms lag).
Recording exact_recording(const Json& overrides) {
  const sim::Simulator s(sim::resolve_options("calib-rotation", overrides));
  Recording r;
  for (int i = 0; i < s.frame_count(); ++i) {
    cv::Matx33d R;
    cv::Vec3d C;
    s.camera_pose(0, s.frame_time_s(i), R, C);
    r.camera.push_back({s.frame_stamp_ns(i), eigen(R), 0});
  }
  r.imu = s.imu_samples(true);
  const cv::Matx44d T = s.T_imu_cam0();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r.R_cam_imu(i, j) = T(j, i);
  r.offset_s = s.options().imu_time_offset_s;
  return r;
}

TEST_CASE("cam-imu: the simulator's exact orientations and IMU give the rotation and the 63 ms offset",
          "[calib][cam-imu]") {
  const Recording rec = exact_recording(testing::half_resolution(0));
  const CamImuResult r = calibrate_camera_imu(rec.camera, rec.imu, CamImuOptions{}, "exact");
  INFO("offset " << r.offset_s * 1e3 << " ms (FFT " << r.peak.lag_s * 1e3 << " ms), rotation error "
                 << rotation_angle_between(r.R_cam_imu, rec.R_cam_imu) / kDeg << " deg");
  CHECK(std::abs(r.peak.lag_s - rec.offset_s) < 0.001);
  CHECK(r.offset_refined);
  CHECK(std::abs(r.offset_s - rec.offset_s) < 0.001);
  CHECK(rotation_angle_between(r.R_cam_imu, rec.R_cam_imu) < 0.05 * kDeg);
  CHECK(r.still_bias);
  CHECK(r.excitation[2] > 0.1 * r.excitation[0]);
  CHECK(r.peak.correlation > 0.95);
  const Json j = to_json(r);
  CHECK(j["time_offset"]["offset_s"].get<double>() == r.offset_s);
  CHECK(j["rotation"]["R_cam0_imu"][2][2].get<double>() == r.R_cam_imu(2, 2));
}

TEST_CASE("cam-imu: refused: no IMU, too few frames, one axis only, a flat correlation", "[calib][cam-imu]") {
  const Recording rec = exact_recording(testing::half_resolution(400));
  auto message = [](const std::function<void()>& f) {
    try {
      f();
    } catch (const DataError& e) {
      return std::string(e.what());
    }
    return std::string("no DataError");
  };
  CHECK_THAT(message([&] { calibrate_camera_imu(rec.camera, {}, CamImuOptions{}, "seq"); }),
             Catch::Contains("seq: no IMU samples"));
  const std::vector<CameraOrientation> few(rec.camera.begin(), rec.camera.begin() + 20);
  CHECK_THAT(message([&] { calibrate_camera_imu(few, rec.imu, CamImuOptions{}, "seq"); }),
             Catch::Contains("too few frames"));
  // Yaw only (no hand roll or pitch): one axis.
  Json yaw_only = testing::half_resolution(400);
  yaw_only["vibration_deg"] = 0.0;
  const Recording yaw = exact_recording(yaw_only);
  CHECK_THAT(message([&] { calibrate_camera_imu(yaw.camera, yaw.imu, CamImuOptions{}, "seq"); }),
             Catch::Contains("rotation about one axis only"));
  // Standing still throughout.
  std::vector<CameraOrientation> still = rec.camera;
  for (auto& o : still) o.R_wc = rec.camera.front().R_wc;
  CHECK_THAT(message([&] { calibrate_camera_imu(still, rec.imu, CamImuOptions{}, "seq"); }),
             Catch::Contains("too little rotation"));
  // A gyro that is not the rig's: white noise of the motion's size.
  std::vector<ImuSample> other = rec.imu;
  std::mt19937_64 rng(3);
  std::normal_distribution<double> noise(0.0, 0.3);
  for (auto& s : other) s.gyro = cv::Vec3d(noise(rng), noise(rng), noise(rng));
  CHECK_THAT(message([&] { calibrate_camera_imu(rec.camera, other, CamImuOptions{}, "seq"); }),
             Catch::Contains("flat correlation"));
}

// ---- end to end: rendered images, stereo tracking ------------------------------

TEST_CASE("cam-imu: end to end on a rendered calib-rotation recording (half resolution, ideal detector)",
          "[calib][cam-imu][e2e]") {
  testing::TempDir dir("firebot-cam-imu");
  Json options = testing::half_resolution(300);  // 2 s still, 13 s turning
  options["thermal_time_constant_ms"] = 0.0;
  const sim::Simulator simulator(sim::resolve_options("calib-rotation", options));
  simulator.write(dir.path());
  CHECK(fs::exists(dir.path() / "truth.json"));
  const AslDataset dataset(dir.path());
  const CameraTrack track = track_camera(dataset, slam::slam_config_from_json(Json::object(), "built-in"), 0);
  CHECK(track.frames == 300);
  CHECK(static_cast<int>(track.orientations.size()) > 250);
  const CamImuResult r = calibrate_camera_imu(track.orientations, dataset.imu(), CamImuOptions{}, dir.path());
  Eigen::Matrix3d truth;
  const cv::Matx44d T = simulator.T_imu_cam0();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) truth(i, j) = T(j, i);
  const double error_deg = rotation_angle_between(r.R_cam_imu, truth) / kDeg;
  INFO("offset " << r.offset_s * 1e3 << " ms (FFT " << r.peak.lag_s * 1e3 << " ms), rotation error " << error_deg
                 << " deg, residual " << r.residual_rms_rad_s << " rad/s, tracking " << track.seconds << " s");
  CHECK(error_deg < 0.5);
  CHECK(std::abs(r.offset_s - simulator.options().imu_time_offset_s) < 0.002);
  CHECK(std::abs(r.peak.lag_s - simulator.options().imu_time_offset_s) < 0.003);  // |omega| alone: coarser
  WARN("end to end: offset " << r.offset_s * 1e3 << " ms, FFT " << r.peak.lag_s * 1e3 << " ms, rotation error "
                             << error_deg << " deg, tracking " << track.seconds << " s");
}

}  // namespace
}  // namespace firebot::calib

namespace firebot::report {
namespace {

TEST_CASE("line chart SVG: a NaN breaks the line, titles are escaped, one legend entry per series",
          "[calib][cam-imu][report]") {
  const LinePanel panel{"a < b", "t", "v", {{"one", {0, 1, 2, 3, 4}, {0, 1, std::nan(""), 3, 4}}, {"two", {0, 1}, {1, 0}}}};
  const std::string svg = line_chart_svg({panel});
  auto count = [&](const std::string& what) {
    std::size_t n = 0;
    for (auto p = svg.find(what); p != std::string::npos; p = svg.find(what, p + 1)) ++n;
    return n;
  };
  CHECK(count("<polyline") == 3);  // "one" in two pieces, "two" in one
  CHECK(svg.find("a &lt; b") != std::string::npos);
  CHECK(svg.find(">one<") != std::string::npos);
  CHECK(svg.find(">two<") != std::string::npos);
  CHECK(svg.rfind("</svg>") != std::string::npos);
}

}  // namespace
}  // namespace firebot::report
