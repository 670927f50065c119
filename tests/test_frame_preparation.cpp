// The frame-preparation stage (features/frame_preparation.h): the same
// result as its steps by hand, for 16- and 8-bit sources, frozen frames
// flagged per camera, and the one source of the thermal defaults.

#include <catch2/catch.hpp>
#include <fstream>

#include "core/params.h"
#include "features/frame_preparation.h"
#include "tests/feature_fixtures.h"

namespace firebot {
namespace {

StereoCalibration toy_calibration(cv::Size size) {
  StereoCalibration c;
  for (CameraModel* cam : {&c.left, &c.right}) {
    cam->resolution = size;
    cam->K = cv::Matx33d(300, 0, size.width / 2.0, 0, 300, size.height / 2.0, 0, 0, 1);
    cam->distortion = {-0.1, 0.01, 0.0, 0.0};
  }
  c.R = cv::Matx33d::eye();
  c.T = cv::Vec3d(-0.2, 0.0, 0.0);
  return c;
}

Frame raw_frame(const cv::Mat& raw16) {
  Frame f;
  f.raw16 = raw16.clone();
  f.source_bit_depth = 16;
  return f;
}

}  // namespace

TEST_CASE("frame preparation equals AGC, hot mask, frozen check and rectification by hand", "[frame_preparation]") {
  const cv::Size size(160, 128);
  cv::Mat raw = testing::textured_image16(size, 5);
  raw(cv::Rect(20, 20, 10, 10)).setTo(50000);  // a hot spot above I_max
  const Rectification rect = build_rectification(toy_calibration(size), 0.2);

  FramePreparation preparation(ThermalParams{}, rect);
  StereoFrame pair;
  pair.left = raw_frame(raw);
  pair.right = raw_frame(raw);
  CHECK(preparation.prepare(pair));  // first frames: not frozen

  Frame by_hand = raw_frame(raw);
  FrozenFrameDetector frozen;
  preprocess_frame(by_hand, ThermalParams{}, frozen);
  rectify_frame(by_hand, rect, false);
  CHECK(cv::norm(pair.right.img8, by_hand.img8, cv::NORM_INF) == 0.0);
  CHECK(cv::norm(pair.right.raw16, by_hand.raw16, cv::NORM_INF) == 0.0);
  CHECK(cv::norm(pair.right.mask, by_hand.mask, cv::NORM_INF) == 0.0);
  // The hot spot and the rectified border are masked.
  CHECK(cv::countNonZero(pair.left.mask) < static_cast<int>(pair.left.mask.total()));
  CHECK(preparation.rectification() != nullptr);

  // The same images again: both cameras frozen, the pair not usable; a new
  // left image alone unfreezes the left camera only.
  StereoFrame again;
  again.left = raw_frame(raw);
  again.right = raw_frame(raw);
  CHECK_FALSE(preparation.prepare(again));
  CHECK(again.left.frozen);
  CHECK(again.right.frozen);
  StereoFrame moved;
  moved.left = raw_frame(testing::textured_image16(size, 6));
  moved.right = raw_frame(raw);
  CHECK_FALSE(preparation.prepare(moved));
  CHECK_FALSE(moved.left.frozen);
  CHECK(moved.right.frozen);
  // After reset() nothing is compared with the old frames.
  preparation.reset();
  Frame fresh = raw_frame(raw);
  preparation.prepare(fresh, Side::Right);
  CHECK_FALSE(fresh.frozen);
}

TEST_CASE("frame preparation passes 8-bit frames through the AGC and masks no hot region", "[frame_preparation]") {
  const cv::Mat img8 = testing::textured_image(cv::Size(96, 64), 9);
  Frame frame = testing::make_frame(img8);
  frame.source_bit_depth = 8;
  FramePreparation preparation;  // no rectification: the camera's geometry
  preparation.prepare(frame, Side::Left);
  CHECK(cv::norm(frame.img8, img8, cv::NORM_INF) == 0.0);
  CHECK(frame.mask.empty());
  CHECK(frame.img8.size() == img8.size());
}

TEST_CASE("the thermal defaults come from the schemas, and configs/thermal.json says the same", "[frame_preparation]") {
  const ThermalParams defaults;
  CHECK(to_json(defaults) == to_json(thermal_params_from_json(Json::object())));
  CHECK(defaults.agc.upper_percent == schema_default(agc_schema(), "upper_percent").get<double>());
  CHECK(defaults.agc.max_intensity == 40000);  // sec. 5.1
  CHECK(defaults.hot_mask_margin_px == 5);
  const Json shipped = read_json_file(std::string(FIREBOT_SOURCE_DIR) + "/configs/thermal.json");
  CHECK(thermal_params_from_json(shipped).agc.max_intensity == defaults.agc.max_intensity);
  CHECK(to_json(thermal_params_from_json(shipped)) == to_json(defaults));
  CHECK_THROWS_AS(schema_default(agc_schema(), "no_such_parameter"), std::logic_error);
}

}  // namespace firebot
