// Float-descriptor brute-force matching, cross-checked, 1200 x 1200 unit
// rows of 64 (SURF) and 128 (SIFT, CNN) floats: OpenCV's cv::BFMatcher
// (NORM_L2) against the blocked matcher of features/l2_match.h (what
// the "bruteforce" matcher uses for float descriptors), in the same run.
// Quote as ratios to each other and to BM_Reference_OrbDetectAndCompute.

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>

#include "features/l2_match.h"

namespace {

cv::Mat unit_rows(int rows, int size, std::uint64_t seed) {
  cv::Mat m(rows, size, CV_32FC1);
  cv::RNG rng(seed);
  rng.fill(m, cv::RNG::NORMAL, 0.0, 1.0);
  for (int r = 0; r < rows; ++r) cv::normalize(m.row(r), m.row(r));
  return m;
}

void BM_L2Match1200_OpenCv(benchmark::State& state) {
  cv::setNumThreads(1);
  const int size = static_cast<int>(state.range(0));
  const cv::Mat query = unit_rows(1200, size, 1), train = unit_rows(1200, size, 2);
  std::vector<cv::DMatch> matches;
  for (auto _ : state) {
    cv::BFMatcher(cv::NORM_L2, true).match(query, train, matches);
    benchmark::DoNotOptimize(matches.data());
  }
  state.counters["matches"] = static_cast<double>(matches.size());
}

void BM_L2Match1200_Ours(benchmark::State& state) {
  const int size = static_cast<int>(state.range(0));
  const cv::Mat query = unit_rows(1200, size, 1), train = unit_rows(1200, size, 2);
  std::vector<cv::DMatch> matches;
  for (auto _ : state) {
    matches = firebot::l2::match_l2(query, train, true);
    benchmark::DoNotOptimize(matches.data());
  }
  state.counters["matches"] = static_cast<double>(matches.size());
}

}  // namespace

BENCHMARK(BM_L2Match1200_OpenCv)->ArgName("size")->Arg(64)->Arg(128)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_L2Match1200_Ours)->ArgName("size")->Arg(64)->Arg(128)->Unit(benchmark::kMillisecond);
