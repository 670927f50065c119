// The CNN descriptor (features/plugins/descriptors/cnn.cpp, shipped cnn32_d128 and
// cnn32_d256) on the garage-hot frame (bench_frames.h), cv::setNumThreads(1):
// - BM_Cnn_Describe/<d>/<threads>: compute() of exactly 1200 SURF keypoints
//   (the load: ~1200 per image; the frame's SURF keypoints, repeated
//   if fewer), counter s_per_patch;
// - BM_Cnn_SurfCnnPair/<d>/<threads>/<keypoints>: the whole SURF-CNN stereo pair as the
//   benchmark times it: SURF on both images, CNN on both, cross-checked L2
//   brute force; counters pairs_per_s (= 1 / time) and keypoints.
// <threads> is the plugin's `threads` parameter (its own inference threads).
// Wall-clock time (UseRealTime) drives the iterations and the counters, since
// the CPU column counts the calling thread only; on a shared machine also
// quote the threads:1 CPU time, which the other users' load affects least.
// Quote the time / BM_Reference_OrbDetectAndCompute_GarageHot of the same run:
//   firebot_micro --benchmark_filter='Reference|Cnn'

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>

#include "bench/micro/bench_frames.h"
#include "features/features.h"
#include "core/registry.h"

namespace {

using firebot::microbench::bench_pair;
using firebot::microbench::BenchImage;

constexpr std::size_t kKeypoints = 1200;

std::unique_ptr<firebot::Descriptor> cnn(int descriptor_size, int threads) {
  return firebot::Registry<firebot::Descriptor>::instance().create(
      "cnn", {{"descriptorSize", descriptor_size}, {"threads", threads}});
}

void BM_Cnn_Describe(benchmark::State& state) {
  cv::setNumThreads(1);
  const firebot::Frame& frame = bench_pair(BenchImage::GarageHot).left;
  const auto found = firebot::Registry<firebot::Extractor>::instance().create("surf")->detect(frame);
  if (found.empty()) {
    state.SkipWithError("no SURF keypoints on the garage-hot frame");
    return;
  }
  std::vector<cv::KeyPoint> keypoints;
  while (keypoints.size() < kKeypoints) keypoints.push_back(found[keypoints.size() % found.size()]);
  const auto descriptor = cnn(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  cv::Mat descriptors;
  for (auto _ : state) {
    auto described = keypoints;
    descriptors = descriptor->compute(frame, described);
    benchmark::DoNotOptimize(descriptors.data);
  }
  state.counters["described"] = static_cast<double>(descriptors.rows);
  state.counters["s_per_patch"] = benchmark::Counter(
      static_cast<double>(kKeypoints), benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

// The frame's SURF keypoints, repeated half a pixel to the right until there
// are `count` (0: as detected): the load of ~1200 keypoints per image
// on a frame where SURF finds fewer.
std::vector<cv::KeyPoint> padded(std::vector<cv::KeyPoint> keypoints, std::size_t count) {
  const std::size_t found = keypoints.size();
  for (std::size_t k = 0; found > 0 && keypoints.size() < count; ++k) {
    cv::KeyPoint copy = keypoints[k % found];
    copy.pt.x += 0.5f * static_cast<float>(1 + k / found);
    keypoints.push_back(copy);
  }
  return keypoints;
}

void BM_Cnn_SurfCnnPair(benchmark::State& state) {
  cv::setNumThreads(1);
  const auto& pair = bench_pair(BenchImage::GarageHot);
  const auto surf = firebot::Registry<firebot::Extractor>::instance().create("surf");
  const auto descriptor = cnn(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  const auto matcher = firebot::Registry<firebot::Matcher>::instance().create("bruteforce");
  const auto count = static_cast<std::size_t>(state.range(2));
  std::size_t keypoints = 0, matches = 0;
  for (auto _ : state) {
    firebot::FeatureSet left{&pair.left, padded(surf->detect(pair.left), count), {}, firebot::DescriptorNorm::L2};
    firebot::FeatureSet right{&pair.right, padded(surf->detect(pair.right), count), {}, firebot::DescriptorNorm::L2};
    left.descriptors = descriptor->compute(pair.left, left.keypoints);
    right.descriptors = descriptor->compute(pair.right, right.keypoints);
    const auto found = matcher->match(left, right);
    benchmark::DoNotOptimize(found.data());
    keypoints = left.keypoints.size();
    matches = found.size();
  }
  state.counters["keypoints"] = static_cast<double>(keypoints);
  state.counters["matches"] = static_cast<double>(matches);
  state.counters["pairs_per_s"] = benchmark::Counter(1.0, benchmark::Counter::kIsIterationInvariantRate);
}

}  // namespace

BENCHMARK(BM_Cnn_Describe)->ArgNames({"d", "threads"})->Args({128, 1})->Args({128, 2})->Args({256, 1})->Args({256, 2})
    ->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Cnn_SurfCnnPair)->ArgNames({"d", "threads", "keypoints"})
    ->Args({128, 1, 0})->Args({128, 1, 1200})->Args({128, 2, 1200})->Args({256, 1, 1200})->Args({256, 2, 1200})
    ->UseRealTime()->Unit(benchmark::kMillisecond);
