// Our SURF (plugins/common/surf_core.h) on the 640x512 textured image, single
// thread. Compare with BM_Reference_OrbDetectAndCompute of the same run
// (bench_reference.cpp); target: detect + 64-d describe <= 2x that.

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>

#include "core/features.h"
#include "core/registry.h"
#include "tests/feature_fixtures.h"

namespace {

const firebot::Frame& surf_bench_frame() {
  static const firebot::Frame frame = firebot::testing::make_frame(firebot::testing::textured_image(cv::Size(640, 512), 1));
  return frame;
}

std::unique_ptr<firebot::Extractor> surf_extractor() {
  return firebot::Registry<firebot::Extractor>::instance().create("surf");
}

}  // namespace

static void BM_SurfDetect(benchmark::State& state) {
  cv::setNumThreads(1);
  const auto extractor = surf_extractor();
  std::vector<cv::KeyPoint> keypoints;
  for (auto _ : state) {
    keypoints = extractor->detect(surf_bench_frame());
    benchmark::DoNotOptimize(keypoints.data());
  }
  state.counters["keypoints"] = static_cast<double>(keypoints.size());
}
BENCHMARK(BM_SurfDetect)->Unit(benchmark::kMillisecond);

static void BM_SurfDetectAndDescribe64(benchmark::State& state) {
  cv::setNumThreads(1);
  const auto extractor = surf_extractor();
  const auto descriptor = firebot::Registry<firebot::Descriptor>::instance().create("surf", {{"extended", false}, {"reuseOrientation", true}});
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
  for (auto _ : state) {
    keypoints = extractor->detect(surf_bench_frame());
    descriptors = descriptor->compute(surf_bench_frame(), keypoints);
    benchmark::DoNotOptimize(descriptors.data);
  }
  state.counters["keypoints"] = static_cast<double>(keypoints.size());
}
BENCHMARK(BM_SurfDetectAndDescribe64)->Unit(benchmark::kMillisecond);

// 128-d description only, reported per 1000 keypoints. The keypoints come
// from our extractor with their angles, which the descriptor reuses
// (reuseOrientation = true, as in the SURF pipeline); `recompute` = 1 sets
// reuseOrientation = false, so the orientation is computed again per keypoint
// (what OpenCV's SURF::compute does, and what this benchmark measured before
// the parameter existed).
static void BM_SurfDescribe128Per1000(benchmark::State& state) {
  cv::setNumThreads(1);
  const bool recompute = state.range(0) != 0;
  const auto descriptor = firebot::Registry<firebot::Descriptor>::instance().create(
      "surf", {{"extended", true}, {"reuseOrientation", !recompute}});
  const std::vector<cv::KeyPoint> detected = surf_extractor()->detect(surf_bench_frame());
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
  for (auto _ : state) {
    keypoints = detected;
    descriptors = descriptor->compute(surf_bench_frame(), keypoints);
    benchmark::DoNotOptimize(descriptors.data);
  }
  state.counters["keypoints"] = static_cast<double>(keypoints.size());
  // Seconds per 1000 keypoints: elapsed time / (iterations * keypoints / 1000).
  state.counters["s_per_1000_keypoints"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * static_cast<double>(detected.size()) / 1000.0,
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_SurfDescribe128Per1000)->ArgName("recompute")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
