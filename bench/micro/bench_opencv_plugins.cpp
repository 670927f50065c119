// The OpenCV feature wrappers with their thesis defaults (sec. 4.4.1), single
// thread, on the 640x512 textured image of BM_Reference_OrbDetectAndCompute
// (bench_reference.cpp): report time / reference time from the same run.
// Counters: keypoints per image and s_per_1000kp (time per 1000 keypoints,
// the extractor's output or the descriptor's input).

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>

#include "core/features.h"
#include "core/registry.h"
#include "tests/feature_fixtures.h"

namespace {

const firebot::Frame& bench_frame() {
  static const firebot::Frame frame = firebot::testing::make_frame(firebot::testing::textured_image(cv::Size(640, 512), 1));
  return frame;
}

void set_keypoint_counters(benchmark::State& state, std::size_t keypoints) {
  state.counters["keypoints"] = static_cast<double>(keypoints);
  state.counters["s_per_1000kp"] = benchmark::Counter(static_cast<double>(keypoints) / 1000.0,
                                                      benchmark::Counter::kIsIterationInvariantRate |
                                                          benchmark::Counter::kInvert);
}

void BM_OpenCvExtractor(benchmark::State& state, const char* name) {
  cv::setNumThreads(1);
  const auto extractor = firebot::Registry<firebot::Extractor>::instance().create(name);
  std::vector<cv::KeyPoint> keypoints;
  for (auto _ : state) {
    keypoints = extractor->detect(bench_frame());
    benchmark::DoNotOptimize(keypoints.data());
  }
  set_keypoint_counters(state, keypoints.size());
}

// Describes the keypoints of `extractor_name` (detected once, outside the
// timing); the copy of the keypoint vector per iteration is included (small).
void BM_OpenCvDescriptor(benchmark::State& state, const char* descriptor_name, const char* extractor_name) {
  cv::setNumThreads(1);
  const auto keypoints = firebot::Registry<firebot::Extractor>::instance().create(extractor_name)->detect(bench_frame());
  const auto descriptor = firebot::Registry<firebot::Descriptor>::instance().create(descriptor_name);
  cv::Mat descriptors;
  for (auto _ : state) {
    auto described = keypoints;
    descriptors = descriptor->compute(bench_frame(), described);
    benchmark::DoNotOptimize(descriptors.data);
  }
  set_keypoint_counters(state, keypoints.size());
  state.counters["described"] = static_cast<double>(descriptors.rows);
}

}  // namespace

BENCHMARK_CAPTURE(BM_OpenCvExtractor, sift, "sift")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_OpenCvExtractor, orb, "orb")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_OpenCvExtractor, gftt, "gftt")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_OpenCvExtractor, brisk, "brisk")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_OpenCvDescriptor, sift_on_sift, "sift", "sift")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_OpenCvDescriptor, brisk_on_gftt, "brisk", "gftt")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_OpenCvDescriptor, orb_on_orb, "orb", "orb")->Unit(benchmark::kMillisecond);
