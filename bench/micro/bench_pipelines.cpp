// Whole stereo pairs of every thesis combination of configs/thesis.json
// (tables 10-12, with the thesis parameters of sec. 4.4.1, e.g. SURF's
// hessianThreshold = 5), as the benchmark protocol times them (sec. 4.4.2):
// detect left and right, describe both, match (brute force with cross-check;
// the gradient method's NCC tracker, which needs no descriptor). On the
// textured pair and the garage-hot pair (bench_frames.h). Registered at start
// from the config: BM_StereoPair/<combination>/<image>. Compare with
// BM_Reference_OrbDetectAndCompute(_GarageHot) of the same run.
// Counters: keypoints_left, keypoints_right (after description), matches.

#include <benchmark/benchmark.h>

#include <fstream>
#include <opencv2/core.hpp>

#include "bench/micro/bench_frames.h"
#include "features/features.h"
#include "core/params.h"
#include "core/registry.h"

namespace {

using firebot::Json;
using firebot::Registry;
using firebot::microbench::BenchImage;

// A pipeline object of configs/thesis.json: {"name", "extractor": {"type",
// "params"}, "descriptor": {...} (optional), "matcher": {...}}.
void run_pipeline(benchmark::State& state, const Json& pipeline, BenchImage image) {
  cv::setNumThreads(1);
  auto params = [](const Json& stage) { return stage.value("params", Json::object()); };
  const Json& e = pipeline.at("extractor");
  const Json& m = pipeline.at("matcher");
  const auto extractor = Registry<firebot::Extractor>::instance().create(e.at("type").get<std::string>(), params(e));
  const auto matcher = Registry<firebot::Matcher>::instance().create(m.at("type").get<std::string>(), params(m));
  std::unique_ptr<firebot::Descriptor> descriptor;
  if (pipeline.contains("descriptor")) {
    const Json& d = pipeline.at("descriptor");
    descriptor = Registry<firebot::Descriptor>::instance().create(d.at("type").get<std::string>(), params(d));
  }
  const auto& pair = firebot::microbench::bench_pair(image);
  const firebot::DescriptorNorm norm = descriptor ? descriptor->norm() : firebot::DescriptorNorm::L2;
  std::size_t matches = 0, left_count = 0, right_count = 0;
  for (auto _ : state) {
    firebot::FeatureSet left{&pair.left, extractor->detect(pair.left), {}, norm};
    firebot::FeatureSet right{&pair.right, extractor->detect(pair.right), {}, norm};
    if (descriptor) {
      left.descriptors = descriptor->compute(pair.left, left.keypoints);
      right.descriptors = descriptor->compute(pair.right, right.keypoints);
    }
    const auto found = matcher->match(left, right);
    matches = found.size();
    left_count = left.keypoints.size();
    right_count = right.keypoints.size();
    benchmark::DoNotOptimize(found.data());
  }
  state.counters["keypoints_left"] = static_cast<double>(left_count);
  state.counters["keypoints_right"] = static_cast<double>(right_count);
  state.counters["matches"] = static_cast<double>(matches);
}

// "Gradient-based (8-bit)" -> "Gradient-based_8-bit": names usable in --benchmark_filter.
std::string benchmark_name(const std::string& combination) {
  std::string out;
  for (const char c : combination) {
    if (c == '(' || c == ')') continue;
    out += c == ' ' ? '_' : c;
  }
  return out;
}

// Runs before main (benchmark_main): reads the config and registers one
// benchmark per combination and image; a broken config registers one that fails.
const bool kRegisteredPipelines = [] {
  const std::string file = FIREBOT_SOURCE_DIR "/configs/thesis.json";
  try {
    std::ifstream in(file);
    if (!in) throw std::runtime_error("cannot open");
    const Json config = Json::parse(in);
    for (const Json& pipeline : config.at("pipelines")) {
      const std::string name = "BM_StereoPair/" + benchmark_name(pipeline.at("name").get<std::string>());
      for (const auto& [suffix, image] : {std::pair{"/textured", BenchImage::Textured},
                                         std::pair{"/garage_hot", BenchImage::GarageHot}})
        benchmark::RegisterBenchmark((name + suffix).c_str(),
                                     [pipeline, image = image](benchmark::State& state) {
                                       run_pipeline(state, pipeline, image);
                                     })
            ->Unit(benchmark::kMillisecond);
    }
  } catch (const std::exception& error) {
    const std::string message = file + ": " + error.what();
    benchmark::RegisterBenchmark("BM_StereoPair/config_error",
                                 [message](benchmark::State& state) { state.SkipWithError(message.c_str()); });
  }
  return true;
}();

}  // namespace
