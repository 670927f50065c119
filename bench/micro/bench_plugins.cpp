// Every feature plugin alone with its registered defaults (the thesis
// settings of sec. 4.4.1), single thread, on the textured image and the
// garage-hot frame (bench_frames.h; the frame's mask honoured):
// - BM_Extract/<extractor>/<image>: detect() on one image;
// - BM_Describe/<descriptor>_on_<extractor>/<image>: compute() of the
//   extractor's keypoints (detected once, outside the timing; the copy of
//   the keypoint vector per iteration is included, it is small). Each
//   descriptor describes the keypoints of the thesis combination it is
//   benchmarked with most (SURF keypoints for BRIEF, FREAK and BRISK). The
//   "surf" descriptor finds the integral image its detection kept
//   (surf_core.h), as in a pipeline; it recomputes the orientation (its
//   default, reuseOrientation = false).
// Counters: keypoints (the extractor's output or the descriptor's input),
// described (rows out), s_per_1000kp (time per 1000 of those keypoints).
// Report time / BM_Reference_OrbDetectAndCompute(_GarageHot) of the same run.

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>

#include "bench/micro/bench_frames.h"
#include "features/features.h"
#include "core/registry.h"

namespace {

using firebot::microbench::bench_frame;
using firebot::microbench::BenchImage;
using firebot::microbench::set_keypoint_counters;

void extract(benchmark::State& state, const char* name, BenchImage image) {
  cv::setNumThreads(1);
  const auto extractor = firebot::Registry<firebot::Extractor>::instance().create(name);
  const firebot::Frame& frame = bench_frame(image);
  std::vector<cv::KeyPoint> keypoints;
  for (auto _ : state) {
    keypoints = extractor->detect(frame);
    benchmark::DoNotOptimize(keypoints.data());
  }
  set_keypoint_counters(state, keypoints.size());
}

void describe(benchmark::State& state, const char* descriptor_name, const char* extractor_name, BenchImage image) {
  cv::setNumThreads(1);
  const firebot::Frame& frame = bench_frame(image);
  const auto keypoints = firebot::Registry<firebot::Extractor>::instance().create(extractor_name)->detect(frame);
  const auto descriptor = firebot::Registry<firebot::Descriptor>::instance().create(descriptor_name);
  cv::Mat descriptors;
  for (auto _ : state) {
    auto described = keypoints;
    descriptors = descriptor->compute(frame, described);
    benchmark::DoNotOptimize(descriptors.data);
  }
  set_keypoint_counters(state, keypoints.size());
  state.counters["described"] = static_cast<double>(descriptors.rows);
}

const bool kRegisteredPlugins = [] {
  const std::pair<const char*, BenchImage> images[] = {{"textured", BenchImage::Textured},
                                                       {"garage_hot", BenchImage::GarageHot}};
  for (const char* name :
       {"sift", "surf", "orb", "fast", "gftt", "brisk", "harris_laplace", "gradient8", "gradient16"})
    for (const auto& [image_name, image] : images)
      benchmark::RegisterBenchmark((std::string("BM_Extract/") + name + "/" + image_name).c_str(), extract, name,
                                   image)
          ->Unit(benchmark::kMillisecond);
  const std::pair<const char*, const char*> descriptors[] = {{"sift", "sift"},  {"surf", "surf"}, {"orb", "orb"},
                                                             {"brief", "surf"}, {"freak", "surf"}, {"brisk", "surf"}};
  for (const auto& [descriptor, extractor] : descriptors)
    for (const auto& [image_name, image] : images)
      benchmark::RegisterBenchmark(
          (std::string("BM_Describe/") + descriptor + "_on_" + extractor + "/" + image_name).c_str(), describe,
          descriptor, extractor, image)
          ->Unit(benchmark::kMillisecond);
  return true;
}();

}  // namespace
