// The reference every speed target is quoted against: OpenCV's ORB with 1500
// features, detectAndCompute on one 640x512 image, single thread, on the
// textured image (BM_Reference_OrbDetectAndCompute, the historical
// reference) and on the garage-hot frame (bench_frames.h, without its mask:
// the reference call is the same plain OpenCV call on both images).
// Targets are ratios "time / reference time" in one run, same image.

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>

#include "bench/micro/bench_frames.h"

namespace {

void orb_detect_and_compute(benchmark::State& state, firebot::microbench::BenchImage which) {
  cv::setNumThreads(1);
  const cv::Mat& image = firebot::microbench::bench_frame(which).img8;
  const auto orb = cv::ORB::create(1500);
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
  for (auto _ : state) {
    orb->detectAndCompute(image, cv::noArray(), keypoints, descriptors);
    benchmark::DoNotOptimize(descriptors.data);
  }
  state.counters["keypoints"] = static_cast<double>(keypoints.size());
}

void BM_Reference_OrbDetectAndCompute(benchmark::State& state) {
  orb_detect_and_compute(state, firebot::microbench::BenchImage::Textured);
}
void BM_Reference_OrbDetectAndCompute_GarageHot(benchmark::State& state) {
  orb_detect_and_compute(state, firebot::microbench::BenchImage::GarageHot);
}

}  // namespace

BENCHMARK(BM_Reference_OrbDetectAndCompute)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Reference_OrbDetectAndCompute_GarageHot)->Unit(benchmark::kMillisecond);
