// The reference every speed target is quoted against: OpenCV's ORB with 1500
// features, detectAndCompute on one 640x512 textured image, single thread.
// Targets are ratios "time / BM_Reference_OrbDetectAndCompute" in one run.

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>

#include "tests/feature_fixtures.h"

static void BM_Reference_OrbDetectAndCompute(benchmark::State& state) {
  cv::setNumThreads(1);
  const cv::Mat image = firebot::testing::textured_image(cv::Size(640, 512), 1);
  const auto orb = cv::ORB::create(1500);
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
  for (auto _ : state) {
    orb->detectAndCompute(image, cv::noArray(), keypoints, descriptors);
    benchmark::DoNotOptimize(descriptors.data);
  }
  state.counters["keypoints"] = static_cast<double>(keypoints.size());
}
BENCHMARK(BM_Reference_OrbDetectAndCompute)->Unit(benchmark::kMillisecond);
