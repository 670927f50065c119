// Our SURF (features/plugins/common/surf_core.h), single thread, on the textured
// image and on the garage-hot frame (bench_frames.h; its mask honoured).
// Compare with BM_Reference_OrbDetectAndCompute of the same run and image
// (bench_reference.cpp); target: detect + 64-d describe <= 2x that.
// Counters: keypoints per image, s_per_1000kp (time per 1000 keypoints).

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>

#include "bench/micro/bench_frames.h"
#include "features/features.h"
#include "core/registry.h"
#include "features/plugins/common/surf_core.h"

namespace {

using firebot::microbench::bench_frame;
using firebot::microbench::BenchImage;
using firebot::microbench::set_keypoint_counters;

std::unique_ptr<firebot::Extractor> surf_extractor() {
  return firebot::Registry<firebot::Extractor>::instance().create("surf");
}

void BM_SurfDetect(benchmark::State& state, BenchImage image) {
  cv::setNumThreads(1);
  const auto extractor = surf_extractor();
  const firebot::Frame& frame = bench_frame(image);
  std::vector<cv::KeyPoint> keypoints;
  for (auto _ : state) {
    keypoints = extractor->detect(frame);
    benchmark::DoNotOptimize(keypoints.data());
  }
  set_keypoint_counters(state, keypoints.size());
}

// Detection (with orientation) followed by the 64-d description of the same
// frame, along the detector's angles (reuseOrientation, as the SURF pipeline).
void BM_SurfDetectAndDescribe64(benchmark::State& state, BenchImage image) {
  cv::setNumThreads(1);
  const auto extractor = surf_extractor();
  const auto descriptor = firebot::Registry<firebot::Descriptor>::instance().create(
      "surf", {{"extended", false}, {"reuseOrientation", true}});
  const firebot::Frame& frame = bench_frame(image);
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
  for (auto _ : state) {
    firebot::FeatureSet set = firebot::detect_and_describe(*extractor, descriptor.get(), frame);
    keypoints = std::move(set.keypoints);
    descriptors = set.descriptors;
    benchmark::DoNotOptimize(descriptors.data);
  }
  set_keypoint_counters(state, keypoints.size());
}

// 128-d description only. The keypoints come from our extractor with their
// angles, which the descriptor reuses (reuseOrientation = true, as in the
// SURF pipeline); `recompute` = 1 sets reuseOrientation = false, so the
// orientation is computed again per keypoint (what OpenCV's SURF::compute
// does). `own_table` = 0: the descriptor is handed the integral image the
// detection built (detect_and_describe's scratch), as in a pipeline; 1: it
// builds its own (e.g. keypoints of another detector).
void BM_SurfDescribe128(benchmark::State& state, BenchImage image) {
  cv::setNumThreads(1);
  const bool recompute = state.range(0) != 0, own_table = state.range(1) != 0;
  const auto descriptor = firebot::Registry<firebot::Descriptor>::instance().create(
      "surf", {{"extended", true}, {"reuseOrientation", !recompute}});
  const firebot::Frame& frame = bench_frame(image);
  firebot::DetectionScratch scratch;
  const std::vector<cv::KeyPoint> detected = surf_extractor()->detect(frame, {}, scratch);
  if (own_table) scratch.reset();
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
  for (auto _ : state) {
    keypoints = detected;
    descriptors = descriptor->compute(frame, keypoints, nullptr, scratch);
    benchmark::DoNotOptimize(descriptors.data);
  }
  set_keypoint_counters(state, detected.size());
}

}  // namespace

BENCHMARK_CAPTURE(BM_SurfDetect, textured, BenchImage::Textured)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_SurfDetect, garage_hot, BenchImage::GarageHot)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_SurfDetectAndDescribe64, textured, BenchImage::Textured)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_SurfDetectAndDescribe64, garage_hot, BenchImage::GarageHot)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_SurfDescribe128, textured, BenchImage::Textured)
    ->ArgNames({"recompute", "own_table"})
    ->Args({0, 0})
    ->Args({1, 0})
    ->Args({0, 1})
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_SurfDescribe128, garage_hot, BenchImage::GarageHot)
    ->ArgNames({"recompute", "own_table"})
    ->Args({0, 0})
    ->Args({1, 0})
    ->Args({0, 1})
    ->Unit(benchmark::kMillisecond);
