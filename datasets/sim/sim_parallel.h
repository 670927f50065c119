#pragma once
// The simulator's only threading primitive: bands of rows, texture-map rows
// and cameras are independent, so each index simply goes to whichever
// thread is free next (a PNG writer thread may take a core now and then,
// and bands differ in cost).

#include <functional>

namespace firebot::sim {

// Runs body(i) once for every i in [0, n) on `threads` threads (0 =
// hardware). Exceptions are rethrown on the caller.
void parallel_for(int n, int threads, const std::function<void(int index)>& body);

}  // namespace firebot::sim
