// slam/stereo_self_calibration.h: the right camera's correction fitted to the
// rows of stereo matches, on matches made through known calibration errors
// (so the true correction and the true depths are known), and on the
// simulated garage through the frontend.

#include <catch2/catch.hpp>
#include <cmath>

#include "core/calibration.h"
#include "core/camera_models.h"
#include "datasets/sim/simulator.h"
#include "features/frame_preparation.h"
#include "slam/frontend.h"
#include "slam/slam_config.h"
#include "slam/stereo_camera.h"
#include "slam/stereo_self_calibration.h"

namespace firebot::slam {
namespace {

// A 640 x 512 rig like the simulator's: 408 px focal length, 0.1 m baseline,
// strong barrel distortion.
StereoCalibration true_rig() {
  StereoCalibration rig;
  for (CameraModel* c : {&rig.left, &rig.right}) {
    c->resolution = {640, 512};
    c->K = cv::Matx33d(408, 0, 315, 0, 410, 253, 0, 0, 1);
    c->distortion = {-0.26, 0.075, 0.0, 0.0, 0.0};
  }
  rig.T = cv::Vec3d(-0.1, 0.0, 0.0);
  rig.right.T_BS(0, 3) = 0.1;  // body = left camera, so R and T follow from the T_BS too
  return rig;
}

// The rig with its right camera turned by `angle` about its own x axis.
StereoCalibration right_camera_pitched(const StereoCalibration& rig, double angle) {
  const cv::Matx33d pitch(1, 0, 0, 0, std::cos(angle), -std::sin(angle), 0, std::sin(angle), std::cos(angle));
  StereoCalibration turned = rig;
  turned.R = pitch * rig.R;
  turned.T = pitch * rig.T;
  return turned;
}

struct Matches {
  std::vector<StereoMatchSample> samples;
  std::vector<double> rectified_depth;  // the point's z in the rectified left camera [m]
};

// Points on a grid of the true left image at 1.5-6 m, imaged by the true
// rig, then rectified with `written` (what the SLAM would do).
Matches matches_through(const StereoCalibration& truth, const StereoCalibration& written, const Rectification& rect) {
  std::vector<cv::Point2d> left_pixels;
  std::vector<double> depths;
  for (int v = 20; v < 500; v += 16)
    for (int u = 20; u < 620; u += 16) {
      left_pixels.emplace_back(u, v);
      depths.push_back(1.5 + 4.5 * static_cast<double>((u * 7 + v * 3) % 97) / 96.0);
    }
  const std::vector<cv::Point2d> rays = undistort_points(truth.left, left_pixels);
  std::vector<cv::Point3d> in_right;
  std::vector<cv::Point3d> in_left;
  for (std::size_t i = 0; i < rays.size(); ++i) {
    const cv::Vec3d p(rays[i].x * depths[i], rays[i].y * depths[i], depths[i]);
    const cv::Vec3d q = truth.R * p + truth.T;
    in_left.emplace_back(p[0], p[1], p[2]);
    in_right.emplace_back(q[0], q[1], q[2]);
  }
  const std::vector<cv::Point2d> right_pixels = project_points(truth.right, in_right);
  const std::vector<cv::Point2d> left_rect = undistort_points(written.left, left_pixels, rect.R1, rect.P1);
  const std::vector<cv::Point2d> right_rect = undistort_points(written.right, right_pixels, rect.R2, rect.P2);
  Matches m;
  for (std::size_t i = 0; i < left_pixels.size(); ++i) {
    const cv::Point2d& l = left_rect[i];
    const cv::Point2d& r = right_rect[i];
    if (!(l.x >= 0 && l.x < 640 && l.y >= 0 && l.y < 512 && r.x >= 0 && r.x < 640 && r.y >= 0 && r.y < 512)) continue;
    m.samples.push_back({l.x, l.y, r.x, r.y});
    const cv::Vec3d p = rect.R1 * cv::Vec3d(in_left[i].x, in_left[i].y, in_left[i].z);
    m.rectified_depth.push_back(p[2]);
  }
  return m;
}

// |relative depth error| of bf / (left_u - right_u) at quantile q.
double depth_error_quantile(const Matches& m, const std::vector<double>& right_u, const Rectification& rect, double q) {
  const double bf = rect.P2(0, 0) * rect.baseline;
  std::vector<double> errors;
  for (std::size_t i = 0; i < m.samples.size(); ++i)
    errors.push_back(std::abs(bf / (m.samples[i].left_u - right_u[i]) / m.rectified_depth[i] - 1.0));
  std::sort(errors.begin(), errors.end());
  return errors[static_cast<std::size_t>(q * static_cast<double>(errors.size() - 1))];
}

std::vector<double> right_columns_after(const Matches& m, const StereoCalibration& written, const Rectification& rect,
                                        const RightCameraCorrection& c) {
  // The raw right pixel of each sample (through the written lens), then
  // through the corrected rectification: its column.
  const Rectification corrected = corrected_rectification(written, rect, c);
  std::vector<cv::Point3d> rays;
  for (const auto& s : m.samples) {
    const cv::Vec3d ray = rect.R2.t() * cv::Vec3d((s.right_u - rect.P2(0, 2)) / rect.P2(0, 0),
                                                  (s.right_v - rect.P2(1, 2)) / rect.P2(1, 1), 1.0);
    rays.emplace_back(ray[0], ray[1], ray[2]);
  }
  const std::vector<cv::Point2d> rectified = undistort_points(corrected_right_camera(written.right, c),
                                                              project_points(written.right, rays), corrected.R2,
                                                              corrected.P2);
  std::vector<double> u;
  for (const auto& p : rectified) u.push_back(p.x);
  return u;
}

TEST_CASE("self-calibration: an exact calibration is left alone", "[slam][self_calibration]") {
  const StereoCalibration rig = true_rig();
  const Rectification rect = build_rectification(rig, 0.0);
  const Matches m = matches_through(rig, rig, rect);
  REQUIRE(m.samples.size() > 800);
  const StereoSelfCalibration s = fit_right_camera_correction(m.samples, rig, rect, {});
  CHECK_FALSE(s.applied);
  CHECK(s.median_abs_before_px < 1e-6);
  CHECK_THAT(s.reason, Catch::Contains("agree"));
}

TEST_CASE("self-calibration: matches in one band of rows cannot pin a lens", "[slam][self_calibration]") {
  const StereoCalibration truth = true_rig();
  StereoCalibration written = truth;
  written.right.distortion[0] += 0.024;
  const Rectification rect = build_rectification(written, 0.0);
  Matches m = matches_through(truth, written, rect);
  std::vector<StereoMatchSample> top;
  for (const auto& s : m.samples)
    if (s.left_v < 150) top.push_back(s);
  REQUIRE(top.size() > 250);
  StereoSelfCalibrationParams params;
  params.min_matches = 200;
  const StereoSelfCalibration s = fit_right_camera_correction(top, written, rect, params);
  CHECK_FALSE(s.applied);
  CHECK_THAT(s.reason, Catch::Contains("cover"));
}

TEST_CASE("self-calibration: too few matches fit nothing, and say so", "[slam][self_calibration]") {
  const StereoCalibration rig = true_rig();
  const Rectification rect = build_rectification(rig, 0.0);
  std::vector<StereoMatchSample> few(100, StereoMatchSample{100, 100, 90, 102});
  const StereoSelfCalibration s = fit_right_camera_correction(few, rig, rect, {});
  CHECK_FALSE(s.applied);
  CHECK_THAT(s.reason, Catch::Contains("too few") && Catch::Contains("100 < 500"));
  CHECK(s.to_json(true)["applied"] == false);
}

TEST_CASE("self-calibration: the lens errors of configs/sim/calibration-error.json are found and the depths unbiased",
          "[slam][self_calibration]") {
  const StereoCalibration truth = true_rig();
  StereoCalibration written = truth;
  written.left.distortion[0] += -0.008;
  written.right.distortion[0] += 0.024;
  written.right.distortion[1] += -0.008;
  const Rectification rect = build_rectification(written, 0.0);
  Matches m = matches_through(truth, written, rect);
  REQUIRE(m.samples.size() > 800);
  // A fifth of the matches are wrong partners within the row band.
  for (std::size_t i = 0; i < m.samples.size(); i += 5) m.samples[i].right_v += (i % 2 ? 3.0 : -2.5);

  const StereoSelfCalibration s = fit_right_camera_correction(m.samples, written, rect, {});
  INFO(s.to_json(true).dump() << " " << s.reason);
  REQUIRE(s.applied);
  CHECK(s.median_abs_before_px > 0.5);
  CHECK(s.median_abs_after_px < 0.1);
  // Only the difference of the two lenses shows: -(0.024 + 0.008) on k1.
  CHECK(s.correction.delta_k1 == Approx(-0.032).margin(0.006));
  CHECK(std::abs(s.correction.pitch_rad) < 1e-3);
  CHECK(std::abs(s.correction.roll_rad) < 1e-3);
  CHECK(s.largest_shift_px > 1.0);

  // The corrected calibration file: a rectification built from it (as any
  // tool would) meets the rows without the correction's maps.
  StereoCalibration fixed = written;
  fixed.right = corrected_right_camera(written.right, s.correction);
  const Rectification fixed_rect = build_rectification(fixed, 0.0);
  const Matches through_fixed = matches_through(truth, fixed, fixed_rect);
  const StereoSelfCalibration again = fit_right_camera_correction(through_fixed.samples, fixed, fixed_rect, {});
  INFO("again: " << again.to_json(true).dump());
  CHECK_FALSE(again.applied);
  CHECK(again.median_abs_before_px < 0.1);

  // The correction's columns: depths from the disparities lose their bias.
  std::vector<double> written_u;
  for (const auto& sample : m.samples) written_u.push_back(sample.right_u);
  const std::vector<double> corrected_u = right_columns_after(m, written, rect, s.correction);
  const double before = depth_error_quantile(m, written_u, rect, 0.9);
  const double after = depth_error_quantile(m, corrected_u, rect, 0.9);
  INFO("90th percentile of |depth error|: " << before << " written, " << after << " corrected");
  CHECK(before > 0.05);
  CHECK(after < 0.3 * before);
}

TEST_CASE("self-calibration: an equidistant (fisheye) lens is corrected through its k1 k2 the same way",
          "[slam][self_calibration]") {
  StereoCalibration truth = true_rig();
  for (CameraModel* c : {&truth.left, &truth.right}) {
    c->distortion_model = "equidistant";
    c->distortion = {-0.02, 0.01, 0.0, 0.0};
  }
  StereoCalibration written = truth;
  written.right.distortion[0] += 0.03;
  const Rectification rect = build_rectification(written, 0.0);
  const Matches m = matches_through(truth, written, rect);
  REQUIRE(m.samples.size() > 800);
  const StereoSelfCalibration s = fit_right_camera_correction(m.samples, written, rect, {});
  INFO(s.to_json(true).dump());
  REQUIRE(s.applied);
  CHECK(s.median_abs_after_px < 0.1 * s.median_abs_before_px);
  CHECK(s.correction.delta_k1 == Approx(-0.03).margin(0.006));
}

TEST_CASE("self-calibration: a right camera pitched by 0.2 deg shows as fy * tan(0.2 deg) of rows, and is undone",
          "[slam][self_calibration]") {
  const StereoCalibration truth = true_rig();
  StereoCalibration written = truth;
  // The true right camera is turned about its x axis; the written one is not.
  const double angle = 0.2 * 3.14159265358979323846 / 180.0;
  const StereoCalibration turned = right_camera_pitched(truth, angle);
  const Rectification rect = build_rectification(written, 0.0);
  const Matches m = matches_through(turned, written, rect);
  // Near the image centre the rows are fy * tan(0.2 deg) apart, fy the
  // rectified focal length (alpha 0 zooms in: 365.0 px here, 1.27 px).
  double centre_offset = 0;
  int centre = 0;
  for (const auto& s : m.samples)
    if (std::abs(s.left_u - 315) < 40 && std::abs(s.left_v - 253) < 40) {
      centre_offset += s.right_v - s.left_v;
      ++centre;
    }
  REQUIRE(centre > 0);
  CHECK(rect.P2(1, 1) == Approx(365.0).margin(0.1));
  CHECK(std::abs(centre_offset / centre) == Approx(rect.P2(1, 1) * std::tan(angle)).margin(0.03));
  const StereoSelfCalibration s = fit_right_camera_correction(m.samples, written, rect, {});
  INFO(s.to_json(true).dump());
  REQUIRE(s.applied);
  CHECK(std::abs(s.correction.pitch_rad) == Approx(angle).margin(0.05 * angle));
  CHECK(s.median_abs_after_px < 0.05);
  // Written back into T_BS, the rotation too leaves a calibration that fits.
  StereoCalibration fixed = written;
  fixed.right = corrected_right_camera(written.right, s.correction);
  fixed = stereo_from_euroc(fixed.left, fixed.right);
  const Rectification fixed_rect = build_rectification(fixed, 0.0);
  const StereoSelfCalibration again =
      fit_right_camera_correction(matches_through(turned, fixed, fixed_rect).samples, fixed, fixed_rect, {});
  INFO("again: " << again.to_json(true).dump());
  CHECK(again.median_abs_before_px < 0.05);
}

TEST_CASE("self-calibration: a right camera knocked by 3 deg is not corrected but left to a new calibration",
          "[slam][self_calibration]") {
  const StereoCalibration truth = true_rig();
  const double angle = 3.0 * 3.14159265358979323846 / 180.0;
  const StereoCalibration turned = right_camera_pitched(truth, angle);
  const Rectification rect = build_rectification(truth, 0.0);
  const Matches m = matches_through(turned, truth, rect);
  REQUIRE(m.samples.size() > 500);
  const StereoSelfCalibration s = fit_right_camera_correction(m.samples, truth, rect, {});
  INFO(s.to_json(true).dump());
  CHECK_FALSE(s.applied);
  // 365 px * tan(3 deg) = 19.1 px at the centre, more towards the edges.
  CHECK(std::abs(s.correction.pitch_rad) == Approx(angle).epsilon(0.05));
  CHECK(s.largest_shift_px > 19.0);
  CHECK_THAT(s.reason, Catch::Contains("too large"));
}

TEST_CASE("self-calibration: on the simulated garage with a calibration error, the frontend's matches fit and the "
          "corrected rectification brings the rows together",
          "[slam][self_calibration][sim]") {
  sim::SimOptions options = sim::resolve_options("garage-hot", {{"frames", 4}});
  options.calibration_error_left = {-0.008, 0.0, 0.0, 0.0, 0.0};  // configs/sim/calibration-error.json
  options.calibration_error_right = {0.024, -0.008, 0.0, 0.0, 0.0};
  const sim::Simulator simulator(options);
  const StereoCalibration written = sim::written_calibration(simulator.calibration(), options);
  SlamConfig config = slam_config_from_json(Json::object(), "default");
  config.frontend.stereo_row_tolerance_px = 4.0;  // as the SLAM's pre-pass
  const Pipeline pipeline(config.pipeline, "default");
  auto frontend_rows = [&](const Rectification& rect, std::vector<StereoMatchSample>* samples) {
    FramePreparation preparation(ThermalParams{}, rect);
    StereoFrontend frontend(pipeline, StereoCamera::from_rectification(rect), config.frontend);
    frontend.record_matches(samples);
    for (int frame = 0; frame < 4; ++frame) {
      StereoFrame pair = simulator.render_pair(frame);
      preparation.prepare(pair);
      frontend.process(pair);
    }
    return frontend.row_stats();
  };
  const Rectification rect = build_rectification(written, 0.0);
  std::vector<StereoMatchSample> samples;
  const StereoRowStats before = frontend_rows(rect, &samples);
  CHECK(samples.size() == before.count());
  StereoSelfCalibrationParams params;
  params.min_matches = 300;
  const StereoSelfCalibration s = fit_right_camera_correction(samples, written, rect, params);
  INFO(s.to_json(true).dump());
  REQUIRE(s.applied);
  CHECK(s.correction.delta_k1 == Approx(-0.032).margin(0.012));
  const StereoRowStats after = frontend_rows(corrected_rectification(written, rect, s.correction), nullptr);
  INFO("before: " << before.to_json().dump() << "\nafter: " << after.to_json().dump());
  CHECK(before.worst_third_offset_px() > 0.8);
  CHECK(after.worst_third_offset_px() < 0.3);
  CHECK_FALSE(after.warning().has_value());
}

}  // namespace
}  // namespace firebot::slam
