// Place recognition (places/): the vocabulary transform of one keyframe's
// 1500 descriptors, a database query with 5000 keyframes in it, and loading
// a vocabulary file. Issue 15's targets: transform < 2 ms, query < 5 ms;
// quote each as a ratio to BM_Reference_OrbDetectAndCompute of the same run:
//   firebot_micro --benchmark_filter='Reference_OrbDetectAndCompute$|Vocabulary|BowDatabase'
//
// The vocabulary (k = 10, L = 6) is trained once on 200,000 random 64-byte
// descriptors (BRIEF-64's shape): random rows fill the tree evenly, so a
// descent costs what it costs on real data (L levels x k distances), while
// a word's share of a real image's features differs. Set
// FIREBOT_VOCABULARY=FILE to time a trained vocabulary of the same shape
// instead (`firebot vocab train`).

#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>
#include <opencv2/core.hpp>

#include "bench/micro/bench_frames.h"
#include "places/bow_database.h"
#include "places/vocabulary.h"

namespace {

using firebot::microbench::random_binary_descriptors;
using firebot::places::BowDatabase;
using firebot::places::BowVector;
using firebot::places::Vocabulary;

const Vocabulary& vocabulary() {
  static const Vocabulary v = [] {
    if (const char* file = std::getenv("FIREBOT_VOCABULARY")) return Vocabulary::load(file);
    firebot::places::VocabularyInfo info;
    info.descriptor_type = "brief";
    info.descriptor_cols = 64;
    info.descriptor_cv_type = CV_8U;
    info.norm = firebot::DescriptorNorm::Hamming;
    info.pipeline_name = "random";
    std::vector<cv::Mat> images;
    for (int i = 0; i < 200; ++i) images.push_back(random_binary_descriptors(1000, 100 + static_cast<std::uint64_t>(i)));
    return Vocabulary::train(images, info, {});
  }();
  return v;
}

void BM_Vocabulary_Transform1500(benchmark::State& state) {
  cv::setNumThreads(1);
  const Vocabulary& v = vocabulary();
  const cv::Mat descriptors = random_binary_descriptors(1500, 7);
  firebot::places::FeatureVector direct;
  for (auto _ : state) {
    BowVector bow = v.transform(descriptors, direct, 2);
    benchmark::DoNotOptimize(bow.data());
  }
  state.counters["words"] = static_cast<double>(v.words());
}
BENCHMARK(BM_Vocabulary_Transform1500)->Unit(benchmark::kMillisecond);

void BM_BowDatabase_Query5000Keyframes(benchmark::State& state) {
  cv::setNumThreads(1);
  const Vocabulary& v = vocabulary();
  static const std::vector<BowVector> keyframes = [&] {
    std::vector<BowVector> out;
    // 1000 distinct keyframes, each entered 5 times: the postings are as
    // long as with 5000 keyframes, the set-up 5x shorter.
    for (int i = 0; i < 1000; ++i) out.push_back(v.transform(random_binary_descriptors(1500, 5000 + static_cast<std::uint64_t>(i))));
    return out;
  }();
  BowDatabase db(v);
  for (int copy = 0; copy < 5; ++copy)
    for (const BowVector& bow : keyframes) db.add(bow);
  const BowVector query = keyframes[17];
  for (auto _ : state) {
    auto results = db.query(query, 10);
    benchmark::DoNotOptimize(results.data());
  }
  state.counters["entries"] = static_cast<double>(db.size());
}
BENCHMARK(BM_BowDatabase_Query5000Keyframes)->Unit(benchmark::kMillisecond);

void BM_Vocabulary_Load(benchmark::State& state) {
  const Vocabulary& v = vocabulary();
  const auto file = std::filesystem::temp_directory_path() / "firebot-bench-vocabulary.fbvoc";
  v.save(file);
  for (auto _ : state) {
    Vocabulary loaded = Vocabulary::load(file);
    benchmark::DoNotOptimize(loaded.words());
  }
  state.counters["words"] = static_cast<double>(v.words());
  state.counters["MB"] = static_cast<double>(std::filesystem::file_size(file)) / 1e6;
  std::filesystem::remove(file);
}
BENCHMARK(BM_Vocabulary_Load)->Unit(benchmark::kMillisecond);

}  // namespace
