// Simulator throughput: one stereo pair (left + right) at 640x512 of the
// garage-warm preset, rendered on all cores (the simulator's own threads) and
// on one thread. Compare with BM_Reference_OrbDetectAndCompute.

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>

#include "datasets/sim/simulator.h"

namespace {

void render_pairs(benchmark::State& state, int threads) {
  cv::setNumThreads(1);
  firebot::sim::SimOptions options =
      firebot::sim::resolve_options("garage-warm", firebot::Json{{"frames", 400}, {"threads", threads}});
  const firebot::sim::Simulator sim(options);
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

}  // namespace

BENCHMARK(BM_Simulator_RenderPair640_AllCores)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Simulator_RenderPair640_OneThread)->Unit(benchmark::kMillisecond);
