#include "datasets/sim/sim_parallel.h"

#include <algorithm>
#include <exception>
#include <thread>
#include <vector>

namespace firebot::sim {

void parallel_for(int n, int threads, const std::function<void(int, int)>& body) {
  int count = threads > 0 ? threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  count = std::max(1, std::min(count, n));
  if (count == 1) {
    body(0, 1);
    return;
  }
  std::vector<std::thread> pool;
  std::vector<std::exception_ptr> errors(static_cast<std::size_t>(count));
  for (int k = 0; k < count; ++k)
    pool.emplace_back([&, k] {
      try {
        body(k, count);
      } catch (...) {
        errors[static_cast<std::size_t>(k)] = std::current_exception();
      }
    });
  for (auto& t : pool) t.join();
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
}

}  // namespace firebot::sim
