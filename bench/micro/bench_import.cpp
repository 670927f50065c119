// `firebot import rosbag` throughput and memory on 640x512 16-bit stereo
// pairs (simulated garage-warm frames, so the PNG encoder sees real-looking
// content): the target is >= 100 pairs/s on this 2-core machine,
// with memory flat in the bag's length.
// - BM_Import_Ros1Bag/N: the whole import of an N-pair bag (with a 200 Hz
//   IMU topic), read, paired, PNG-encoded and written; peak_rss_MB is the
//   process's peak resident memory during the import alone (the peak is reset
//   before it): the same at N = 100 and 400 means memory does not grow with
//   the bag.
// - BM_Import_Reference_WritePng: the same images only PNG-encoded and
//   written, the floor any import pays; the ratio of the two is the cost of
//   reading the bag.

#include <benchmark/benchmark.h>
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>
#include <opencv2/core.hpp>

#include "datasets/import/import_sink.h"
#include "datasets/import/ros1_bag.h"
#include "datasets/png_writer.h"
#include "datasets/sim/simulator.h"

namespace {
namespace fs = std::filesystem;

constexpr int kDistinctFrames = 8;

const std::vector<cv::Mat>& frames() {
  static const std::vector<cv::Mat> images = [] {
    cv::setNumThreads(1);
    const firebot::sim::Simulator sim(firebot::sim::resolve_options("garage-warm", {{"frames", 200}, {"threads", 1}}));
    std::vector<cv::Mat> out;
    for (int i = 0; i < kDistinctFrames; ++i) out.push_back(sim.render(i % 2, 20 * i));
    return out;
  }();
  return images;
}

fs::path bag_of(int pairs) {
  const fs::path file = fs::temp_directory_path() / ("firebot-bench-import-" + std::to_string(pairs) + ".bag");
  if (fs::exists(file)) return file;
  firebot::Ros1BagWriter bag(file);
  const firebot::TimestampNs start = 1'600'000'000'000'000'000LL, period = 50'000'000;
  for (int i = 0; i < pairs; ++i) {
    const firebot::TimestampNs t = start + i * period;
    for (int k = 0; k < 10; ++k) {
      firebot::ImuSample s;
      s.t_ns = t + k * 5'000'000;
      s.accel = {0, 0, 9.81};
      bag.imu("/imu", s);
    }
    bag.image("/left", t, frames()[static_cast<std::size_t>(i % kDistinctFrames)], "mono16");
    bag.image("/right", t + 1'000'000, frames()[static_cast<std::size_t>((i + 1) % kDistinctFrames)], "mono16");
  }
  return file;
}

// Linux resets the peak resident set (VmHWM) when "5" is written to
// clear_refs, so the peak of the import alone can be read afterwards.
void reset_peak_rss() { std::ofstream("/proc/self/clear_refs") << "5"; }

double peak_rss_mb() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;  // kB
  return 0.0;
}

void BM_Import_Ros1Bag(benchmark::State& state) {
  const int pairs = static_cast<int>(state.range(0));
  const fs::path bag = bag_of(pairs);
  const fs::path out = fs::temp_directory_path() / "firebot-bench-import-out";
  firebot::BagTopics topics;
  topics.left = "/left";
  topics.right = "/right";
  topics.imu = "/imu";
  double peak = 0.0;
  for (auto _ : state) {
    state.PauseTiming();
    fs::remove_all(out);
    reset_peak_rss();
    state.ResumeTiming();
    firebot::ImportOptions options;
    options.out = out;
    firebot::ImportSink sink(options);
    firebot::import_ros1_bags({bag}, topics, sink, 0);
    const firebot::ImportSummary summary = sink.finish();
    if (summary.pairs != static_cast<std::size_t>(pairs)) state.SkipWithError("not every pair imported");
    peak = std::max(peak, peak_rss_mb());
  }
  state.counters["pairs_per_s"] = benchmark::Counter(static_cast<double>(pairs) * static_cast<double>(state.iterations()),
                                                     benchmark::Counter::kIsRate);
  state.counters["peak_rss_MB"] = peak;
  fs::remove_all(out);
}
BENCHMARK(BM_Import_Ros1Bag)->Arg(100)->Arg(400)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(2);

void BM_Import_Reference_WritePng(benchmark::State& state) {
  const int pairs = 100;
  const fs::path out = fs::temp_directory_path() / "firebot-bench-import-png";
  fs::create_directories(out);
  for (auto _ : state) {
    for (int i = 0; i < 2 * pairs; ++i)
      firebot::write_png(out / (std::to_string(i) + ".png"), frames()[static_cast<std::size_t>(i % kDistinctFrames)]);
  }
  state.counters["pairs_per_s"] = benchmark::Counter(static_cast<double>(pairs) * static_cast<double>(state.iterations()),
                                                     benchmark::Counter::kIsRate);
  fs::remove_all(out);
}
BENCHMARK(BM_Import_Reference_WritePng)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(2);

}  // namespace
