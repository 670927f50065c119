// Gradient-based features (gradient8 / gradient16 detect), NCC tracking of
// 1000 points, and epipolar-band vs brute-force matching of 1500 x 1500
// binary descriptors. Quote as ratios to BM_Reference_OrbDetectAndCompute
// (bench_reference.cpp) from the same run.

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "features/features.h"
#include "core/registry.h"
#include "features/plugins/common/ncc.h"
#include "tests/feature_fixtures.h"

namespace {

using firebot::Extractor;
using firebot::FeatureSet;
using firebot::Frame;
using firebot::Matcher;
using firebot::Registry;

cv::Mat shifted_left_by(const cv::Mat& image, double d) {
  cv::Mat out;
  cv::warpAffine(image, out, cv::Matx23d(1, 0, d, 0, 1, 0), image.size(), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP,
                 cv::BORDER_REPLICATE);
  return out;
}

void detect(benchmark::State& state, const char* name, const cv::Mat& image) {
  cv::setNumThreads(1);
  const Frame frame = firebot::testing::make_frame(image);
  const auto extractor = Registry<Extractor>::instance().create(name);
  std::vector<cv::KeyPoint> keypoints;
  for (auto _ : state) {
    keypoints = extractor->detect(frame);
    benchmark::DoNotOptimize(keypoints.data());
  }
  state.counters["keypoints"] = static_cast<double>(keypoints.size());
}

void BM_Gradient8Detect(benchmark::State& state) {
  detect(state, "gradient8", firebot::testing::textured_image(cv::Size(640, 512), 1));
}
BENCHMARK(BM_Gradient8Detect)->Unit(benchmark::kMillisecond);

void BM_Gradient16Detect(benchmark::State& state) {
  detect(state, "gradient16", firebot::testing::textured_image16(cv::Size(640, 512), 1));
}
BENCHMARK(BM_Gradient16Detect)->Unit(benchmark::kMillisecond);

void BM_HarrisLaplaceDetect(benchmark::State& state) {
  detect(state, "harris_laplace", firebot::testing::textured_image(cv::Size(640, 512), 1));
}
BENCHMARK(BM_HarrisLaplaceDetect)->Unit(benchmark::kMillisecond);

// 1000 gradient16 points tracked into a pair with disparity 5 (thesis settings).
void BM_NccTrack1000(benchmark::State& state) {
  cv::setNumThreads(1);
  const bool sixteen = state.range(0) == 16;
  const cv::Mat image = sixteen ? firebot::testing::textured_image16(cv::Size(640, 512), 1)
                                : firebot::testing::textured_image(cv::Size(640, 512), 1);
  const Frame left = firebot::testing::make_frame(image);
  const Frame right = firebot::testing::make_frame(shifted_left_by(image, 5.0));
  auto keypoints = Registry<Extractor>::instance().create("gradient8", {{"minDistance", 8.0}})->detect(left);
  keypoints.resize(std::min<std::size_t>(keypoints.size(), 1000));
  firebot::NccParams params;
  params.depth = sixteen ? firebot::InputDepth::Bits16 : firebot::InputDepth::Bits8;
  std::vector<firebot::TrackedPoint> tracked;
  for (auto _ : state) {
    tracked = firebot::track_ncc(left, keypoints, right, params);
    benchmark::DoNotOptimize(tracked.data());
  }
  state.counters["points"] = static_cast<double>(keypoints.size());
  state.counters["tracked"] = static_cast<double>(tracked.size());
}
BENCHMARK(BM_NccTrack1000)->Arg(8)->Arg(16)->Unit(benchmark::kMillisecond);

// 1500 x 1500 random 32-byte descriptors, every left one with a planted
// partner (disparity 0-128, |dy| <= 2, 10 bits flipped) among random others.
std::pair<FeatureSet, FeatureSet> planted_descriptors() {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> ux(140.0f, 630.0f), uy(5.0f, 505.0f), udy(-2.0f, 2.0f), ud(0.0f, 128.0f);
  std::uniform_int_distribution<int> byte(0, 255), bit(0, 255);
  const int n = 1500;
  FeatureSet left, right;
  left.norm = right.norm = firebot::DescriptorNorm::Hamming;
  left.descriptors.create(n, 32, CV_8UC1);
  right.descriptors.create(n, 32, CV_8UC1);
  for (int i = 0; i < n; ++i) {
    const cv::Point2f p(ux(rng), uy(rng));
    left.keypoints.emplace_back(p, 7.0f);
    right.keypoints.emplace_back(cv::Point2f(p.x - ud(rng), p.y + udy(rng)), 7.0f);
    for (int b = 0; b < 32; ++b) left.descriptors.at<std::uint8_t>(i, b) = static_cast<std::uint8_t>(byte(rng));
    left.descriptors.row(i).copyTo(right.descriptors.row(i));
    for (int f = 0; f < 10; ++f) {
      const int which = bit(rng);
      right.descriptors.at<std::uint8_t>(i, which / 8) ^= static_cast<std::uint8_t>(1 << (which % 8));
    }
  }
  return {left, right};
}

void match(benchmark::State& state, const char* name) {
  cv::setNumThreads(1);
  const auto [left, right] = planted_descriptors();
  const auto matcher = Registry<Matcher>::instance().create(name);
  std::vector<cv::DMatch> matches;
  for (auto _ : state) {
    matches = matcher->match(left, right);
    benchmark::DoNotOptimize(matches.data());
  }
  state.counters["matches"] = static_cast<double>(matches.size());
}

void BM_EpipolarMatch1500(benchmark::State& state) { match(state, "epipolar"); }
BENCHMARK(BM_EpipolarMatch1500)->Unit(benchmark::kMillisecond);

void BM_BruteForceMatch1500(benchmark::State& state) { match(state, "bruteforce"); }
BENCHMARK(BM_BruteForceMatch1500)->Unit(benchmark::kMillisecond);

}  // namespace
