// Contract tests over every registered extractor and descriptor
// (Registry<T>::entries(), no hand-written list): a newly registered plugin
// is held to the promises of features/features.h without editing this file.
// Matchers have their own file (test_matcher_contracts.cpp).

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <map>
#include <set>

#include "core/registry.h"
#include "features/features.h"
#include "features/frame_preparation.h"
#include "tests/feature_fixtures.h"

namespace firebot {
namespace {

// A 16-bit thermal-like frame through the frame-preparation stage, so both
// img8 and raw16 are what the plugins see in the benchmark.
Frame contract_frame(unsigned seed = 3) {
  Frame frame;
  frame.raw16 = testing::textured_image16(cv::Size(320, 256), seed);
  frame.source_bit_depth = 16;
  FramePreparation preparation;
  preparation.prepare(frame, Side::Left);
  return frame;
}

std::vector<std::string> extractor_names() {
  std::vector<std::string> names;
  for (const auto& [name, unused] : Registry<Extractor>::instance().entries()) names.push_back(name);
  return names;
}

std::vector<std::string> descriptor_names() {
  std::vector<std::string> names;
  for (const auto& [name, unused] : Registry<Descriptor>::instance().entries()) names.push_back(name);
  return names;
}

bool same_keypoints(const std::vector<cv::KeyPoint>& a, const std::vector<cv::KeyPoint>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (a[i].pt != b[i].pt || a[i].size != b[i].size || a[i].angle != b[i].angle || a[i].response != b[i].response ||
        a[i].octave != b[i].octave)
      return false;
  return true;
}

bool usable_at(const cv::Mat& mask, const cv::Point2f& p) {
  const int x = std::clamp(static_cast<int>(std::lround(p.x)), 0, mask.cols - 1);
  const int y = std::clamp(static_cast<int>(std::lround(p.y)), 0, mask.rows - 1);
  return mask.at<std::uint8_t>(y, x) != 0;
}

}  // namespace

TEST_CASE("the registry holds every thesis plugin, so the contracts below cover them", "[contracts]") {
  // Guards against an empty or truncated registry making every loop below vacuous.
  const std::vector<std::string> extractor_list = extractor_names(), descriptor_list = descriptor_names();
  const std::set<std::string> extractors(extractor_list.begin(), extractor_list.end());
  for (const char* name : {"sift", "surf", "orb", "fast", "gftt", "brisk", "harris_laplace", "gradient8", "gradient16"})
    CHECK(extractors.count(name) == 1);
  const std::set<std::string> descriptors(descriptor_list.begin(), descriptor_list.end());
  for (const char* name : {"sift", "surf", "orb", "brief", "brisk", "freak", "cnn"}) CHECK(descriptors.count(name) == 1);
}

TEST_CASE("every extractor returns keypoints with the documented fields, deterministically", "[contracts]") {
  const Frame frame = contract_frame();
  for (const std::string& name : extractor_names()) {
    INFO("extractor " << name);
    const auto extractor = Registry<Extractor>::instance().create(name);
    const std::vector<cv::KeyPoint> keypoints = extractor->detect(frame);
    REQUIRE(keypoints.size() >= 20);  // the texture has plenty for every detector
    CHECK(same_keypoints(keypoints, extractor->detect(frame)));
    CHECK(extractor->scale_factor() >= 1.0);
    std::map<int, std::vector<float>> sizes_by_octave;
    for (const cv::KeyPoint& kp : keypoints) {
      CHECK(kp.pt.x >= 0.f);
      CHECK(kp.pt.y >= 0.f);
      CHECK(kp.pt.x <= static_cast<float>(frame.img8.cols - 1));
      CHECK(kp.pt.y <= static_cast<float>(frame.img8.rows - 1));
      CHECK(kp.size > 0.f);
      CHECK((kp.angle == -1.f || (kp.angle >= 0.f && kp.angle < 360.f)));
      CHECK(std::isfinite(kp.response));
      CHECK(kp.octave >= 0);
      if (extractor->scale_factor() == 1.0) CHECK(kp.octave == 0);
      sizes_by_octave[kp.octave].push_back(kp.size);
    }
    // Coarser levels measure larger regions: the median size grows with the octave.
    float previous_median = 0.f;
    for (auto& [octave, sizes] : sizes_by_octave) {
      if (sizes.size() < 5) continue;
      std::nth_element(sizes.begin(), sizes.begin() + static_cast<std::ptrdiff_t>(sizes.size() / 2), sizes.end());
      const float median = sizes[sizes.size() / 2];
      INFO("octave " << octave);
      CHECK(median >= previous_median);
      previous_median = median;
    }
  }
}

TEST_CASE("every extractor honours the frame's mask and the caller's mask", "[contracts]") {
  Frame frame = contract_frame();
  // The frame masks the top band, the caller the left half.
  frame.mask = cv::Mat(frame.img8.size(), CV_8UC1, cv::Scalar(255));
  frame.mask.rowRange(0, 64).setTo(0);
  DetectOptions options;
  options.mask = cv::Mat(frame.img8.size(), CV_8UC1, cv::Scalar(255));
  options.mask.colRange(0, 160).setTo(0);
  for (const std::string& name : extractor_names()) {
    INFO("extractor " << name);
    const auto extractor = Registry<Extractor>::instance().create(name);
    const std::vector<cv::KeyPoint> keypoints = extractor->detect(frame, options);
    std::size_t masked_without_mask = 0;
    for (const cv::KeyPoint& kp : extractor->detect(contract_frame()))
      masked_without_mask += !usable_at(frame.mask, kp.pt) || !usable_at(options.mask, kp.pt);
    CHECK(masked_without_mask > 10);  // meaningful: the masked part has features
    CHECK(keypoints.size() > 10);     // and the usable quarter still does
    std::size_t in_masked = 0;
    for (const cv::KeyPoint& kp : keypoints) in_masked += !usable_at(frame.mask, kp.pt) || !usable_at(options.mask, kp.pt);
    CHECK(in_masked == 0);
  }
  // A caller's mask of the wrong size is a clear error, not a crash.
  DetectOptions wrong;
  wrong.mask = cv::Mat(10, 10, CV_8UC1, cv::Scalar(255));
  CHECK_THROWS_AS(Registry<Extractor>::instance().create("fast")->detect(frame, wrong), ConfigError);
}

TEST_CASE("every plugin rejects a bad frame and an unknown parameter with a typed error", "[contracts]") {
  const Frame good = contract_frame();
  Frame empty;  // no images at all
  Frame wrong_mask = good;
  wrong_mask.mask = cv::Mat(cv::Size(32, 16), CV_8UC1, cv::Scalar(255));
  // The image the plugin reads has the other depth (img8 as 16-bit, raw16 as 8-bit).
  auto wrong_type = [&](InputDepth depth) {
    Frame f = good;
    (depth == InputDepth::Bits8 ? f.img8 : f.raw16) = depth == InputDepth::Bits8 ? good.raw16 : good.img8;
    return f;
  };
  for (const std::string& name : extractor_names()) {
    INFO("extractor " << name);
    const auto extractor = Registry<Extractor>::instance().create(name);
    CHECK_THROWS_AS(extractor->detect(empty), ConfigError);
    CHECK_THROWS_AS(extractor->detect(wrong_mask), ConfigError);
    CHECK_THROWS_AS(extractor->detect(wrong_type(extractor->input_depth())), ConfigError);
    CHECK_THROWS_WITH(Registry<Extractor>::instance().create(name, {{"bogus", 1}}),
                      Catch::Contains("unknown parameter 'bogus'"));
    CHECK_THROWS_AS(Registry<Extractor>::instance().create(name, {{"bogus", 1}}), ConfigError);
  }
  for (const std::string& name : descriptor_names()) {
    INFO("descriptor " << name);
    const auto descriptor = Registry<Descriptor>::instance().create(name);
    std::vector<cv::KeyPoint> keypoints = {cv::KeyPoint(160.f, 128.f, 12.f)};
    CHECK_THROWS_AS(descriptor->compute(empty, keypoints), ConfigError);
    keypoints = {cv::KeyPoint(160.f, 128.f, 12.f)};
    CHECK_THROWS_AS(descriptor->compute(wrong_type(descriptor->input_depth()), keypoints), ConfigError);
    CHECK_THROWS_AS(Registry<Descriptor>::instance().create(name, {{"bogus", 1}}), ConfigError);
  }
}

TEST_CASE("every extractor keeps the strongest keypoints within a budget", "[contracts]") {
  const Frame frame = contract_frame();
  for (const std::string& name : extractor_names()) {
    INFO("extractor " << name);
    const auto extractor = Registry<Extractor>::instance().create(name);
    const std::vector<cv::KeyPoint> all = extractor->detect(frame);
    REQUIRE(all.size() >= 20);
    DetectOptions options;
    options.max_keypoints = static_cast<int>(all.size() / 3);
    const std::vector<cv::KeyPoint> kept = extractor->detect(frame, options);
    REQUIRE(kept.size() == static_cast<std::size_t>(options.max_keypoints));
    // Every kept response is at least every dropped one.
    float weakest_kept = kept.front().response;
    for (const cv::KeyPoint& kp : kept) weakest_kept = std::min(weakest_kept, kp.response);
    std::size_t stronger_than_weakest = 0;
    for (const cv::KeyPoint& kp : all) stronger_than_weakest += kp.response > weakest_kept;
    CHECK(stronger_than_weakest < kept.size());
  }
}

TEST_CASE("a keypoint budget with a grid spreads the keypoints over the cells", "[contracts]") {
  // By hand: 4 cells of a 100 x 100 image, budget 4; the top-left cell has the
  // 5 strongest, each other cell one weak keypoint. Without a grid all 4 go to
  // the top-left cell; with a 2 x 2 grid each cell keeps its best.
  std::vector<cv::KeyPoint> keypoints;
  for (int i = 0; i < 5; ++i) keypoints.emplace_back(cv::Point2f(10.f + i, 10.f), 3.f, -1.f, 100.f - i);
  keypoints.emplace_back(cv::Point2f(80.f, 10.f), 3.f, -1.f, 1.f);
  keypoints.emplace_back(cv::Point2f(10.f, 80.f), 3.f, -1.f, 2.f);
  keypoints.emplace_back(cv::Point2f(80.f, 80.f), 3.f, -1.f, 3.f);
  auto plain = keypoints;
  retain_strongest(plain, 4, {}, cv::Size(100, 100));
  REQUIRE(plain.size() == 4);
  for (const cv::KeyPoint& kp : plain) CHECK(kp.pt.x < 50.f);
  auto spread = keypoints;
  retain_strongest(spread, 4, cv::Size(2, 2), cv::Size(100, 100));
  REQUIRE(spread.size() == 4);
  CHECK(spread[0].response == 100.f);  // the input order is kept
  CHECK(spread[1].response == 1.f);
  CHECK(spread[2].response == 2.f);
  CHECK(spread[3].response == 3.f);
  // Empty cells give their share to the strongest of the rest.
  auto one_cell = std::vector<cv::KeyPoint>(keypoints.begin(), keypoints.begin() + 5);
  retain_strongest(one_cell, 3, cv::Size(2, 2), cv::Size(100, 100));
  REQUIRE(one_cell.size() == 3);
  CHECK(one_cell[2].response == 98.f);

  // Through a real extractor: every 4 x 4 cell that has keypoints keeps some.
  const Frame frame = contract_frame();
  const auto extractor = Registry<Extractor>::instance().create("fast");
  DetectOptions options;
  options.max_keypoints = 64;
  options.grid = cv::Size(4, 4);
  const auto all = extractor->detect(frame);
  const auto kept = extractor->detect(frame, options);
  CHECK(kept.size() == 64);
  auto cell = [&](const cv::KeyPoint& kp) { return static_cast<int>(kp.pt.y) / 64 * 4 + static_cast<int>(kp.pt.x) / 80; };
  std::set<int> cells_all, cells_kept;
  for (const auto& kp : all) cells_all.insert(cell(kp));
  for (const auto& kp : kept) cells_kept.insert(cell(kp));
  CHECK(cells_kept == cells_all);
}

TEST_CASE("every descriptor returns its declared shape and the indices of the keypoints it kept", "[contracts]") {
  const Frame frame = contract_frame();
  // Keypoints of a multi-scale detector, plus some no descriptor can describe
  // (outside the image) and some near the border that some drop.
  std::vector<cv::KeyPoint> input = Registry<Extractor>::instance().create("surf")->detect(frame);
  REQUIRE(input.size() >= 20);
  input.resize(std::min<std::size_t>(input.size(), 120));
  input.insert(input.begin() + 3, cv::KeyPoint(-50.f, 20.f, 10.f));
  input.emplace_back(1.f, 1.f, 12.f);
  input.emplace_back(5000.f, 5000.f, 12.f);
  for (const std::string& name : descriptor_names()) {
    INFO("descriptor " << name);
    const auto descriptor = Registry<Descriptor>::instance().create(name);
    const DescriptorInfo info = descriptor->info();
    CHECK(info.length > 0);
    CHECK((info.type == CV_8U || info.type == CV_32F));
    CHECK(info.binary() == (info.type == CV_8U));
    CHECK(descriptor->norm() == info.norm);

    std::vector<cv::KeyPoint> keypoints = input;
    std::vector<int> kept;
    const cv::Mat rows = descriptor->compute(frame, keypoints, &kept);
    CHECK(rows.cols == info.length);
    CHECK(rows.type() == info.type);
    REQUIRE(static_cast<std::size_t>(rows.rows) == keypoints.size());
    REQUIRE(kept.size() == keypoints.size());
    CHECK(keypoints.size() >= input.size() / 10);  // ORB's 50 px patch leaves the least
    CHECK(keypoints.size() <= input.size() - 2);  // the two far outside are never described
    for (std::size_t i = 0; i < kept.size(); ++i) {
      REQUIRE(kept[i] >= 0);
      REQUIRE(static_cast<std::size_t>(kept[i]) < input.size());
      if (i > 0) CHECK(kept[i] > kept[i - 1]);
      CHECK(keypoints[i].pt == input[static_cast<std::size_t>(kept[i])].pt);
      CHECK(keypoints[i].size == input[static_cast<std::size_t>(kept[i])].size);
      CHECK(keypoints[i].octave == input[static_cast<std::size_t>(kept[i])].octave);
    }
    // Deterministic, and no rows for no keypoints, still of the declared shape.
    std::vector<cv::KeyPoint> again = input;
    CHECK(cv::norm(descriptor->compute(frame, again), rows, cv::NORM_INF) == 0.0);
    std::vector<cv::KeyPoint> none;
    const cv::Mat empty = descriptor->compute(frame, none);
    CHECK(empty.rows == 0);
    CHECK(empty.cols == info.length);
    CHECK(empty.type() == info.type);
  }
}

TEST_CASE("no descriptor reads the keypoint's octave", "[contracts]") {
  // features/features.h: a descriptor may describe any extractor's keypoints,
  // so what it computes depends on position, size and angle only.
  const Frame frame = contract_frame();
  std::vector<cv::KeyPoint> input = Registry<Extractor>::instance().create("orb")->detect(frame);
  REQUIRE(input.size() >= 20);
  input.resize(std::min<std::size_t>(input.size(), 80));
  std::vector<cv::KeyPoint> shuffled = input;
  for (std::size_t i = 0; i < shuffled.size(); ++i) shuffled[i].octave = static_cast<int>((i * 7) % 5);
  for (const std::string& name : descriptor_names()) {
    INFO("descriptor " << name);
    const auto descriptor = Registry<Descriptor>::instance().create(name);
    std::vector<cv::KeyPoint> a = input, b = shuffled;
    const cv::Mat da = descriptor->compute(frame, a), db = descriptor->compute(frame, b);
    REQUIRE(da.rows == db.rows);
    CHECK(cv::norm(da, db, cv::NORM_INF) == 0.0);
  }
}

TEST_CASE("detect_and_describe equals detection then description for every same-named pair", "[contracts]") {
  // The scratch an extractor hands its own family's descriptor (SURF's
  // integral image) must change nothing but the cost.
  const Frame frame = contract_frame();
  for (const std::string& name : extractor_names()) {
    if (!Registry<Descriptor>::instance().contains(name)) continue;
    INFO("plugin " << name);
    const auto extractor = Registry<Extractor>::instance().create(name);
    const auto descriptor = Registry<Descriptor>::instance().create(name);
    DetectOptions options;
    options.max_keypoints = 200;
    const FeatureSet joint = detect_and_describe(*extractor, descriptor.get(), frame, options);
    std::vector<cv::KeyPoint> keypoints = extractor->detect(frame, options);
    const cv::Mat separate = descriptor->compute(frame, keypoints);
    CHECK(joint.frame == &frame);
    CHECK(joint.norm == descriptor->norm());
    REQUIRE(joint.keypoints.size() == keypoints.size());
    REQUIRE(joint.descriptors.rows == separate.rows);
    CHECK(cv::norm(joint.descriptors, separate, cv::NORM_INF) == 0.0);
  }
}

}  // namespace firebot

namespace firebot {

TEST_CASE("every extractor measures angles the same way round", "[contracts]") {
  // Rotating the image by +30 degrees with cv::getRotationMatrix2D (counter-
  // clockwise as displayed, i.e. from +x towards -y in image coordinates)
  // must change every orientation by -30 degrees: angles run from +x towards
  // +y, as atan2(dy, dx) in image coordinates (features/features.h).
  // Measured: brisk, orb, sift and surf all give a median change of 328-330.
  const cv::Size size(320, 256);
  const cv::Mat base = testing::textured_image(size, 3);
  const cv::Matx33d H = testing::rotation_scale_about_center(size, 30.0, 1.0);
  const cv::Mat rotated = testing::warp(base, H);
  std::size_t oriented_extractors = 0;
  for (const std::string& name : extractor_names()) {
    INFO("extractor " << name);
    const auto extractor = Registry<Extractor>::instance().create(name);
    const auto a = extractor->detect(testing::make_frame(base)), b = extractor->detect(testing::make_frame(rotated));
    const bool oriented = std::any_of(a.begin(), a.end(), [](const cv::KeyPoint& k) { return k.angle >= 0.f; });
    if (!oriented) continue;  // no orientations at all (angle -1): nothing to agree on
    ++oriented_extractors;
    std::vector<double> changes;
    for (const cv::KeyPoint& ka : a) {
      const cv::Point2f p = testing::apply(H, ka.pt);
      for (const cv::KeyPoint& kb : b)
        if (cv::norm(kb.pt - p) < 1.0 && std::abs(kb.size - ka.size) < 0.2 * ka.size) {
          changes.push_back(std::fmod(kb.angle - ka.angle + 720.0, 360.0));
          break;
        }
    }
    REQUIRE(changes.size() >= 20);
    std::nth_element(changes.begin(), changes.begin() + static_cast<std::ptrdiff_t>(changes.size() / 2), changes.end());
    CHECK(changes[changes.size() / 2] == Approx(330.0).margin(5.0));
  }
  CHECK(oriented_extractors >= 4);  // brisk, orb, sift, surf
}

}  // namespace firebot
