// Simulator throughput: one stereo pair (left + right) at 640x512 of the
// garage-warm preset, rendered on all cores (the simulator's own threads) and
// on one thread, and the 16-bit PNG encoding of one image that `firebot
// simulate` pays per image on top (cv::imwrite's defaults, as AslWriter).
// Compare with BM_Reference_OrbDetectAndCompute.

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "datasets/sim/simulator.h"

namespace {

firebot::sim::SimOptions warm_options(int threads) {
  return firebot::sim::resolve_options("garage-warm", firebot::Json{{"frames", 400}, {"threads", threads}});
}

void render_pairs(benchmark::State& state, int threads) {
  cv::setNumThreads(1);
  const firebot::sim::Simulator sim(warm_options(threads));
  int frame = 0;
  for (auto _ : state) {
    cv::Mat left = sim.render(0, frame), right = sim.render(1, frame);
    benchmark::DoNotOptimize(left.data);
    benchmark::DoNotOptimize(right.data);
    frame = (frame + 37) % sim.frame_count();  // different poses
  }
  state.SetItemsProcessed(state.iterations());  // pairs
}

void BM_Simulator_RenderPair640_AllCores(benchmark::State& state) { render_pairs(state, 0); }
void BM_Simulator_RenderPair640_OneThread(benchmark::State& state) { render_pairs(state, 1); }

void BM_Simulator_EncodePng16_640(benchmark::State& state) {
  cv::setNumThreads(1);
  const firebot::sim::Simulator sim(warm_options(1));
  const cv::Mat image = sim.render(0, 200);
  std::vector<uchar> png;
  for (auto _ : state) {
    cv::imencode(".png", image, png);
    benchmark::DoNotOptimize(png.data());
  }
  state.SetItemsProcessed(state.iterations());  // images
}

}  // namespace

BENCHMARK(BM_Simulator_RenderPair640_AllCores)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Simulator_RenderPair640_OneThread)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Simulator_EncodePng16_640)->Unit(benchmark::kMillisecond);
