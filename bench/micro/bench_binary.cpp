// Binary descriptors and Hamming matching. Quote as ratios to
// BM_Reference_OrbDetectAndCompute (bench_reference.cpp) from the same run:
// - BRIEF-64 and FREAK describing 1000 ORB keypoints on a 640x512 image
//   (keypoints detected once, outside the timed loop; some are dropped near
//   the border, the counter `described` says how many remain);
// - cross-checked brute-force matching of 1500 x 1500 64-byte descriptors,
//   through the project's "bruteforce" matcher plugin and by calling the
//   popcount matcher of features/hamming.h directly. The plugin hands Hamming
//   descriptors to that same popcount matcher, so the two differ only by the
//   plugin's checks and dispatch; neither is OpenCV's BFMatcher.

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>

#include "bench/micro/bench_frames.h"
#include "features/features.h"
#include "core/registry.h"
#include "features/hamming.h"
#include "tests/feature_fixtures.h"

namespace {

using firebot::microbench::random_binary_descriptors;
using firebot::Descriptor;
using firebot::Registry;

void describe_1000(benchmark::State& state, const std::string& type, const firebot::Json& params) {
  cv::setNumThreads(1);
  const cv::Mat image = firebot::testing::textured_image(cv::Size(640, 512), 1);
  const firebot::Frame frame = firebot::testing::make_frame(image);
  std::vector<cv::KeyPoint> detected;
  cv::ORB::create(1000)->detect(image, detected);
  const auto descriptor = Registry<Descriptor>::instance().create(type, params);
  std::vector<cv::KeyPoint> keypoints;
  for (auto _ : state) {
    keypoints = detected;
    const cv::Mat descriptors = descriptor->compute(frame, keypoints);
    benchmark::DoNotOptimize(descriptors.data);
  }
  state.counters["keypoints"] = static_cast<double>(detected.size());
  state.counters["described"] = static_cast<double>(keypoints.size());
}

void BM_Brief64_Describe1000(benchmark::State& state) { describe_1000(state, "brief", {{"descriptorSize", 64}}); }
BENCHMARK(BM_Brief64_Describe1000)->Unit(benchmark::kMillisecond);

void BM_Freak_Describe1000(benchmark::State& state) { describe_1000(state, "freak", firebot::Json::object()); }
BENCHMARK(BM_Freak_Describe1000)->Unit(benchmark::kMillisecond);

void BM_BruteForceMatcher_Hamming1500x1500(benchmark::State& state) {
  cv::setNumThreads(1);
  firebot::FeatureSet left, right;
  left.descriptors = random_binary_descriptors(1500, 1);
  right.descriptors = random_binary_descriptors(1500, 2);
  left.norm = right.norm = firebot::DescriptorNorm::Hamming;
  const auto matcher = Registry<firebot::Matcher>::instance().create("bruteforce", {{"crossCheck", true}});
  std::size_t matches = 0;
  for (auto _ : state) {
    const auto result = matcher->match(left, right);
    matches = result.size();
    benchmark::DoNotOptimize(result.data());
  }
  state.counters["matches"] = static_cast<double>(matches);
}
BENCHMARK(BM_BruteForceMatcher_Hamming1500x1500)->Unit(benchmark::kMillisecond);

void BM_PopcountMatcher_Hamming1500x1500(benchmark::State& state) {
  cv::setNumThreads(1);
  const cv::Mat query = random_binary_descriptors(1500, 1), train = random_binary_descriptors(1500, 2);
  std::size_t matches = 0;
  for (auto _ : state) {
    const auto result = firebot::binary::match_hamming(query, train, true);
    matches = result.size();
    benchmark::DoNotOptimize(result.data());
  }
  state.counters["matches"] = static_cast<double>(matches);
}
BENCHMARK(BM_PopcountMatcher_Hamming1500x1500)->Unit(benchmark::kMillisecond);

}  // namespace
