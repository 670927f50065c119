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

}  // namespace firebot::microbench
