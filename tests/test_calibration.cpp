// Tests of core/calibration: EuRoC and OpenCV calibration files, validation,
// stereo extrinsics from T_BS and rectification with the thesis calibration.

#include <catch2/catch.hpp>

#include <cmath>
#include <fstream>
#include <iterator>
#include <map>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "core/calibration.h"
#include "core/calibration_formats.h"
#include "core/error.h"
#include "tests/tests_support.h"

using namespace firebot;
using firebot::testing::TempDir;
using firebot::testing::write_text;

namespace {

// The real EuRoC MH_01 cam0 sensor.yaml values, in the file's own layout
// (no "%YAML:1.0" line, '#' comments, T_BS in block form over several lines).
const char* kEurocCam0Header = R"(# General sensor definitions.
sensor_type: camera
comment: VI-Sensor cam0 (MT9M034)

# Sensor extrinsics wrt. the body-frame.
T_BS:
  cols: 4
  rows: 4
  data: [0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975,
         0.999557249008, 0.0149672133247, 0.025715529948, -0.064676986768,
        -0.0257744366974, 0.00375618835797, 0.999660727178, 0.00981073058949,
         0.0, 0.0, 0.0, 1.0]

# Camera specific definitions.
)";

// The camera-specific keys of cam0, in file order; tests override or drop
// (empty value) one key at a time.
const std::vector<std::pair<std::string, std::string>> kEurocCam0Keys = {
    {"rate_hz", "20"},
    {"resolution", "[752, 480]"},
    {"camera_model", "pinhole"},
    {"intrinsics", "[458.654, 457.296, 367.215, 248.375] #fu, fv, cu, cv"},
    {"distortion_model", "radial-tangential"},
    {"distortion_coefficients", "[-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05]"}};

std::string euroc_cam0_text(const std::map<std::string, std::string>& overrides = {}) {
  std::string text = kEurocCam0Header;
  for (const auto& [key, value] : kEurocCam0Keys) {
    const auto it = overrides.find(key);
    const std::string v = it == overrides.end() ? value : it->second;
    if (!v.empty()) text += key + ": " + v + "\n";
  }
  return text;
}

// The real EuRoC MH_01 imu0 sensor.yaml.
const char* kEurocImu0 = R"(#Default imu sensor yaml file
sensor_type: imu
comment: VI-Sensor IMU (ADIS16448)

# Sensor extrinsics wrt. the body-frame.
T_BS:
  cols: 4
  rows: 4
  data: [1.0, 0.0, 0.0, 0.0,
         0.0, 1.0, 0.0, 0.0,
         0.0, 0.0, 1.0, 0.0,
         0.0, 0.0, 0.0, 1.0]
rate_hz: 200

# inertial sensor noise model parameters (static)
gyroscope_noise_density: 1.6968e-04     # [ rad / s / sqrt(Hz) ]   ( gyro "white noise" )
gyroscope_random_walk: 1.9393e-05       # [ rad / s^2 / sqrt(Hz) ] ( gyro bias diffusion )
accelerometer_noise_density: 2.0000e-3  # [ m / s^2 / sqrt(Hz) ]   ( accel "white noise" )
accelerometer_random_walk: 3.0000e-3    # [ m / s^3 / sqrt(Hz) ]   ( accel bias diffusion )
)";

// EuRoC MH_01 cam1 T_BS (row-major), for the real stereo pair.
const double kEurocCam1T_BS[16] = {
    0.0125552670891,  -0.999755099723, 0.0182237714554, -0.0198435579556,
    0.999598781151,   0.0130119051815, 0.0251588363115, 0.0453689425024,
    -0.0253898008918, 0.0179005838253, 0.999517347078,  0.00786212447038,
    0.0,              0.0,             0.0,             1.0};

cv::Matx44d pose(const cv::Matx33d& R, const cv::Vec3d& t) {
  return {R(0, 0), R(0, 1), R(0, 2), t[0], R(1, 0), R(1, 1), R(1, 2), t[1],
          R(2, 0), R(2, 1), R(2, 2), t[2], 0.0,     0.0,     0.0,     1.0};
}

// A small valid pinhole camera; tests break one value at a time.
CameraModel simple_camera(cv::Size size = {640, 512}) {
  CameraModel camera;
  camera.resolution = size;
  camera.K = cv::Matx33d(400, 0, size.width / 2.0, 0, 400, size.height / 2.0, 0, 0, 1);
  camera.distortion = {0.0, 0.0, 0.0, 0.0};
  return camera;
}

StereoCalibration simple_stereo() {
  StereoCalibration stereo;
  stereo.left = simple_camera();
  stereo.right = simple_camera();
  stereo.T = cv::Vec3d(-0.1, 0.0, 0.0);
  return stereo;
}

// The printed thesis R (eq. 49) is rounded to 4 decimals, so it is only
// orthonormal to ~1e-4; the nearest rotation is U V^T of its SVD.
cv::Matx33d nearest_rotation(const cv::Matx33d& M) {
  const cv::SVD svd{cv::Mat(M)};
  cv::Matx33d R = cv::Mat(svd.u * svd.vt);
  REQUIRE(cv::determinant(R) > 0.0);
  return R;
}

const cv::Matx33d kThesisRPrinted(0.9999, 0.0052, 0.0102,    //
                                  -0.0053, 0.9999, 0.0111,   //
                                  -0.0101, -0.0112, 0.9999);

// The thesis calibration (eqs. 47-50) with made-up but realistic thermal
// lens distortion (monotonic over the whole image, so every raw pixel has a
// unique undistorted position).
StereoCalibration thesis_stereo() {
  StereoCalibration stereo;
  stereo.left.resolution = stereo.right.resolution = cv::Size(640, 512);
  stereo.left.K = cv::Matx33d(408, 0, 326, 0, 410, 258, 0, 0, 1);
  stereo.right.K = cv::Matx33d(408, 0, 315, 0, 410, 253, 0, 0, 1);
  stereo.left.distortion = {-0.25, 0.08, 0.001, -0.001, 0.01};
  stereo.right.distortion = {-0.24, 0.07, -0.0005, 0.0008, 0.008};
  stereo.R = nearest_rotation(kThesisRPrinted);
  stereo.T = cv::Vec3d(-8.122e-2, 3.094e-6, 3.895e-3);
  return stereo;
}

// 3D points (left camera frame, 1-10 m deep) seen by both raw images, with
// their raw pixel positions in each.
struct SyntheticView {
  std::vector<cv::Point3d> points;
  std::vector<cv::Point2d> left, right;
};

bool inside(const cv::Point2d& p, const cv::Size& size) {
  return p.x >= 0.0 && p.y >= 0.0 && p.x <= size.width - 1.0 && p.y <= size.height - 1.0;
}

SyntheticView synthetic_view(const StereoCalibration& s) {
  std::vector<cv::Point3d> candidates;
  for (const double z : {1.0, 1.7, 3.0, 5.5, 10.0}) {
    for (double u = -40; u <= 680; u += 40) {
      for (double v = -40; v <= 550; v += 40) {
        candidates.emplace_back((u - 326) / 408 * z, (v - 258) / 410 * z, z);
      }
    }
  }
  cv::Vec3d rvec;
  cv::Rodrigues(s.R, rvec);
  std::vector<cv::Point2d> left, right;
  cv::projectPoints(candidates, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), s.left.K,
                    s.left.distortion, left);
  cv::projectPoints(candidates, rvec, s.T, s.right.K, s.right.distortion, right);
  SyntheticView view;
  for (std::size_t i = 0; i < candidates.size(); ++i) {
    if (!inside(left[i], s.left.resolution) || !inside(right[i], s.right.resolution)) continue;
    view.points.push_back(candidates[i]);
    view.left.push_back(left[i]);
    view.right.push_back(right[i]);
  }
  return view;
}

// Raw pixels -> rectified pixels, iterating the undistortion to convergence
// (OpenCV's default 5 iterations are not enough near the corners).
std::vector<cv::Point2d> rectify_points(const std::vector<cv::Point2d>& raw,
                                        const CameraModel& camera, const cv::Matx33d& R,
                                        const cv::Matx34d& P) {
  std::vector<cv::Point2d> out;
  const cv::TermCriteria criteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 200, 1e-12);
  cv::undistortPoints(raw, out, camera.K, camera.distortion, R, P, criteria);
  return out;
}

// Where the remap maps send rectified pixel p (bilinear between pixels).
cv::Point2d map_lookup(const cv::Mat& map1, const cv::Mat& map2, const cv::Point2d& p) {
  cv::Mat map_x, map_y, px, py;
  cv::convertMaps(map1, map2, map_x, map_y, CV_32FC1);
  const cv::Point2f at(static_cast<float>(p.x), static_cast<float>(p.y));
  cv::getRectSubPix(map_x, cv::Size(1, 1), at, px);
  cv::getRectSubPix(map_y, cv::Size(1, 1), at, py);
  return {px.at<float>(0, 0), py.at<float>(0, 0)};
}

template <int m, int n>
void check_same(const cv::Matx<double, m, n>& a, const cv::Matx<double, m, n>& b) {
  for (int i = 0; i < m * n; ++i) CHECK(a.val[i] == b.val[i]);
}

}  // namespace

// ---------------------------------------------------------------------------
// 1. Reading EuRoC files
// ---------------------------------------------------------------------------

TEST_CASE("read_euroc_camera parses the EuRoC MH_01 cam0 sensor.yaml", "[calibration]") {
  TempDir dir("calib");
  const auto file = dir.path() / "sensor.yaml";
  write_text(file, euroc_cam0_text());
  const CameraModel cam = read_euroc_camera(file);

  CHECK(cam.resolution == cv::Size(752, 480));
  // K = [fu 0 cu; 0 fv cv; 0 0 1] from intrinsics [fu, fv, cu, cv].
  check_same(cam.K, cv::Matx33d(458.654, 0, 367.215, 0, 457.296, 248.375, 0, 0, 1));
  CHECK(cam.distortion ==
        std::vector<double>{-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05});
  CHECK(cam.distortion_model == "radial-tangential");
  CHECK(cam.rate_hz == 20.0);
  // T_BS data is row-major: the translation is the 4th, 8th, 12th value.
  CHECK(cam.T_BS(0, 0) == 0.0148655429818);
  CHECK(cam.T_BS(0, 1) == -0.999880929698);
  CHECK(cam.T_BS(1, 0) == 0.999557249008);
  CHECK(cam.T_BS(0, 3) == -0.0216401454975);
  CHECK(cam.T_BS(1, 3) == -0.064676986768);
  CHECK(cam.T_BS(2, 3) == 0.00981073058949);
  CHECK(cam.T_BS(2, 2) == 0.999660727178);
  CHECK(cam.T_BS(3, 3) == 1.0);
}

TEST_CASE("read_euroc_camera accepts 5 coefficients, 'radtan' and a %YAML header",
          "[calibration]") {
  TempDir dir("calib");
  const auto file = dir.path() / "sensor.yaml";
  write_text(file, "%YAML:1.0\n" + euroc_cam0_text({{"distortion_model", "radtan"},
                                                    {"distortion_coefficients",
                                                     "[-0.3, 0.1, 0.001, -0.001, -0.02]"},
                                                    {"rate_hz", ""},
                                                    {"camera_model", ""}}));
  const CameraModel cam = read_euroc_camera(file);
  CHECK(cam.distortion == std::vector<double>{-0.3, 0.1, 0.001, -0.001, -0.02});
  CHECK(cam.distortion_model == "radial-tangential");
  CHECK(cam.rate_hz == 0.0);  // optional: 0 = unknown
}

TEST_CASE("read_euroc_imu parses the EuRoC MH_01 imu0 sensor.yaml", "[calibration]") {
  TempDir dir("calib");
  const auto file = dir.path() / "sensor.yaml";
  write_text(file, kEurocImu0);
  const ImuModel imu = read_euroc_imu(file);
  CHECK(imu.rate_hz == 200.0);
  CHECK(imu.gyroscope_noise_density == 1.6968e-04);
  CHECK(imu.gyroscope_random_walk == 1.9393e-05);
  CHECK(imu.accelerometer_noise_density == 2.0e-3);
  CHECK(imu.accelerometer_random_walk == 3.0e-3);
  check_same(imu.T_BS, cv::Matx44d::eye());
}

// ---------------------------------------------------------------------------
// 2. Round trips
// ---------------------------------------------------------------------------

TEST_CASE("EuRoC camera and IMU files round-trip exactly", "[calibration]") {
  TempDir dir("calib");
  SECTION("camera") {
    CameraModel cam = simple_camera({752, 480});
    cam.K = cv::Matx33d(458.654 + 1.0 / 3.0, 0, 367.215, 0, 457.296, M_PI * 79, 0, 0, 1);
    cam.distortion = {-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05, 1e-300};
    cam.rate_hz = 20.0;
    cam.T_BS = pose(nearest_rotation(kThesisRPrinted), cv::Vec3d(-0.1 / 3.0, 1e-17, 2.0));
    const auto file = dir.path() / "cam.yaml";
    write_euroc_camera(file, cam, "thermal \"left\": # not a comment");
    const CameraModel back = read_euroc_camera(file);
    CHECK(back.resolution == cam.resolution);
    check_same(back.K, cam.K);
    CHECK(back.distortion == cam.distortion);
    CHECK(back.distortion_model == cam.distortion_model);
    CHECK(back.rate_hz == cam.rate_hz);
    check_same(back.T_BS, cam.T_BS);
  }
  SECTION("imu") {
    ImuModel imu;
    imu.gyroscope_noise_density = 1.6968e-04 / 3.0;
    imu.gyroscope_random_walk = 1.9393e-05;
    imu.accelerometer_noise_density = 2.0e-3;
    imu.accelerometer_random_walk = 0.0;
    imu.rate_hz = 200.0;
    imu.T_BS = pose(cv::Matx33d::eye(), cv::Vec3d(0.01, -0.02, 1.0 / 7.0));
    const auto file = dir.path() / "imu.yaml";
    write_euroc_imu(file, imu);
    const ImuModel back = read_euroc_imu(file);
    CHECK(back.gyroscope_noise_density == imu.gyroscope_noise_density);
    CHECK(back.gyroscope_random_walk == imu.gyroscope_random_walk);
    CHECK(back.accelerometer_noise_density == imu.accelerometer_noise_density);
    CHECK(back.accelerometer_random_walk == imu.accelerometer_random_walk);
    CHECK(back.rate_hz == imu.rate_hz);
    check_same(back.T_BS, imu.T_BS);
  }
}

TEST_CASE("OpenCV stereo files round-trip in YAML, XML and JSON", "[calibration]") {
  TempDir dir("calib");
  const StereoCalibration stereo = thesis_stereo();
  for (const char* name : {"stereo.yaml", "stereo.xml", "stereo.json"}) {
    INFO(name);
    const auto file = dir.path() / name;
    write_opencv_stereo(file, stereo);
    const StereoCalibration back = read_opencv_stereo(file);
    CHECK(back.left.resolution == stereo.left.resolution);
    CHECK(back.right.resolution == stereo.right.resolution);
    check_same(back.left.K, stereo.left.K);
    check_same(back.right.K, stereo.right.K);
    CHECK(back.left.distortion == stereo.left.distortion);
    CHECK(back.right.distortion == stereo.right.distortion);
    check_same(back.R, stereo.R);
    CHECK(back.T == stereo.T);
    // The right T_BS (body = left camera) gives back R, T via EuRoC's rule.
    const StereoCalibration again = stereo_from_euroc(back.left, back.right);
    CHECK(cv::norm(cv::Mat(again.R), cv::Mat(stereo.R), cv::NORM_INF) < 1e-15);
    CHECK(cv::norm(again.T - stereo.T, cv::NORM_INF) < 1e-15);
  }
}

TEST_CASE("an XML stereo file whose declaration quotes with ' reads (both quotes are XML)", "[calibration]") {
  TempDir dir("calib");
  const auto file = dir.path() / "stereo.xml";
  write_opencv_stereo(file, thesis_stereo());
  std::ifstream in(file);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  in.close();
  const std::size_t end = text.find("?>");
  REQUIRE(text.rfind("<?xml", 0) == 0);
  text.replace(0, end + 2, "<?xml version='1.0'?>");
  std::ofstream(file) << text;
  CHECK(read_opencv_stereo(file).left.resolution == thesis_stereo().left.resolution);
  text.replace(0, text.find("?>") + 2, "<?xml version='1.0\"?>");  // mismatched quotes stay refused
  std::ofstream(file) << text;
  CHECK_THROWS_WITH(read_opencv_stereo(file), Catch::Contains("malformed XML declaration"));
}

TEST_CASE("read_opencv_stereo accepts row and column distortion vectors", "[calibration]") {
  TempDir dir("calib");
  const auto file = dir.path() / "stereo.yaml";
  {
    cv::FileStorage out(file.string(), cv::FileStorage::WRITE);
    out << "image_width" << 640 << "image_height" << 512;
    out << "K1" << cv::Mat(cv::Matx33d(400, 0, 320, 0, 400, 256, 0, 0, 1));
    out << "D1" << cv::Mat(cv::Matx41d(-0.1, 0.01, 0.0, 0.0));  // 4x1
    out << "K2" << cv::Mat(cv::Matx33f(401, 0, 321, 0, 401, 255, 0, 0, 1));  // float works too
    out << "D2" << cv::Mat(cv::Matx<double, 1, 5>(-0.1, 0.01, 0.0, 0.0, 0.001));  // 1x5
    out << "R" << cv::Mat(cv::Matx33d::eye()) << "T" << cv::Mat(cv::Matx13d(-0.08, 0, 0));
  }
  const StereoCalibration s = read_opencv_stereo(file);
  CHECK(s.left.distortion == std::vector<double>{-0.1, 0.01, 0.0, 0.0});
  CHECK(s.right.distortion == std::vector<double>{-0.1, 0.01, 0.0, 0.0, 0.001});
  CHECK(s.right.K(0, 0) == 401.0);
  CHECK(s.T == cv::Vec3d(-0.08, 0, 0));
}

// ---------------------------------------------------------------------------
// 3. Stereo extrinsics from T_BS
// ---------------------------------------------------------------------------

TEST_CASE("stereo_from_euroc: hand-computed cases", "[calibration]") {
  CameraModel left = simple_camera(), right = simple_camera();

  SECTION("right camera 8 cm along body x") {
    // p_right = p_B - (0.08, 0, 0) for the left camera at the body origin.
    right.T_BS = pose(cv::Matx33d::eye(), cv::Vec3d(0.08, 0, 0));
    const StereoCalibration s = stereo_from_euroc(left, right);
    check_same(s.R, cv::Matx33d::eye());
    CHECK(s.T[0] == Approx(-0.08).margin(1e-15));
    CHECK(s.T[1] == Approx(0.0).margin(1e-15));
    CHECK(s.T[2] == Approx(0.0).margin(1e-15));
  }
  SECTION("both cameras offset: only the relative pose matters") {
    left.T_BS = pose(cv::Matx33d::eye(), cv::Vec3d(0.0, 0.05, 0.2));
    right.T_BS = pose(cv::Matx33d::eye(), cv::Vec3d(0.08, 0.05, 0.2));
    const StereoCalibration s = stereo_from_euroc(left, right);
    CHECK(cv::norm(s.T - cv::Vec3d(-0.08, 0, 0)) < 1e-15);
  }
  SECTION("right camera rotated +90 deg about z and 0.1 m along x") {
    // R_BS = Rz(90) so R = R_BS^T = Rz(-90) and T = -R_BS^T t = (0, 0.1, 0).
    // Check on a point: p_B = (1, 0, 0) -> p_right = Rz(-90) (0.9, 0, 0) = (0, -0.9, 0).
    const cv::Matx33d Rz90(0, -1, 0, 1, 0, 0, 0, 0, 1);
    right.T_BS = pose(Rz90, cv::Vec3d(0.1, 0, 0));
    const StereoCalibration s = stereo_from_euroc(left, right);
    check_same(s.R, cv::Matx33d(0, 1, 0, -1, 0, 0, 0, 0, 1));
    CHECK(cv::norm(s.T - cv::Vec3d(0, 0.1, 0)) < 1e-15);
    const cv::Vec3d p_right = s.R * cv::Vec3d(1, 0, 0) + s.T;
    CHECK(cv::norm(p_right - cv::Vec3d(0, -0.9, 0)) < 1e-15);
  }
  SECTION("real EuRoC cam0/cam1: 11 cm baseline along the camera x axis") {
    TempDir dir("calib");
    write_text(dir.path() / "cam0.yaml", euroc_cam0_text());
    left = read_euroc_camera(dir.path() / "cam0.yaml");
    right = left;
    std::copy(std::begin(kEurocCam1T_BS), std::end(kEurocCam1T_BS), right.T_BS.val);
    const StereoCalibration s = stereo_from_euroc(left, right);
    // Camera centres differ by about 0.110 m in the body frame (y axis),
    // which is the x axis of both cameras: the right camera sits at +x.
    CHECK(cv::norm(s.T) == Approx(0.1101).margin(2e-4));
    CHECK(s.T[0] == Approx(-0.1101).margin(5e-4));
    CHECK(std::abs(s.T[1]) < 2e-3);
    CHECK(std::abs(s.T[2]) < 2e-3);
    CHECK(s.R(0, 0) > 0.9999);  // nearly parallel cameras
  }
}

// ---------------------------------------------------------------------------
// 4. Rectification with the thesis calibration
// ---------------------------------------------------------------------------

TEST_CASE("the printed thesis R is rounded: validate rejects it until orthonormalised",
          "[calibration]") {
  StereoCalibration s = thesis_stereo();
  s.R = kThesisRPrinted;  // |R^T R - I| ~ 7e-5 > 1e-6
  CHECK_THROWS_AS(validate(s, "thesis"), CalibrationError);
  s.R = nearest_rotation(kThesisRPrinted);
  CHECK_NOTHROW(validate(s, "thesis"));
  // The correction is within the printed rounding (5e-5 per entry, ~1e-4 slack).
  CHECK(cv::norm(cv::Mat(s.R), cv::Mat(kThesisRPrinted), cv::NORM_INF) < 1e-4);
}

TEST_CASE("build_rectification with the thesis calibration aligns rows", "[calibration]") {
  const StereoCalibration s = thesis_stereo();
  const Rectification rect = build_rectification(s);  // alpha 0.2 as in the thesis
  CHECK(rect.size == cv::Size(640, 512));
  CHECK(rect.alpha == 0.2);
  REQUIRE(rect.map1_left.type() == CV_16SC2);
  CHECK(rect.map1_left.size() == rect.size);
  CHECK(rect.map1_right.size() == rect.size);

  // Baseline = |T| = sqrt(0.08122^2 + 0.003895^2) = 0.081313 m.
  CHECK(rect.baseline == Approx(0.0812).margin(1e-3));
  CHECK(rect.baseline == Approx(cv::norm(s.T)).epsilon(1e-9));
  // Both rectified cameras share f and the principal row (zero disparity flag).
  CHECK(rect.P1(0, 0) == rect.P2(0, 0));
  CHECK(rect.P1(1, 2) == rect.P2(1, 2));
  CHECK(rect.P1(0, 2) == rect.P2(0, 2));

  const SyntheticView view = synthetic_view(s);
  REQUIRE(view.points.size() > 200);
  const auto left = rectify_points(view.left, s.left, rect.R1, rect.P1);
  const auto right = rectify_points(view.right, s.right, rect.R2, rect.P2);
  double max_dy = 0.0, max_depth_error = 0.0;
  for (std::size_t i = 0; i < left.size(); ++i) {
    max_dy = std::max(max_dy, std::abs(left[i].y - right[i].y));
    // Depth from disparity, Z = f B / d, equals the depth in the rotated
    // (rectified) left frame: checks the sign and size of the baseline.
    const double disparity = left[i].x - right[i].x;
    REQUIRE(disparity > 0.0);
    const cv::Vec3d p = rect.R1 * cv::Vec3d(view.points[i].x, view.points[i].y, view.points[i].z);
    const double z = rect.P1(0, 0) * rect.baseline / disparity;
    max_depth_error = std::max(max_depth_error, std::abs(z - p[2]) / p[2]);
  }
  INFO("points " << left.size() << ", max |dy| " << max_dy << " px, max depth error "
                 << max_depth_error);
  CHECK(max_dy < 0.1);
  CHECK(max_depth_error < 1e-3);
}

TEST_CASE("rectification maps point back to the raw pixels", "[calibration]") {
  const StereoCalibration s = thesis_stereo();
  const Rectification rect = build_rectification(s);
  const SyntheticView view = synthetic_view(s);
  const auto left = rectify_points(view.left, s.left, rect.R1, rect.P1);
  const auto right = rectify_points(view.right, s.right, rect.R2, rect.P2);
  double max_error = 0.0;
  int checked = 0;
  for (std::size_t i = 0; i < left.size(); i += 7) {
    if (!inside(left[i], rect.size) || !inside(right[i], rect.size)) continue;
    const cv::Point2d raw_l = map_lookup(rect.map1_left, rect.map2_left, left[i]);
    const cv::Point2d raw_r = map_lookup(rect.map1_right, rect.map2_right, right[i]);
    max_error = std::max({max_error, cv::norm(raw_l - view.left[i]), cv::norm(raw_r - view.right[i])});
    ++checked;
  }
  INFO("checked " << checked << " points, max error " << max_error << " px");
  REQUIRE(checked > 10);
  CHECK(max_error < 0.5);
}

TEST_CASE("write_rectification stores what OpenCV users need", "[calibration]") {
  TempDir dir("calib");
  const Rectification rect = build_rectification(thesis_stereo(), 0.0);
  const auto file = dir.path() / "rectification.yaml";
  write_rectification(file, rect);
  cv::FileStorage in(file.string(), cv::FileStorage::READ);
  REQUIRE(in.isOpened());
  CHECK(static_cast<int>(in["image_width"]) == 640);
  CHECK(static_cast<int>(in["image_height"]) == 512);
  CHECK(static_cast<double>(in["alpha"]) == 0.0);
  CHECK(static_cast<double>(in["baseline"]) == rect.baseline);
  cv::Mat P2, Q, R1;
  in["P2"] >> P2;
  in["Q"] >> Q;
  in["R1"] >> R1;
  CHECK(cv::norm(P2, cv::Mat(rect.P2), cv::NORM_INF) == 0.0);
  CHECK(cv::norm(Q, cv::Mat(rect.Q), cv::NORM_INF) == 0.0);
  CHECK(cv::norm(R1, cv::Mat(rect.R1), cv::NORM_INF) == 0.0);
}

// ---------------------------------------------------------------------------
// 5. Rectifying images and masks
// ---------------------------------------------------------------------------

TEST_CASE("rectify_left/right keep the size and masks mark pixels without a source",
          "[calibration]") {
  const StereoCalibration s = thesis_stereo();

  SECTION("images keep size and type") {
    const Rectification rect = build_rectification(s);
    cv::Mat image(512, 640, CV_16UC1);
    cv::randu(image, 0, 65535);
    const cv::Mat left = rect.rectify_left(image);
    const cv::Mat right = rect.rectify_right(image);
    CHECK(left.size() == cv::Size(640, 512));
    CHECK(left.type() == CV_16UC1);
    CHECK(right.size() == cv::Size(640, 512));
  }
  SECTION("alpha = 1 keeps all source pixels, so the mask has empty borders") {
    const Rectification rect = build_rectification(s, 1.0);
    const cv::Mat all_usable(512, 640, CV_8UC1, cv::Scalar(255));
    const cv::Mat mask = rect.rectify_left(all_usable, true);
    REQUIRE(mask.size() == rect.size);
    // Nearest neighbour: only 0 and 255, no interpolated grey.
    CHECK(cv::countNonZero((mask != 0) & (mask != 255)) == 0);
    // Each rectified pixel is 0 exactly when the maps fall outside the raw
    // image (pixels within 1 px of the raw border are left out of the check).
    cv::Mat map_x, map_y;
    cv::convertMaps(rect.map1_left, rect.map2_left, map_x, map_y, CV_32FC1);
    int wrong = 0, outside = 0;
    for (int y = 0; y < mask.rows; ++y) {
      for (int x = 0; x < mask.cols; ++x) {
        const float sx = map_x.at<float>(y, x), sy = map_y.at<float>(y, x);
        const bool out = sx < -1.0f || sy < -1.0f || sx > 640.0f || sy > 512.0f;
        const bool in = sx > 1.0f && sy > 1.0f && sx < 638.0f && sy < 510.0f;
        const uchar value = mask.at<uchar>(y, x);
        outside += out;
        wrong += (out && value != 0) || (in && value != 255);
      }
    }
    CHECK(wrong == 0);
    CHECK(outside > 1000);  // a real black border, not a rounding artefact
    CHECK(cv::countNonZero(mask == 0) >= outside);
    // Barrel distortion + alpha 1: the corners of the rectified image map
    // outside the raw image.
    for (const cv::Point corner : {cv::Point(0, 0), cv::Point(639, 0), cv::Point(0, 511),
                                   cv::Point(639, 511)}) {
      CHECK(mask.at<uchar>(corner) == 0);
    }
  }
  SECTION("masks take the nearest source pixel (rounded, not floored)") {
    // Raw mask usable on columns 0..319 only. A rectified pixel whose source
    // x is below 319.5 has nearest source column <= 319, so it is usable;
    // from 319.5 on it is not. Fixed-point nearest remap would floor and
    // shift the edge by up to a pixel.
    const Rectification rect = build_rectification(s);
    cv::Mat raw(512, 640, CV_8UC1, cv::Scalar(0));
    raw.colRange(0, 320).setTo(255);
    const cv::Mat mask = rect.rectify_left(raw, true);
    cv::Mat map_x, map_y;
    cv::convertMaps(rect.map1_left, rect.map2_left, map_x, map_y, CV_32FC1);
    int wrong = 0, near_edge = 0;
    for (int y = 0; y < mask.rows; ++y) {
      for (int x = 0; x < mask.cols; ++x) {
        const float sx = map_x.at<float>(y, x), sy = map_y.at<float>(y, x);
        if (sy < 1.0f || sy > 510.0f || std::abs(sx - 319.5f) < 0.01f) continue;
        near_edge += sx > 319.5f && sx < 320.0f;  // where floor and round differ
        wrong += mask.at<uchar>(y, x) != (sx < 319.5f ? 255 : 0);
      }
    }
    CHECK(near_edge > 50);
    CHECK(wrong == 0);
  }
  SECTION("alpha = 0 keeps only valid pixels, so the mask is (almost) full") {
    const Rectification rect = build_rectification(s, 0.0);
    const cv::Mat mask = rect.rectify_right(cv::Mat(512, 640, CV_8UC1, cv::Scalar(255)), true);
    CHECK(cv::countNonZero(mask) > 0.99 * 640 * 512);
  }
  SECTION("a wrong image size is a CalibrationError naming both sizes") {
    const Rectification rect = build_rectification(s);
    const cv::Mat small(256, 320, CV_8UC1, cv::Scalar(0));
    CHECK_THROWS_AS(rect.rectify_left(small), CalibrationError);
    CHECK_THROWS_WITH(rect.rectify_right(small, true),
                      Catch::Contains("320x256") && Catch::Contains("640x512"));
  }
  SECTION("an unbuilt rectification is an error, not a crash") {
    const Rectification empty;
    CHECK_THROWS_AS(empty.rectify_left(cv::Mat()), CalibrationError);
  }
}

// ---------------------------------------------------------------------------
// 6. Invalid input: each gives its error type and a message to act on
// ---------------------------------------------------------------------------

TEST_CASE("invalid EuRoC files give DataError or CalibrationError", "[calibration]") {
  TempDir dir("calib");
  const auto file = dir.path() / "sensor.yaml";
  const std::string path = file.string();

  SECTION("missing file") {
    CHECK_THROWS_AS(read_euroc_camera(file), DataError);
    CHECK_THROWS_WITH(read_euroc_camera(file), Catch::Contains(path) && Catch::Contains("not found"));
    CHECK_THROWS_WITH(read_euroc_imu(file), Catch::Contains(path));
    CHECK_THROWS_WITH(read_opencv_stereo(file), Catch::Contains(path));
  }
  SECTION("a folder instead of a file") {
    CHECK_THROWS_WITH(read_euroc_camera(dir.path()), Catch::Contains("folder"));
  }
  SECTION("malformed YAML (garbage text)") {
    write_text(file, "this is : : not yaml [[[\n{{ }\n");
    CHECK_THROWS_AS(read_euroc_camera(file), DataError);
    CHECK_THROWS_WITH(read_euroc_camera(file), Catch::Contains(path) && Catch::Contains("malformed"));
  }
  SECTION("plain words, not key: value lines") {
    write_text(file, "just some words\n");
    CHECK_THROWS_AS(read_euroc_camera(file), DataError);
  }
  SECTION("empty file") {
    write_text(file, "");
    CHECK_THROWS_WITH(read_euroc_camera(file), Catch::Contains(path) && Catch::Contains("empty"));
  }
  SECTION("missing key") {
    for (const char* key : {"intrinsics", "resolution", "distortion_coefficients",
                            "distortion_model"}) {
      write_text(file, euroc_cam0_text({{key, ""}}));
      CHECK_THROWS_AS(read_euroc_camera(file), DataError);
      CHECK_THROWS_WITH(read_euroc_camera(file), Catch::Contains(path) && Catch::Contains(key));
    }
    std::string imu = kEurocImu0;
    imu.replace(imu.find("rate_hz"), 7, "rate");
    write_text(file, imu);
    CHECK_THROWS_WITH(read_euroc_imu(file), Catch::Contains("missing key 'rate_hz'"));
  }
  SECTION("missing T_BS") {
    write_text(file, "resolution: [752, 480]\nintrinsics: [1, 1, 1, 1]\n");
    CHECK_THROWS_WITH(read_euroc_camera(file), Catch::Contains("T_BS"));
  }
  SECTION("ill-typed value names the key and its line") {
    write_text(file, euroc_cam0_text({{"intrinsics", "[458.654, 457.296, 367.215]"}}));
    // intrinsics is on line 18 of the cam0 text.
    CHECK_THROWS_WITH(read_euroc_camera(file),
                      Catch::Contains(path + ":18:") && Catch::Contains("intrinsics") &&
                          Catch::Contains("expected 4 numbers, found 3"));
    write_text(file, euroc_cam0_text({{"resolution", "[752.5, 480]"}}));
    CHECK_THROWS_AS(read_euroc_camera(file), DataError);
    write_text(file, euroc_cam0_text({{"rate_hz", "fast"}}));
    CHECK_THROWS_WITH(read_euroc_camera(file), Catch::Contains("rate_hz"));
  }
  SECTION("NaN in intrinsics") {
    write_text(file, euroc_cam0_text({{"intrinsics", "[.nan, 457.296, 367.215, 248.375]"}}));
    CHECK_THROWS_AS(read_euroc_camera(file), CalibrationError);
    CHECK_THROWS_WITH(read_euroc_camera(file), Catch::Contains(path) && Catch::Contains("non-finite"));
  }
  SECTION("fu = 0") {
    write_text(file, euroc_cam0_text({{"intrinsics", "[0, 457.296, 367.215, 248.375]"}}));
    CHECK_THROWS_AS(read_euroc_camera(file), CalibrationError);
    CHECK_THROWS_WITH(read_euroc_camera(file), Catch::Contains(path) && Catch::Contains("fu = 0"));
  }
  SECTION("distortion with 3 values") {
    write_text(file, euroc_cam0_text({{"distortion_coefficients", "[-0.28, 0.07, 0.0002]"}}));
    CHECK_THROWS_AS(read_euroc_camera(file), CalibrationError);
    CHECK_THROWS_WITH(read_euroc_camera(file), Catch::Contains("3 coefficients"));
  }
  SECTION("unknown distortion model") {
    // Kalibr's FOV model is not one of core/camera_models.h; the message
    // lists the models that are.
    write_text(file, euroc_cam0_text({{"distortion_model", "fov"}}));
    CHECK_THROWS_AS(read_euroc_camera(file), CalibrationError);
    CHECK_THROWS_WITH(read_euroc_camera(file), Catch::Contains(path) && Catch::Contains("'fov'") &&
                                                   Catch::Contains("equidistant"));
  }
  SECTION("equidistant with the cam0 coefficients is accepted") {
    write_text(file, euroc_cam0_text({{"distortion_model", "equidistant"}}));
    CHECK(read_euroc_camera(file).distortion_model == "equidistant");
  }
  SECTION("camera model other than pinhole") {
    write_text(file, euroc_cam0_text({{"camera_model", "omni"}}));
    CHECK_THROWS_WITH(read_euroc_camera(file), Catch::Contains(path) && Catch::Contains("omni"));
  }
  SECTION("T_BS scaled by 2 is not a rotation") {
    std::string text = euroc_cam0_text();
    text.replace(text.find("0.0148655429818"), 15, "0.0297310859636");  // first column x2
    text.replace(text.find("0.999557249008"), 14, "1.999114498016");
    text.replace(text.find("-0.0257744366974"), 16, "-0.0515488733948");
    write_text(file, text);
    CHECK_THROWS_AS(read_euroc_camera(file), CalibrationError);
    CHECK_THROWS_WITH(read_euroc_camera(file), Catch::Contains("T_BS rotation is not a rotation"));
  }
  SECTION("T_BS with 15 values") {
    std::string text = euroc_cam0_text();
    text.replace(text.find("0.0, 0.0, 0.0, 1.0"), 18, "0.0, 0.0, 1.0");
    write_text(file, text);
    CHECK_THROWS_WITH(read_euroc_camera(file), Catch::Contains("T_BS") && Catch::Contains("16"));
  }
  SECTION("IMU with negative noise") {
    std::string text = kEurocImu0;
    text.replace(text.find("1.9393e-05"), 10, "-1.9393e-05");
    write_text(file, text);
    CHECK_THROWS_AS(read_euroc_imu(file), CalibrationError);
    CHECK_THROWS_WITH(read_euroc_imu(file), Catch::Contains("gyroscope_random_walk"));
  }
}

TEST_CASE("invalid OpenCV stereo files give DataError naming key and file", "[calibration]") {
  TempDir dir("calib");
  const auto file = dir.path() / "stereo.yaml";
  {
    const StereoCalibration s = simple_stereo();
    cv::FileStorage out(file.string(), cv::FileStorage::WRITE);
    out << "image_width" << 640 << "image_height" << 512;
    out << "K1" << cv::Mat(s.left.K) << "D1" << cv::Mat(s.left.distortion);
    out << "D2" << cv::Mat(s.right.distortion);  // no K2
    out << "R" << cv::Mat(s.R) << "T" << cv::Mat(s.T);
  }
  CHECK_THROWS_AS(read_opencv_stereo(file), DataError);
  CHECK_THROWS_WITH(read_opencv_stereo(file),
                    Catch::Contains(file.string()) && Catch::Contains("'K2'"));

  write_text(file, "%YAML:1.0\nK1: [[[\n");
  CHECK_THROWS_AS(read_opencv_stereo(file), DataError);
}

TEST_CASE("validate rejects models that cannot describe a real camera", "[calibration]") {
  SECTION("camera") {
    CameraModel c = simple_camera();
    CHECK_NOTHROW(validate(c, "cam"));
    auto rejects = [](const CameraModel& bad, const std::string& words) {
      CHECK_THROWS_AS(validate(bad, "cam.yaml"), CalibrationError);
      CHECK_THROWS_WITH(validate(bad, "cam.yaml"),
                        Catch::StartsWith("cam.yaml: ") && Catch::Contains(words));
    };
    CameraModel bad = c;
    bad.K(0, 2) = std::nan("");
    rejects(bad, "non-finite");
    bad = c;
    bad.K(1, 1) = -400;
    rejects(bad, "fv = -400");
    bad = c;
    bad.K(0, 2) = 700;
    rejects(bad, "principal point");
    bad = c;
    bad.resolution = cv::Size(0, 512);
    rejects(bad, "resolution");
    bad = c;
    bad.distortion = {0.1, 0.0, 0.0, 0.0, 0.0, 0.0};
    rejects(bad, "6 coefficients");
    bad = c;
    bad.distortion[1] = INFINITY;
    rejects(bad, "distortion has non-finite");
    bad = c;
    bad.T_BS = pose(2.0 * cv::Matx33d::eye(), cv::Vec3d(0, 0, 0));
    rejects(bad, "not a rotation");
    bad = c;
    bad.T_BS = pose(cv::Matx33d(1, 0, 0, 0, 1, 0, 0, 0, -1), cv::Vec3d(0, 0, 0));
    rejects(bad, "reflection");
    bad = c;
    bad.T_BS(3, 0) = 0.5;
    rejects(bad, "last row");
  }
  SECTION("imu") {
    ImuModel imu;
    imu.rate_hz = 200;
    CHECK_NOTHROW(validate(imu, "imu"));
    imu.rate_hz = 0;
    CHECK_THROWS_WITH(validate(imu, "imu.yaml"), Catch::Contains("rate_hz"));
    imu.rate_hz = 200;
    imu.accelerometer_noise_density = std::nan("");
    CHECK_THROWS_WITH(validate(imu, "imu.yaml"), Catch::Contains("accelerometer_noise_density"));
  }
  SECTION("stereo") {
    const StereoCalibration good = simple_stereo();
    CHECK_NOTHROW(validate(good, "stereo"));
    StereoCalibration bad = good;
    bad.R = 2.0 * cv::Matx33d::eye();
    CHECK_THROWS_WITH(validate(bad, "stereo.yaml"), Catch::Contains("R is not a rotation"));
    bad = good;
    bad.T = cv::Vec3d(0, 0, 0);
    CHECK_THROWS_WITH(validate(bad, "stereo.yaml"), Catch::Contains("T is zero"));
    bad = good;
    bad.T[2] = NAN;
    CHECK_THROWS_WITH(validate(bad, "stereo.yaml"), Catch::Contains("non-finite"));
    bad = good;
    bad.left.K(0, 0) = 0;
    CHECK_THROWS_WITH(validate(bad, "stereo.yaml"), Catch::Contains("left camera"));
  }
  SECTION("mismatched left/right resolution") {
    StereoCalibration bad = simple_stereo();
    bad.right = simple_camera({320, 256});
    CHECK_THROWS_AS(validate(bad, "stereo"), CalibrationError);
    CHECK_THROWS_WITH(validate(bad, "stereo"),
                      Catch::Contains("640x512") && Catch::Contains("320x256"));
    CHECK_THROWS_AS(stereo_from_euroc(bad.left, bad.right), CalibrationError);
    CHECK_THROWS_AS(build_rectification(bad), CalibrationError);
  }
  SECTION("alpha outside [0, 1]") {
    CHECK_THROWS_AS(build_rectification(simple_stereo(), 2.0), CalibrationError);
    CHECK_THROWS_WITH(build_rectification(simple_stereo(), 2.0), Catch::Contains("alpha"));
    CHECK_THROWS_AS(build_rectification(simple_stereo(), -0.5), CalibrationError);
    CHECK_THROWS_AS(build_rectification(simple_stereo(), std::nan("")), CalibrationError);
    CHECK_NOTHROW(build_rectification(simple_stereo(), -1.0));
  }
  SECTION("vertically stacked cameras") {
    StereoCalibration vertical = simple_stereo();
    vertical.T = cv::Vec3d(0.0, -0.1, 0.0);
    CHECK_THROWS_WITH(build_rectification(vertical), Catch::Contains("vertically"));
  }
  SECTION("writers refuse invalid models") {
    TempDir dir("calib");
    CameraModel bad = simple_camera();
    bad.K(0, 0) = 0;
    CHECK_THROWS_AS(write_euroc_camera(dir.path() / "cam.yaml", bad), CalibrationError);
    CHECK_FALSE(std::filesystem::exists(dir.path() / "cam.yaml"));
  }
}

TEST_CASE("a sensor.yaml that makes OpenCV's parser throw a std exception is a DataError", "[calibration]") {
  // tests/fuzz/corpus/calib_euroc/regress-opencv-length-error.yaml: OpenCV's
  // YAML parser threw std::length_error, which escaped as an internal error.
  std::ifstream in(std::string(FIREBOT_SOURCE_DIR) + "/tests/fuzz/corpus/calib_euroc/regress-opencv-length-error.yaml",
                   std::ios::binary);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  REQUIRE(!text.empty());
  TempDir dir;
  write_text(dir.path() / "sensor.yaml", text);
  CHECK_THROWS_AS(read_euroc_camera(dir.path() / "sensor.yaml"), DataError);
  CHECK_THROWS_AS(read_ros_camera_info_yaml(dir.path() / "sensor.yaml"), DataError);
}
