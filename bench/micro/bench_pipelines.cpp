// Whole stereo pairs of the thesis combinations: detect left and right,
// describe both, match with cross-check, as the benchmark protocol times them
// (sec. 4.4.2). The right image is the left one shifted by 12 px with noise,
// like the reference pair in ../shared/reference/opencv-contrib-4.6.
// Compare with BM_Reference_OrbDetectAndCompute of the same run.

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>

#include "core/features.h"
#include "core/registry.h"
#include "tests/feature_fixtures.h"

namespace {

struct StereoBenchPair {
  firebot::Frame left;
  firebot::Frame right;
};

const StereoBenchPair& bench_pair() {
  static const StereoBenchPair pair = [] {
    const cv::Mat left = firebot::testing::textured_image(cv::Size(640, 512), 1);
    const cv::Mat shifted = firebot::testing::warp(left, firebot::testing::translation(-12.0, 0.0));
    return StereoBenchPair{firebot::testing::make_frame(left),
                           firebot::testing::make_frame(firebot::testing::add_gaussian_noise(shifted, 3.0))};
  }();
  return pair;
}

void run_pipeline(benchmark::State& state, const char* extractor_type, const char* descriptor_type,
                  const firebot::Json& descriptor_params) {
  cv::setNumThreads(1);
  using firebot::Registry;
  const auto extractor = Registry<firebot::Extractor>::instance().create(extractor_type);
  const auto descriptor = Registry<firebot::Descriptor>::instance().create(descriptor_type, descriptor_params);
  const auto matcher = Registry<firebot::Matcher>::instance().create("bruteforce");
  const auto& pair = bench_pair();
  std::size_t matches = 0, keypoints = 0;
  for (auto _ : state) {
    firebot::FeatureSet left{&pair.left, extractor->detect(pair.left), {}, descriptor->norm()};
    firebot::FeatureSet right{&pair.right, extractor->detect(pair.right), {}, descriptor->norm()};
    left.descriptors = descriptor->compute(pair.left, left.keypoints);
    right.descriptors = descriptor->compute(pair.right, right.keypoints);
    const auto found = matcher->match(left, right);
    matches = found.size();
    keypoints = left.keypoints.size();
    benchmark::DoNotOptimize(found.data());
  }
  state.counters["keypoints_left"] = static_cast<double>(keypoints);
  state.counters["matches"] = static_cast<double>(matches);
}

void BM_StereoPair_SurfBrief(benchmark::State& state) { run_pipeline(state, "surf", "brief", {}); }
void BM_StereoPair_SurfSurf(benchmark::State& state) {
  run_pipeline(state, "surf", "surf", {{"reuseOrientation", true}});
}
void BM_StereoPair_OrbOrb(benchmark::State& state) { run_pipeline(state, "orb", "orb", {}); }

}  // namespace

BENCHMARK(BM_StereoPair_SurfBrief)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_StereoPair_SurfSurf)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_StereoPair_OrbOrb)->Unit(benchmark::kMillisecond);
