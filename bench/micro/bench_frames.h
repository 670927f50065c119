#pragma once
// The images the micro-benchmarks run on, each built once per process:
// - "textured": the 640x512 textured test image (tests/feature_fixtures.h),
//   its right image the same shifted by 12 px with noise (like the reference
//   pair in ../shared/reference/opencv-contrib-4.6);
// - "garage_hot": a real stereo pair of the simulator's garage-hot preset
//   (the middle frame of the whole drive), preprocessed as the benchmark
//   protocol feeds the plugins (sec. 4.4.2, as bench/keypoint_survey.cpp):
//   AGC with the ThermalParams defaults, hot-region mask, rectification
//   (alpha 0.2) of image and mask, the rectified border masked out.

#include <benchmark/benchmark.h>
#include <cstddef>
#include <cstdint>
#include <string>

#include "core/frame.h"

namespace firebot::microbench {

struct BenchPair {
  std::string name;
  Frame left, right;
};

enum class BenchImage { Textured, GarageHot };

const BenchPair& bench_pair(BenchImage image);
inline const Frame& bench_frame(BenchImage image) { return bench_pair(image).left; }

// Counters of a benchmark over `keypoints` keypoints: the count and the time
// per 1000 keypoints (s_per_1000kp), shared by the extractor benchmarks.
inline void set_keypoint_counters(benchmark::State& state, std::size_t keypoints) {
  state.counters["keypoints"] = static_cast<double>(keypoints);
  state.counters["s_per_1000kp"] = benchmark::Counter(
      static_cast<double>(keypoints) / 1000.0, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

// `rows` uniformly random 64-byte binary descriptors (matchers, vocabularies).
inline cv::Mat random_binary_descriptors(int rows, std::uint64_t seed) {
  cv::Mat descriptors(rows, 64, CV_8UC1);
  cv::RNG rng(seed);
  rng.fill(descriptors, cv::RNG::UNIFORM, 0, 256);
  return descriptors;
}

}  // namespace firebot::microbench
