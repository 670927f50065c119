// Simulator throughput at 640x512 on the garage-warm preset:
// - one stereo pair rendered on all cores (the simulator's own threads) and
//   on one thread, against the per-pixel reference shading (double, no ray
//   packets) in the same run;
// - `firebot simulate`'s whole job, pairs rendered, PNG-encoded and written
//   to disk with the IMU, ground truth and scene files: the target
//   is >= 50 pairs/s on this 2-core machine;
// - the 16-bit PNG encoding of one image that the job pays per image: our
//   encoder (datasets/png_writer.h, what AslWriter uses) against
//   cv::imencode's defaults.
// Compare with BM_Reference_OrbDetectAndCompute.

#include <benchmark/benchmark.h>
#include <unistd.h>

#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "datasets/png_writer.h"
#include "datasets/sim/simulator.h"

namespace {

firebot::sim::SimOptions warm_options(int threads, double time_constant_ms = -1) {
  firebot::Json overrides{{"frames", 400}, {"threads", threads}};
  if (time_constant_ms >= 0) overrides["thermal_time_constant_ms"] = time_constant_ms;
  return firebot::sim::resolve_options("garage-warm", overrides);
}

void render_pairs(benchmark::State& state, int threads,
                  firebot::sim::Simulator::Shading shading = firebot::sim::Simulator::Shading::Packets,
                  double time_constant_ms = -1) {
  cv::setNumThreads(1);
  const firebot::sim::Simulator sim(warm_options(threads, time_constant_ms));
  int frame = 0;
  for (auto _ : state) {
    cv::Mat left = sim.render(0, frame, shading), right = sim.render(1, frame, shading);
    benchmark::DoNotOptimize(left.data);
    benchmark::DoNotOptimize(right.data);
    frame = (frame + 37) % sim.frame_count();  // different poses
  }
  state.SetItemsProcessed(state.iterations());  // pairs
}

void BM_Simulator_RenderPair640_AllCores(benchmark::State& state) { render_pairs(state, 0); }
void BM_Simulator_RenderPair640_OneThread(benchmark::State& state) { render_pairs(state, 1); }
// The same without the time constant's smear: its cost is the difference.
void BM_Simulator_RenderPair640_NoSmear_OneThread(benchmark::State& state) {
  render_pairs(state, 1, firebot::sim::Simulator::Shading::Packets, 0.0);
}
void BM_Simulator_RenderPair640_PerPixelReference_OneThread(benchmark::State& state) {
  render_pairs(state, 1, firebot::sim::Simulator::Shading::PerPixel);
}

// The whole job for 200 pairs (a fresh folder each time), set-up included.
void BM_Simulator_WriteSequence640(benchmark::State& state) {
  cv::setNumThreads(1);
  const auto root = std::filesystem::temp_directory_path() / ("firebot_bench_sim_" + std::to_string(::getpid()));
  constexpr int kPairs = 200;
  for (auto _ : state) {
    std::filesystem::remove_all(root);
    const firebot::sim::Simulator sim(
        firebot::sim::resolve_options("garage-warm", firebot::Json{{"frames", kPairs}, {"threads", 0}}));
    sim.write(root);
  }
  std::filesystem::remove_all(root);
  state.SetItemsProcessed(state.iterations() * kPairs);  // pairs
}

cv::Mat warm_image() {
  const firebot::sim::Simulator sim(warm_options(1));
  return sim.render(0, 200);
}

void BM_Simulator_EncodePng16_640_OpenCv(benchmark::State& state) {
  cv::setNumThreads(1);
  const cv::Mat image = warm_image();
  std::vector<uchar> png;
  for (auto _ : state) {
    cv::imencode(".png", image, png);
    benchmark::DoNotOptimize(png.data());
  }
  state.SetItemsProcessed(state.iterations());  // images
  state.counters["bytes"] = static_cast<double>(png.size());
}

void BM_Simulator_EncodePng16_640_Ours(benchmark::State& state) {
  const cv::Mat image = warm_image();
  std::vector<std::uint8_t> png;
  for (auto _ : state) {
    png = firebot::encode_png(image);
    benchmark::DoNotOptimize(png.data());
  }
  state.SetItemsProcessed(state.iterations());  // images
  state.counters["bytes"] = static_cast<double>(png.size());
}

}  // namespace

BENCHMARK(BM_Simulator_RenderPair640_AllCores)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Simulator_RenderPair640_OneThread)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Simulator_RenderPair640_NoSmear_OneThread)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Simulator_RenderPair640_PerPixelReference_OneThread)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Simulator_WriteSequence640)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);
BENCHMARK(BM_Simulator_EncodePng16_640_OpenCv)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Simulator_EncodePng16_640_Ours)->Unit(benchmark::kMillisecond);
