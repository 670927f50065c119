#pragma once
// The simulator's only threading primitive: bands of rows, texture maps and
// cameras are independent, so a static interleaved split is all it needs.

#include <functional>

namespace firebot::sim {

// Runs a function over [0, n) on `threads` threads (0 = hardware), each
// taking every threads-th index. Exceptions are rethrown on the caller.
void parallel_for(int n, int threads, const std::function<void(int begin, int step)>& body);

}  // namespace firebot::sim
