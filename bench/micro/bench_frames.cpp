// Built once per process (static caches), outside every timed loop.

#include "bench/micro/bench_frames.h"

#include <opencv2/core.hpp>

#include "core/calibration.h"
#include "core/thermal.h"
#include "features/frame_preparation.h"
#include "datasets/sim/simulator.h"
#include "tests/feature_fixtures.h"

namespace firebot::microbench {
namespace {

BenchPair make_textured_pair() {
  const cv::Mat left = testing::textured_image(cv::Size(640, 512), 1);
  const cv::Mat shifted = testing::warp(left, testing::translation(-12.0, 0.0));
  return {"textured", testing::make_frame(left), testing::make_frame(testing::add_gaussian_noise(shifted, 3.0))};
}

BenchPair make_garage_hot_pair() {
  const sim::Simulator simulator(sim::resolve_options("garage-hot", Json::object()));
  const int index = simulator.frame_count() / 2;  // mid-sequence: fire and smoke in view, not the start pose
  const Rectification rect = build_rectification(simulator.calibration(), 0.2);
  FramePreparation preparation(ThermalParams{}, rect);  // defaults (sec. 5.1), as the protocol sees it
  Frame frames[2];
  for (int camera = 0; camera < 2; ++camera) {
    Frame& frame = frames[camera];
    frame.t_ns = simulator.frame_stamp_ns(index);
    frame.raw16 = simulator.render(camera, index);
    frame.source_bit_depth = 16;
    preparation.prepare(frame, camera == 0 ? Side::Left : Side::Right);
  }
  return {"garage_hot", frames[0], frames[1]};
}

}  // namespace

const BenchPair& bench_pair(BenchImage image) {
  static const BenchPair textured = make_textured_pair();
  if (image == BenchImage::Textured) return textured;
  static const BenchPair garage_hot = make_garage_hot_pair();
  return garage_hot;
}

}  // namespace firebot::microbench
