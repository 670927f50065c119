// The SLAM frontend (slam/frontend.h): stereo matching and triangulation on
// a rectified pair of known disparity, the scale-level mapping, and the
// depths it measures on the simulated garage against the renderer's depth.

#include <catch2/catch.hpp>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "core/calibration.h"
#include "core/camera_models.h"
#include "core/error.h"
#include "datasets/sim/simulator.h"
#include "features/frame_preparation.h"
#include "slam/frontend.h"
#include "slam/slam_config.h"
#include "tests/feature_fixtures.h"

namespace firebot::slam {
namespace {

using testing::make_frame;
using testing::textured_image;

TEST_CASE("scale levels: sizes map to levels of the extractor's factor", "[slam][frontend]") {
  const ScaleLevels levels(10.0, 1.2);
  CHECK(levels.level(10.0) == 0);
  CHECK(levels.level(5.0) == 0);           // smaller than level 0 stays 0
  CHECK(levels.level(12.0) == 1);          // 10 * 1.2
  CHECK(levels.level(14.4) == 2);          // 10 * 1.2^2
  CHECK(levels.level(13.0) == 1);          // log(1.3)/log(1.2) = 1.44 -> 1
  CHECK(levels.level(13.3) == 2);          // log(1.33)/log(1.2) = 1.56 -> 2
  CHECK(levels.scale(2) == Approx(1.44));
  CHECK(levels.information(1) == Approx(1.0 / 1.44));
  CHECK(ScaleLevels::neighbours(3, 4));
  CHECK_FALSE(ScaleLevels::neighbours(3, 5));
  const ScaleLevels from = ScaleLevels::from_sizes({20.f, 8.f, 0.f, 16.f}, 1.0);
  CHECK(from.reference_size() == Approx(8.0));
  CHECK(from.factor() == Approx(std::sqrt(2.0)));  // single-scale extractor
  CHECK(from.level(16.0) == 2);                   // 8 * sqrt(2)^2
  CHECK_THROWS_AS(ScaleLevels(1.0, 1.0), ConfigError);
}

SlamConfig config_with(const std::string& pipeline_name) {
  return slam_config_from_json({{"pipeline_config", "configs/thesis.json"}, {"pipeline_name", pipeline_name}}, "test");
}

TEST_CASE("stereo: a rectified pair with known disparity gives depth = bf / d", "[slam][frontend]") {
  const cv::Size size(320, 240);
  const cv::Mat left = textured_image(size, 3);
  const double disparity = 12.0;
  cv::Mat right;
  // The right camera sees every point `disparity` pixels further left.
  const cv::Matx23d shift(1, 0, -disparity, 0, 1, 0);
  cv::warpAffine(left, right, shift, size, cv::INTER_LINEAR, cv::BORDER_REFLECT);
  StereoFrame pair;
  pair.left = make_frame(left);
  pair.right = make_frame(right);
  StereoCamera camera;
  camera.fx = camera.fy = 300;
  camera.cx = 160;
  camera.cy = 120;
  camera.baseline = 0.1;
  camera.size = size;
  for (const char* name : {"ORB-BRIEF", "SURF-BRIEF", "GFTT-BRIEF"}) {
    const SlamConfig config = config_with(name);
    const Pipeline pipeline(config.pipeline, name);
    StereoFrontend frontend(pipeline, camera, config.frontend);
    const FrameFeatures f = frontend.process(pair);
    int stereo = 0, exact = 0;
    for (std::size_t i = 0; i < f.size(); ++i) {
      if (f.depth[i] <= 0) continue;
      ++stereo;
      // 300 * 0.1 / 12 = 2.5 m; half a pixel of disparity error is 4 %.
      if (std::abs(f.depth[i] - 2.5) < 0.1 && std::abs(f.keypoints[i].pt.x - f.right_u[i] - disparity) < 0.5) ++exact;
    }
    INFO(name << ": " << f.size() << " keypoints, " << stereo << " stereo, " << exact << " within 0.5 px");
    CHECK(stereo > 0.5 * static_cast<double>(f.size()));
    CHECK(exact > 0.9 * stereo);
  }
}

TEST_CASE("stereo rows: every stereo match is counted, an exact calibration leaves no offset, a wrong one a top/bottom offset and a warning", "[slam][frontend][sim]") {
  sim::SimOptions options = sim::resolve_options("garage-hot", {{"frames", 3}});
  options.calibration_error_left = {-0.008, 0.0, 0.0, 0.0, 0.0};  // configs/sim/calibration-error.json
  options.calibration_error_right = {0.024, -0.008, 0.0, 0.0, 0.0};
  const sim::Simulator simulator(options);
  const SlamConfig config = slam_config_from_json(Json::object(), "default");
  const Pipeline pipeline(config.pipeline, "default");
  auto rows_with = [&](const StereoCalibration& calibration, int& stereo_matches) {
    const Rectification rect = build_rectification(calibration, 0.0);
    FramePreparation preparation(ThermalParams{}, rect);
    StereoFrontend frontend(pipeline, StereoCamera::from_rectification(rect), config.frontend);
    stereo_matches = 0;
    for (int frame = 0; frame < 3; ++frame) {
      StereoFrame pair = simulator.render_pair(frame);
      preparation.prepare(pair);
      stereo_matches += frontend.process(pair).stereo_count();
    }
    return frontend.row_stats();
  };
  int exact_matches = 0, wrong_matches = 0;
  const StereoRowStats exact = rows_with(simulator.calibration(), exact_matches);
  const StereoRowStats wrong = rows_with(sim::written_calibration(simulator.calibration(), options), wrong_matches);
  INFO("exact: " << exact.to_json().dump() << "\nwrong: " << wrong.to_json().dump());
  CHECK(exact.count() == static_cast<std::size_t>(exact_matches));
  CHECK(wrong.count() == static_cast<std::size_t>(wrong_matches));
  REQUIRE(exact_matches > 300);
  CHECK(exact.worst_third_offset_px() < 0.2);
  CHECK_FALSE(exact.warning().has_value());
  // The right lens's k1 error bends its rows: the top third lies lower, the bottom one higher.
  CHECK(wrong.third_median_px(0) > 0.5);
  CHECK(wrong.third_median_px(2) < -0.2);
  REQUIRE(wrong.warning().has_value());
  CHECK_THAT(*wrong.warning(), Catch::Contains("calib stereo"));
}

TEST_CASE("stereo: depths on the simulated garage agree with the renderer's", "[slam][frontend][sim]") {
  sim::SimOptions options = sim::resolve_options("garage-hot", {{"frames", 1}});
  const sim::Simulator simulator(options);
  const StereoCalibration& calibration = simulator.calibration();
  const Rectification rect = build_rectification(calibration, 0.0);
  FramePreparation preparation(ThermalParams{}, rect);
  StereoFrame pair = simulator.render_pair(0);
  preparation.prepare(pair);
  const cv::Mat depth = simulator.render_depth(0, 0);  // raw left camera geometry

  const SlamConfig config = slam_config_from_json(Json::object(), "default");
  const Pipeline pipeline(config.pipeline, "default");
  const StereoCamera camera = StereoCamera::from_rectification(rect);
  StereoFrontend frontend(pipeline, camera, config.frontend);
  const FrameFeatures f = frontend.process(pair);

  std::vector<double> relative_errors, signed_errors;
  cv::Matx33d R1t = rect.R1.t();
  for (std::size_t i = 0; i < f.size(); ++i) {
    if (f.depth[i] <= 0) continue;
    const Eigen::Vector3d xr = camera.unproject(f.keypoints[i].pt.x, f.keypoints[i].pt.y, f.depth[i]);
    const cv::Vec3d xc = R1t * cv::Vec3d(xr.x(), xr.y(), xr.z());
    const std::vector<cv::Point2d> pixel = project_points(calibration.left, {{xc[0], xc[1], xc[2]}});
    if (!std::isfinite(pixel[0].x) || !std::isfinite(pixel[0].y)) continue;  // behind the camera
    const int u = static_cast<int>(std::lround(pixel[0].x)), v = static_cast<int>(std::lround(pixel[0].y));
    if (u < 0 || v < 0 || u >= depth.cols || v >= depth.rows) continue;
    // Keypoints sit on depth edges (pillar corners, car outlines), where a
    // pixel of position decides between near and far: the true depth is
    // the one of the 3 x 3 neighbourhood closest to the estimate.
    float truth = 0;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const int x = std::clamp(u + dx, 0, depth.cols - 1), y = std::clamp(v + dy, 0, depth.rows - 1);
        const float d = depth.at<float>(y, x);
        if (d > 0 && (truth == 0 || std::abs(d - xc[2]) < std::abs(truth - xc[2]))) truth = d;
      }
    if (truth <= 0) continue;
    relative_errors.push_back(std::abs(xc[2] - truth) / truth);
    signed_errors.push_back((xc[2] - truth) / truth);
  }
  REQUIRE(relative_errors.size() > 100);
  std::sort(relative_errors.begin(), relative_errors.end());
  const double median = relative_errors[relative_errors.size() / 2];
  const double p90 = relative_errors[relative_errors.size() * 9 / 10];
  std::sort(signed_errors.begin(), signed_errors.end());
  const double signed_median = signed_errors[signed_errors.size() / 2];
  INFO(relative_errors.size() << " stereo points, median relative depth error " << median << ", p90 " << p90 << ", signed median " << signed_median);
  // Measured (default SURF-BRIEF, frame 0 of garage-hot, 250 points up to
  // 80 baselines = 6.5 m): median 3.6 %, p90 12.6 %, signed median -0.08 %,
  // i.e. about 0.2 px of disparity at 5 m and no bias (a bias is a scale
  // error of the whole trajectory). Bounds at about 1.3-1.4x the spread.
  CHECK(median < 0.05);
  CHECK(p90 < 0.18);
  CHECK(std::abs(signed_median) < 0.01);
}

}  // namespace
}  // namespace firebot::slam
