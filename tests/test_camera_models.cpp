// Tests of core/camera_models: the model table and its names, projection
// per model against the formulas by hand, project -> undistort round trips,
// rectification of a synthetic stereo pair per model, and the calibration
// files (EuRoC sensor.yaml, OpenCV FileStorage) for every model and alias.

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iterator>
#include <map>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include "core/calibration.h"
#include "core/camera_models.h"
#include "core/error.h"
#include "tests/tests_support.h"

using namespace firebot;
using firebot::testing::TempDir;
using firebot::testing::write_text;

namespace {

// fu 400, fv 420, (cu, cv) = (320, 256) on a 640x512 image.
CameraModel camera_with(const std::string& model, std::vector<double> coefficients) {
  CameraModel camera;
  camera.resolution = cv::Size(640, 512);
  camera.K = cv::Matx33d(400, 0, 320, 0, 420, 256, 0, 0, 1);
  camera.distortion_model = model;
  camera.distortion = std::move(coefficients);
  return camera;
}

// One realistic lens per model: monotonic over the whole image, so every raw
// pixel has one ray. The right lens differs a little from the left.
struct Lens {
  std::string model;
  std::vector<double> left, right;
  double focal;  // px; the equidistant lens is a wide one (about 120 deg across)
};

const std::vector<Lens>& lenses() {
  static const std::vector<Lens> all = {
      {"radial-tangential", {-0.25, 0.08, 0.001, -0.001, 0.01}, {-0.24, 0.07, -0.0005, 0.0008}, 408},
      {"rational",
       {-0.25, 0.08, 0.001, -0.001, 0.01, 0.02, 0.005, 0.0005},
       {-0.24, 0.07, -0.0005, 0.0008, 0.008, 0.015, 0.004, 0.0004},
       408},
      {"thin-prism",
       {-0.25, 0.08, 0.001, -0.001, 0.01, 0.02, 0.005, 0.0005, 0.001, -0.0005, 0.0008, 0.0003},
       {-0.24, 0.07, -0.0005, 0.0008, 0.008, 0.015, 0.004, 0.0004, -0.0007, 0.0002, 0.0005, -0.0001},
       408},
      {"tilted",
       {-0.25, 0.08, 0.001, -0.001, 0.01, 0.02, 0.005, 0.0005, 0.001, -0.0005, 0.0008, 0.0003, 0.01, -0.005},
       {-0.24, 0.07, -0.0005, 0.0008, 0.008, 0.015, 0.004, 0.0004, -0.0007, 0.0002, 0.0005, -0.0001, -0.004,
        0.008},
       408},
      {"equidistant", {0.05, -0.01, 0.002, -0.0005}, {0.045, -0.008, 0.001, -0.0004}, 300},
  };
  return all;
}

// The thesis stereo geometry (eqs. 47-50: 81 mm baseline, a rotation close
// to identity) with the lens of `lens`.
StereoCalibration stereo_with(const Lens& lens) {
  StereoCalibration stereo;
  stereo.left.resolution = stereo.right.resolution = cv::Size(640, 512);
  const double f = lens.focal;
  stereo.left.K = cv::Matx33d(f, 0, 326, 0, f * 1.005, 258, 0, 0, 1);
  stereo.right.K = cv::Matx33d(f, 0, 315, 0, f * 1.005, 253, 0, 0, 1);
  stereo.left.distortion_model = stereo.right.distortion_model = lens.model;
  stereo.left.distortion = lens.left;
  stereo.right.distortion = lens.right;
  cv::Rodrigues(cv::Vec3d(-0.0112, 0.0102, -0.0053), stereo.R);
  stereo.T = cv::Vec3d(-8.122e-2, 3.094e-6, 3.895e-3);
  return stereo;
}

bool inside(const cv::Point2d& p, const cv::Size& size) {
  return std::isfinite(p.x) && std::isfinite(p.y) && p.x >= 0.0 && p.y >= 0.0 &&
         p.x <= size.width - 1.0 && p.y <= size.height - 1.0;
}

// 3D points (left camera frame, 1-10 m away, up to 75 deg off axis) seen by
// both raw images, with their raw pixels in each.
struct SyntheticView {
  std::vector<cv::Point3d> points;
  std::vector<cv::Point2d> left, right;
};

SyntheticView synthetic_view(const StereoCalibration& s) {
  std::vector<cv::Point3d> candidates;
  for (const double distance : {1.0, 1.7, 3.0, 5.5, 10.0}) {
    for (double theta = 0.0; theta <= 75.0; theta += 5.0) {
      for (double phi = 0.0; phi < 360.0; phi += 10.0) {
        const double t = theta * M_PI / 180.0, p = phi * M_PI / 180.0;
        candidates.emplace_back(distance * std::sin(t) * std::cos(p), distance * std::sin(t) * std::sin(p),
                                distance * std::cos(t));
      }
    }
  }
  std::vector<cv::Point3d> in_right;
  for (const cv::Point3d& X : candidates) {
    const cv::Vec3d Xr = s.R * cv::Vec3d(X.x, X.y, X.z) + s.T;
    in_right.emplace_back(Xr[0], Xr[1], Xr[2]);
  }
  const std::vector<cv::Point2d> left = project_points(s.left, candidates);
  const std::vector<cv::Point2d> right = project_points(s.right, in_right);
  SyntheticView view;
  for (std::size_t i = 0; i < candidates.size(); ++i) {
    if (!inside(left[i], s.left.resolution) || !inside(right[i], s.right.resolution)) continue;
    view.points.push_back(candidates[i]);
    view.left.push_back(left[i]);
    view.right.push_back(right[i]);
  }
  return view;
}

// The remap maps as float x and y maps (converted once per camera: per
// lookup it cost a minute of the test).
struct FloatMaps {
  cv::Mat x, y;
  FloatMaps(const cv::Mat& map1, const cv::Mat& map2) { cv::convertMaps(map1, map2, x, y, CV_32FC1); }
};

// Where the remap maps send rectified pixel p (bilinear between pixels).
cv::Point2d map_lookup(const FloatMaps& maps, const cv::Point2d& p) {
  const cv::Mat& map_x = maps.x;
  const cv::Mat& map_y = maps.y;
  cv::Mat px, py;
  const cv::Point2f at(static_cast<float>(p.x), static_cast<float>(p.y));
  cv::getRectSubPix(map_x, cv::Size(1, 1), at, px);
  cv::getRectSubPix(map_y, cv::Size(1, 1), at, py);
  return {px.at<float>(0, 0), py.at<float>(0, 0)};
}

// A sensor.yaml in the EuRoC layout with the given model and coefficients.
std::string sensor_yaml(const std::string& model, const std::string& coefficients) {
  return "sensor_type: camera\n"
         "T_BS:\n  cols: 4\n  rows: 4\n"
         "  data: [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]\n"
         "rate_hz: 30\nresolution: [640, 512]\ncamera_model: pinhole\n"
         "intrinsics: [400.0, 420.0, 320.0, 256.0]\n"
         "distortion_model: " + model + "\n"
         "distortion_coefficients: " + coefficients + "\n";
}

std::string list_text(const std::vector<double>& values) {
  std::ostringstream out;
  out << "[";
  for (std::size_t i = 0; i < values.size(); ++i) out << (i ? ", " : "") << values[i];
  return out.str() + "]";
}

std::vector<double> coefficients_of(std::size_t n) {
  std::vector<double> d(n, 0.0);
  if (n > 0) d[0] = -0.1;
  return d;
}

const char* const kCanonical[] = {"radial-tangential", "rational", "thin-prism", "tilted", "equidistant"};

}  // namespace

// ---------------------------------------------------------------------------
// 1. Names
// ---------------------------------------------------------------------------

TEST_CASE("camera models: every EuRoC/Kalibr/ROS/OpenCV name maps to its canonical model",
          "[camera_models]") {
  const std::map<std::string, std::string> names = {
      {"radial-tangential", "radial-tangential"}, {"radtan", "radial-tangential"},
      {"pinhole-radtan", "radial-tangential"},    {"plumb_bob", "radial-tangential"},
      {"rational", "rational"},                   {"rational_polynomial", "rational"},
      {"thin-prism", "thin-prism"},               {"thin_prism", "thin-prism"},
      {"tilted", "tilted"},                       {"tilted_thin_prism", "tilted"},
      {"equidistant", "equidistant"},             {"pinhole-equi", "equidistant"},
      {"equi", "equidistant"},                    {"fisheye", "equidistant"},
      {"kannala-brandt", "equidistant"},          {"kb4", "equidistant"},
      // Case, '_' / '-' and surrounding blanks do not matter.
      {"Plumb-Bob", "radial-tangential"},         {" RATIONAL-POLYNOMIAL ", "rational"},
      {"Pinhole_Equi", "equidistant"},            {"RADTAN", "radial-tangential"},
  };
  for (const auto& [alias, canonical] : names) {
    INFO(alias);
    const DistortionModelInfo* model = find_distortion_model(alias);
    REQUIRE(model != nullptr);
    CHECK(model->name == canonical);
    CHECK(canonical_distortion_model(alias, "cam.yaml") == canonical);
  }
  for (const char* unknown : {"fov", "omni", "double-sphere", "", "radial", "none"}) {
    INFO(unknown);
    CHECK(find_distortion_model(unknown) == nullptr);
    CHECK_THROWS_AS(canonical_distortion_model(unknown, "cam.yaml"), CalibrationError);
  }
  // The message names the file and every known model.
  try {
    canonical_distortion_model("fov", "cam.yaml");
    FAIL("fov was accepted");
  } catch (const CalibrationError& e) {
    const std::string message = e.what();
    CHECK(message.rfind("cam.yaml: ", 0) == 0);
    CHECK(message.find("'fov' is unknown") != std::string::npos);
    for (const char* name : kCanonical) CHECK(message.find(name) != std::string::npos);
    CHECK(message.find("plumb_bob") != std::string::npos);
    CHECK(message.find("pinhole-equi") != std::string::npos);
  }
}

TEST_CASE("camera models: coefficient counts per model, and the OpenCV model a count implies",
          "[camera_models]") {
  const std::map<std::string, std::vector<std::size_t>> counts = {
      {"radial-tangential", {4, 5}}, {"rational", {8}}, {"thin-prism", {12}}, {"tilted", {14}},
      {"equidistant", {4}}};
  for (const auto& [name, allowed] : counts) {
    INFO(name);
    for (std::size_t n = 0; n <= 15; ++n) {
      const bool ok = std::find(allowed.begin(), allowed.end(), n) != allowed.end();
      if (ok) {
        CHECK_NOTHROW(validate_distortion(name, coefficients_of(n), "cam.yaml"));
        CHECK_NOTHROW(validate(camera_with(name, coefficients_of(n)), "cam.yaml"));
      } else {
        CHECK_THROWS_AS(validate_distortion(name, coefficients_of(n), "cam.yaml"), CalibrationError);
      }
    }
  }
  CHECK(opencv_model_for_count(4)->name == "radial-tangential");
  CHECK(opencv_model_for_count(5)->name == "radial-tangential");
  CHECK(opencv_model_for_count(8)->name == "rational");
  CHECK(opencv_model_for_count(12)->name == "thin-prism");
  CHECK(opencv_model_for_count(14)->name == "tilted");
  for (const std::size_t n : {0, 1, 3, 6, 7, 9, 13, 15}) CHECK(opencv_model_for_count(n) == nullptr);

  // The message names the file, the model, its counts and the models the count fits.
  CHECK_THROWS_WITH(validate(camera_with("equidistant", coefficients_of(5)), "cam.yaml"),
                    Catch::StartsWith("cam.yaml: ") && Catch::Contains("5 coefficients") &&
                        Catch::Contains("'equidistant' takes 4 (k1 k2 k3 k4)") &&
                        Catch::Contains("fit: radial-tangential"));
  CHECK_THROWS_WITH(validate(camera_with("rational", coefficients_of(5)), "cam.yaml"),
                    Catch::Contains("'rational' takes 8"));
  CHECK_THROWS_WITH(validate(camera_with("radial-tangential", coefficients_of(8)), "cam.yaml"),
                    Catch::Contains("takes 4 or 5") && Catch::Contains("fit: rational"));
  CHECK_THROWS_WITH(validate(camera_with("tilted", {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, NAN, 0}), "cam.yaml"),
                    Catch::Contains("non-finite"));
  CHECK_THROWS_WITH(validate(camera_with("fov", {0.9}), "cam.yaml"),
                    Catch::Contains("'fov' is unknown") && Catch::Contains("equidistant"));
}

// ---------------------------------------------------------------------------
// 2. Projection, by hand
// ---------------------------------------------------------------------------

TEST_CASE("camera models: a point projects as the formulas give by hand", "[camera_models]") {
  // X = (0.4, -0.2, 2.0): x' = 0.2, y' = -0.1, r^2 = 0.05, r^4 = 0.0025, r^6 = 0.000125.
  // K: fu 400, fv 420, cu 320, cv 256.
  const std::vector<cv::Point3d> X{{0.4, -0.2, 2.0}};
  auto check_pixel = [&](const CameraModel& camera, double u, double v) {
    INFO(camera.distortion_model);
    const cv::Point2d p = project_points(camera, X)[0];
    CHECK(p.x == Approx(u).margin(1e-9));
    CHECK(p.y == Approx(v).margin(1e-9));
  };
  SECTION("radial-tangential") {
    // k1 -0.2, k2 0.05, p1 0.001, p2 -0.002, k3 0.01:
    // radial = 1 - 0.2*0.05 + 0.05*0.0025 + 0.01*0.000125 = 0.99012625
    // x'' = 0.2*radial + 2 p1 x'y' + p2 (r^2 + 2x'^2) = 0.19802525 - 0.00004 - 0.00026 = 0.19772525
    // y'' = -0.1*radial + p1 (r^2 + 2y'^2) + 2 p2 x'y' = -0.099012625 + 0.00007 + 0.00008 = -0.098862625
    // u = 400 x'' + 320 = 399.0901, v = 420 y'' + 256 = 214.4776975
    check_pixel(camera_with("radial-tangential", {-0.2, 0.05, 0.001, -0.002, 0.01}), 399.0901, 214.4776975);
    // 4 coefficients: k3 = 0, radial = 0.990125, x'' = 0.198025 - 0.0003 = 0.197725,
    // y'' = -0.0990125 + 0.00015 = -0.0988625: u = 399.09, v = 214.47775.
    check_pixel(camera_with("radial-tangential", {-0.2, 0.05, 0.001, -0.002}), 399.09, 214.47775);
  }
  SECTION("rational") {
    // ... k4 0.1, k5 0.02, k6 0.003: the radial factor is divided by
    // 1 + 0.1*0.05 + 0.02*0.0025 + 0.003*0.000125 = 1.005050375,
    // radial = 0.99012625 / 1.005050375 = 0.98515086868158
    // x'' = 0.2*radial - 0.0003 = 0.19673017373632, y'' = -0.1*radial + 0.00015 = -0.09836508686816
    // u = 398.69206949453, v = 214.68666351537
    check_pixel(camera_with("rational", {-0.2, 0.05, 0.001, -0.002, 0.01, 0.1, 0.02, 0.003}),
                398.69206949452655, 214.68666351537354);
  }
  SECTION("thin-prism") {
    // ... s1 0.001, s2 -0.002, s3 0.003, s4 0.0005: x'' += s1 r^2 + s2 r^4 = 0.00005 - 0.000005,
    // y'' += s3 r^2 + s4 r^4 = 0.00015 + 0.00000125:
    // x'' = 0.19677517373632, y'' = -0.09821383686816, u = 398.71006949453, v = 214.75018851537
    check_pixel(camera_with("thin-prism", {-0.2, 0.05, 0.001, -0.002, 0.01, 0.1, 0.02, 0.003, 0.001, -0.002,
                                           0.003, 0.0005}),
                398.71006949452660, 214.75018851537354);
  }
  SECTION("tilted") {
    // tau_x = 0.05, tau_y = 0: R(tau) = Rx(tau_x) = [1 0 0; 0 c s; 0 -s c] and OpenCV's
    // [R33 0 -R13; 0 R33 -R23; 0 0 1] R(tau) (x'', y'', 1) = (c x'', y'', c - s y''), so
    // x''' = c x'' / (c - s y''), y''' = y'' / (c - s y'') with c = cos 0.05, s = sin 0.05.
    // Tilt alone (all else 0, x'' = 0.2, y'' = -0.1): c - s y'' = 0.99875026 + 0.00499792 = 1.00374818,
    // x''' = 0.19900415, y''' = -0.09962658: u = 399.60165970, v = 214.15683560
    std::vector<double> d(14, 0.0);
    d[12] = 0.05;
    check_pixel(camera_with("tilted", d), 399.6016596959288, 214.15683559988665);
    // With the thin-prism lens above (x'' = 0.19677517, y'' = -0.09821384):
    // x''' = 0.19581279532378, y''' = -0.09785579168836: u = 398.32511812951, v = 214.90056749089
    check_pixel(camera_with("tilted", {-0.2, 0.05, 0.001, -0.002, 0.01, 0.1, 0.02, 0.003, 0.001, -0.002, 0.003,
                                       0.0005, 0.05, 0.0}),
                398.3251181295117, 214.9005674908882);
  }
  SECTION("equidistant") {
    // k1 0.1, k2 -0.05, k3 0.01, k4 -0.002: r = |(x', y')| = sqrt(0.05) = 0.22360679775,
    // theta = atan(r) = 0.21998797740, theta^2 = 0.04839471,
    // theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8) = 0.22102708864,
    // x'' = theta_d / r * x' = 0.98846319015 * 0.2, y'' = 0.98846319015 * -0.1:
    // u = 400 * 0.19769263803 + 320 = 399.07705521, v = 420 * -0.09884631902 + 256 = 214.48454601
    const CameraModel equi = camera_with("equidistant", {0.1, -0.05, 0.01, -0.002});
    check_pixel(equi, 399.0770552122842, 214.48454601355078);
    // 100 deg off axis (behind the image plane, which a fisheye still sees):
    // theta = 1.74532925, theta_d = 1.66000394, along +x: u = 320 + 400 theta_d = 984.00157779.
    const double t = 100.0 * M_PI / 180.0;
    const cv::Point2d wide = project_points(equi, {{std::sin(t), 0.0, std::cos(t)}})[0];
    CHECK(wide.x == Approx(984.0015777871287).margin(1e-9));
    CHECK(wide.y == Approx(256.0).margin(1e-12));
    // On the axis: the principal point; straight backwards: no pixel.
    CHECK(project_points(equi, {{0.0, 0.0, 3.0}})[0] == cv::Point2d(320, 256));
    CHECK(std::isnan(project_points(equi, {{0.0, 0.0, -3.0}})[0].x));
  }
  SECTION("OpenCV models cannot image points behind the camera") {
    const CameraModel radtan = camera_with("radial-tangential", {-0.2, 0.05, 0.001, -0.002});
    const auto p = project_points(radtan, {{0.4, -0.2, -2.0}, {0.1, 0.1, 0.0}, {0.4, -0.2, 2.0}});
    CHECK(std::isnan(p[0].x));
    CHECK(std::isnan(p[1].y));
    CHECK(p[2].x == Approx(399.09).margin(1e-9));
  }
  SECTION("an alias as the model name works like the canonical name") {
    check_pixel(camera_with("plumb_bob", {-0.2, 0.05, 0.001, -0.002, 0.01}), 399.0901, 214.4776975);
    check_pixel(camera_with("pinhole-equi", {0.1, -0.05, 0.01, -0.002}), 399.0770552122842, 214.48454601355078);
    CHECK(project_points(camera_with("plumb_bob", {0, 0, 0, 0}), {}).empty());
  }
  SECTION("an invalid model is refused, not projected") {
    CHECK_THROWS_AS(project_points(camera_with("equidistant", {0.1}), X), CalibrationError);
    CHECK_THROWS_AS(undistort_points(camera_with("fov", {0.9}), {{1.0, 2.0}}), CalibrationError);
  }
}

// ---------------------------------------------------------------------------
// 3. Round trips project -> undistort
// ---------------------------------------------------------------------------

TEST_CASE("camera models: undistort_points inverts project_points for every model", "[camera_models]") {
  for (const Lens& lens : lenses()) {
    INFO(lens.model);
    const StereoCalibration s = stereo_with(lens);
    const SyntheticView view = synthetic_view(s);
    REQUIRE(view.points.size() > 300);
    const std::vector<cv::Point2d> normalised = undistort_points(s.left, view.left);
    double worst = 0.0;
    for (std::size_t i = 0; i < normalised.size(); ++i) {
      const cv::Point3d& X = view.points[i];
      worst = std::max(worst, cv::norm(normalised[i] - cv::Point2d(X.x / X.z, X.y / X.z)) / (1.0 + std::hypot(X.x, X.y) / X.z));
    }
    INFO(view.points.size() << " points, worst relative error " << worst);
    CHECK(worst < 1e-9);
    // With R and P: the rotated camera's pixels.
    const cv::Matx33d R = cv::Matx33d::eye();
    const cv::Matx34d P(500, 0, 300, 0, 0, 500, 250, 0, 0, 0, 1, 0);
    const std::vector<cv::Point2d> pixels = undistort_points(s.left, view.left, R, P);
    CHECK(pixels[0].x == Approx(500 * normalised[0].x + 300).margin(1e-9));
    CHECK(pixels[0].y == Approx(500 * normalised[0].y + 250).margin(1e-9));
  }
  SECTION("equidistant rays 90 deg or more off axis have no normalised coordinates") {
    const CameraModel equi = camera_with("equidistant", {0.1, -0.05, 0.01, -0.002});
    const double t = 100.0 * M_PI / 180.0;
    const cv::Point2d wide = project_points(equi, {{std::sin(t), 0.0, std::cos(t)}})[0];
    CHECK(std::isnan(undistort_points(equi, {wide})[0].x));
    const double t80 = 80.0 * M_PI / 180.0;
    const cv::Point2d p80 = project_points(equi, {{std::sin(t80), 0.0, std::cos(t80)}})[0];
    CHECK(undistort_points(equi, {p80})[0].x == Approx(std::tan(t80)).epsilon(1e-12));
    CHECK(undistort_points(equi, {{320.0, 256.0}})[0] == cv::Point2d(0, 0));
  }
}

// ---------------------------------------------------------------------------
// 4. Rectification per model
// ---------------------------------------------------------------------------

TEST_CASE("camera models: rectification of a synthetic stereo pair aligns rows for every model",
          "[camera_models]") {
  for (const Lens& lens : lenses()) {
    INFO(lens.model);
    const StereoCalibration s = stereo_with(lens);
    const Rectification rect = build_rectification(s);  // alpha 0.2
    REQUIRE(rect.map1_left.type() == CV_16SC2);
    CHECK(rect.map1_left.size() == rect.size);
    CHECK(rect.map1_right.size() == rect.size);
    CHECK(rect.baseline == Approx(cv::norm(s.T)).epsilon(1e-9));
    CHECK(rect.P1(0, 0) == rect.P2(0, 0));
    CHECK(rect.P1(1, 1) == rect.P2(1, 1));
    CHECK(rect.P1(1, 2) == rect.P2(1, 2));
    // A sensible rectified focal length: not degenerate, not absurdly zoomed.
    CHECK(rect.P1(0, 0) > 0.3 * lens.focal);
    CHECK(rect.P1(0, 0) < 3.0 * lens.focal);

    // Raw pixels through each raw model -> rectified pixels: same row.
    const SyntheticView view = synthetic_view(s);
    REQUIRE(view.points.size() > 300);
    const auto left = undistort_points(s.left, view.left, rect.R1, rect.P1);
    const auto right = undistort_points(s.right, view.right, rect.R2, rect.P2);
    double max_dy = 0.0, max_depth_error = 0.0;
    int compared = 0;
    for (std::size_t i = 0; i < left.size(); ++i) {
      if (!std::isfinite(left[i].x) || !std::isfinite(right[i].x)) continue;  // fisheye, >= 90 deg
      const cv::Vec3d p = rect.R1 * cv::Vec3d(view.points[i].x, view.points[i].y, view.points[i].z);
      if (p[2] < 0.2) continue;  // nearly in the rectified image plane: pixels far out
      max_dy = std::max(max_dy, std::abs(left[i].y - right[i].y));
      const double disparity = left[i].x - right[i].x;
      REQUIRE(disparity > 0.0);
      const double z = rect.P1(0, 0) * rect.baseline / disparity;
      max_depth_error = std::max(max_depth_error, std::abs(z - p[2]) / p[2]);
      ++compared;
    }
    INFO(compared << " points, max |dy| " << max_dy << " px, max depth error " << max_depth_error);
    CHECK(compared > 300);
    CHECK(max_dy < 0.1);
    CHECK(max_depth_error < 1e-3);

    // The remap maps (cv::initUndistortRectifyMap or its fisheye twin) send
    // the rectified pixels back to the raw pixels the model projected.
    double max_error = 0.0;
    int checked = 0;
    const FloatMaps maps_left(rect.map1_left, rect.map2_left), maps_right(rect.map1_right, rect.map2_right);
    for (std::size_t i = 0; i < left.size(); i += 5) {
      if (!inside(left[i], rect.size) || !inside(right[i], rect.size)) continue;
      const cv::Point2d raw_l = map_lookup(maps_left, left[i]);
      const cv::Point2d raw_r = map_lookup(maps_right, right[i]);
      max_error = std::max({max_error, cv::norm(raw_l - view.left[i]), cv::norm(raw_r - view.right[i])});
      ++checked;
    }
    INFO("maps: checked " << checked << " points, max error " << max_error << " px");
    CHECK(checked > 20);
    CHECK(max_error < 0.5);
  }
}

TEST_CASE("camera models: rectify_frame and masks work with a fisheye pair", "[camera_models]") {
  const StereoCalibration s = stereo_with(lenses().back());
  REQUIRE(s.left.distortion_model == "equidistant");
  SECTION("alpha 0: only valid pixels, the mask is (almost) full") {
    const Rectification rect = build_rectification(s, 0.0);
    const cv::Mat mask = rect.rectify_left(cv::Mat(512, 640, CV_8UC1, cv::Scalar(255)), true);
    CHECK(cv::countNonZero(mask) > 0.95 * 640 * 512);
  }
  SECTION("alpha 1: the whole raw image, with empty borders") {
    const Rectification rect = build_rectification(s, 1.0);
    const Rectification tight = build_rectification(s, 0.0);
    CHECK(rect.P1(0, 0) < tight.P1(0, 0));  // zoomed out
    const cv::Mat mask = rect.rectify_right(cv::Mat(512, 640, CV_8UC1, cv::Scalar(255)), true);
    CHECK(cv::countNonZero((mask != 0) & (mask != 255)) == 0);
    CHECK(cv::countNonZero(mask == 0) > 1000);
  }
  SECTION("images keep size and type; alpha -1 works") {
    const Rectification rect = build_rectification(s, -1.0);
    cv::Mat image(512, 640, CV_16UC1);
    cv::randu(image, 0, 65535);
    const cv::Mat out = rect.rectify_left(image);
    CHECK(out.size() == cv::Size(640, 512));
    CHECK(out.type() == CV_16UC1);
  }
}

TEST_CASE("camera models: mixed models in one stereo pair", "[camera_models]") {
  SECTION("two OpenCV models (radial-tangential left, rational right) rectify together") {
    StereoCalibration s = stereo_with(lenses()[0]);
    s.right.distortion_model = "rational";
    s.right.distortion = lenses()[1].right;
    const Rectification rect = build_rectification(s);
    const SyntheticView view = synthetic_view(s);
    const auto left = undistort_points(s.left, view.left, rect.R1, rect.P1);
    const auto right = undistort_points(s.right, view.right, rect.R2, rect.P2);
    double max_dy = 0.0;
    for (std::size_t i = 0; i < left.size(); ++i) max_dy = std::max(max_dy, std::abs(left[i].y - right[i].y));
    CHECK(left.size() > 300);
    CHECK(max_dy < 0.1);
  }
  SECTION("equidistant with an OpenCV model is refused, naming both models") {
    StereoCalibration s = stereo_with(lenses()[0]);
    s.right.distortion_model = "equidistant";
    s.right.distortion = lenses().back().right;
    CHECK_THROWS_AS(build_rectification(s), CalibrationError);
    CHECK_THROWS_WITH(build_rectification(s), Catch::Contains("'radial-tangential'") &&
                                                  Catch::Contains("'equidistant'") &&
                                                  Catch::Contains("cannot be rectified together"));
  }
  SECTION("a vertically stacked fisheye pair is refused like an OpenCV one") {
    StereoCalibration s = stereo_with(lenses().back());
    s.T = cv::Vec3d(0.0, -0.1, 0.0);
    CHECK_THROWS_WITH(build_rectification(s), Catch::Contains("vertically"));
  }
}

// ---------------------------------------------------------------------------
// 5. Calibration files
// ---------------------------------------------------------------------------

TEST_CASE("camera models: EuRoC sensor.yaml write -> read round trip per model", "[camera_models]") {
  TempDir dir("camera-models");
  for (const Lens& lens : lenses()) {
    INFO(lens.model);
    CameraModel camera = stereo_with(lens).left;
    camera.distortion[0] += 1.0 / 3.0 * 1e-3;  // not a short decimal
    const auto file = dir.path() / (lens.model + ".yaml");
    write_euroc_camera(file, camera);
    std::ifstream in(file);
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    CHECK(text.find("distortion_model: " + lens.model + "\n") != std::string::npos);
    const CameraModel back = read_euroc_camera(file);
    CHECK(back.distortion_model == lens.model);
    CHECK(back.distortion == camera.distortion);
    CHECK(back.K == camera.K);
  }
  SECTION("an alias in the model is written as the canonical name") {
    CameraModel camera = camera_with("pinhole-equi", {0.1, -0.05, 0.01, -0.002});
    const auto file = dir.path() / "alias.yaml";
    write_euroc_camera(file, camera);
    CHECK(read_euroc_camera(file).distortion_model == "equidistant");
  }
}

TEST_CASE("camera models: sensor.yaml accepts every alias and refuses wrong counts naming the file",
          "[camera_models]") {
  TempDir dir("camera-models");
  const auto file = dir.path() / "sensor.yaml";
  const std::string path = file.string();
  const std::vector<std::pair<std::string, std::size_t>> aliases = {
      {"radial-tangential", 5}, {"radtan", 4},       {"pinhole-radtan", 5}, {"plumb_bob", 5},
      {"rational", 8},          {"rational_polynomial", 8}, {"thin-prism", 12}, {"thin_prism", 12},
      {"tilted", 14},           {"tilted_thin_prism", 14},  {"equidistant", 4}, {"pinhole-equi", 4},
      {"equi", 4},              {"fisheye", 4},             {"kannala-brandt", 4}, {"kb4", 4}};
  for (const auto& [alias, count] : aliases) {
    INFO(alias);
    write_text(file, sensor_yaml(alias, list_text(coefficients_of(count))));
    const CameraModel camera = read_euroc_camera(file);
    CHECK(camera.distortion_model == find_distortion_model(alias)->name);
    CHECK(camera.distortion.size() == count);
  }
  SECTION("wrong counts") {
    const std::vector<std::tuple<std::string, std::size_t, std::string>> wrong = {
        {"radtan", 3, "takes 4 or 5"},      {"plumb_bob", 8, "takes 4 or 5"}, {"rational_polynomial", 5, "takes 8"},
        {"thin-prism", 14, "takes 12"},     {"tilted", 12, "takes 14"},       {"pinhole-equi", 5, "takes 4"}};
    for (const auto& [alias, count, words] : wrong) {
      INFO(alias << " with " << count);
      write_text(file, sensor_yaml(alias, list_text(coefficients_of(count))));
      CHECK_THROWS_AS(read_euroc_camera(file), CalibrationError);
      CHECK_THROWS_WITH(read_euroc_camera(file),
                        Catch::StartsWith(path + ": ") && Catch::Contains(std::to_string(count) + " coefficients") &&
                            Catch::Contains("'" + std::string(find_distortion_model(alias)->name) + "'") &&
                            Catch::Contains(words));
    }
  }
  SECTION("unknown model") {
    write_text(file, sensor_yaml("fov", "[0.9]"));
    CHECK_THROWS_AS(read_euroc_camera(file), CalibrationError);
    CHECK_THROWS_WITH(read_euroc_camera(file), Catch::StartsWith(path + ": ") && Catch::Contains("'fov'") &&
                                                   Catch::Contains("rational_polynomial") &&
                                                   Catch::Contains("equidistant"));
  }
}

TEST_CASE("camera models: OpenCV stereo files infer the model from D or read distortion_model",
          "[camera_models]") {
  TempDir dir("camera-models");
  const auto file = dir.path() / "stereo.yaml";
  auto write_file = [&](const std::vector<double>& d1, const std::vector<double>& d2,
                        const std::map<std::string, std::string>& keys) {
    cv::FileStorage out(file.string(), cv::FileStorage::WRITE);
    out << "image_width" << 640 << "image_height" << 512;
    out << "K1" << cv::Mat(cv::Matx33d(400, 0, 320, 0, 400, 256, 0, 0, 1)) << "D1" << cv::Mat(d1).reshape(1, 1);
    out << "K2" << cv::Mat(cv::Matx33d(400, 0, 320, 0, 400, 256, 0, 0, 1)) << "D2" << cv::Mat(d2);
    out << "R" << cv::Mat(cv::Matx33d::eye()) << "T" << cv::Mat(cv::Vec3d(-0.08, 0, 0));
    for (const auto& [key, value] : keys) out << key << value;
  };
  SECTION("from the length of D") {
    const std::map<std::size_t, std::string> implied = {
        {4, "radial-tangential"}, {5, "radial-tangential"}, {8, "rational"}, {12, "thin-prism"}, {14, "tilted"}};
    for (const auto& [n, model] : implied) {
      INFO(n);
      write_file(coefficients_of(n), coefficients_of(n), {});
      const StereoCalibration s = read_opencv_stereo(file);
      CHECK(s.left.distortion_model == model);
      CHECK(s.right.distortion_model == model);
      CHECK(s.left.distortion.size() == n);
    }
    write_file(coefficients_of(5), coefficients_of(8), {});
    const StereoCalibration mixed = read_opencv_stereo(file);
    CHECK(mixed.left.distortion_model == "radial-tangential");
    CHECK(mixed.right.distortion_model == "rational");
  }
  SECTION("4 coefficients with distortion_model: equidistant (any alias)") {
    for (const char* name : {"equidistant", "fisheye", "pinhole-equi"}) {
      write_file(coefficients_of(4), coefficients_of(4), {{"distortion_model", name}});
      const StereoCalibration s = read_opencv_stereo(file);
      CHECK(s.left.distortion_model == "equidistant");
      CHECK(s.right.distortion_model == "equidistant");
    }
  }
  SECTION("per-camera keys override the shared one") {
    write_file(coefficients_of(4), coefficients_of(5),
               {{"distortion_model", "equidistant"}, {"distortion_model2", "plumb_bob"}});
    const StereoCalibration s = read_opencv_stereo(file);
    CHECK(s.left.distortion_model == "equidistant");
    CHECK(s.right.distortion_model == "radial-tangential");
  }
  SECTION("refused: a length no OpenCV model has, a count the named model does not take, an unknown name") {
    write_file(coefficients_of(6), coefficients_of(5), {});
    CHECK_THROWS_AS(read_opencv_stereo(file), CalibrationError);
    CHECK_THROWS_WITH(read_opencv_stereo(file), Catch::StartsWith(file.string() + ": ") &&
                                                    Catch::Contains("D1 has 6 coefficients") &&
                                                    Catch::Contains("14 (tilted)"));
    write_file(coefficients_of(5), coefficients_of(5), {{"distortion_model", "equidistant"}});
    CHECK_THROWS_WITH(read_opencv_stereo(file), Catch::Contains(file.string()) &&
                                                    Catch::Contains("'equidistant' takes 4"));
    write_file(coefficients_of(5), coefficients_of(5), {{"distortion_model", "fov"}});
    CHECK_THROWS_WITH(read_opencv_stereo(file), Catch::Contains(file.string()) && Catch::Contains("'fov'"));
  }
  SECTION("write -> read round trip per model, and with two models") {
    for (const Lens& lens : lenses()) {
      INFO(lens.model);
      const StereoCalibration s = stereo_with(lens);
      write_opencv_stereo(file, s);
      const StereoCalibration back = read_opencv_stereo(file);
      CHECK(back.left.distortion_model == lens.model);
      CHECK(back.right.distortion_model == lens.model);
      CHECK(back.left.distortion == s.left.distortion);
      CHECK(back.right.distortion == s.right.distortion);
    }
    StereoCalibration s = stereo_with(lenses()[0]);
    s.right.distortion_model = "kb4";
    s.right.distortion = lenses().back().right;
    write_opencv_stereo(file, s);
    const StereoCalibration back = read_opencv_stereo(file);
    CHECK(back.left.distortion_model == "radial-tangential");
    CHECK(back.right.distortion_model == "equidistant");
  }
}
