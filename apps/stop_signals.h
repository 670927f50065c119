#pragma once
// SIGINT / SIGTERM for the long-running commands (`bench`, `slam`): while a
// StopSignals lives, either signal only sets stop_signal(); the command's
// loop sees it, writes what it has (its run file with "completed": false)
// and the command exits with 128 + the signal (usage.h).

#include <atomic>
#include <csignal>

namespace firebot::cli {

// The signal that asked to stop, 0 while none has.
const std::atomic<int>& stop_signal();

// Installs the handlers (and clears stop_signal()); restores the previous
// handlers when it goes.
class StopSignals {
 public:
  StopSignals();
  ~StopSignals();
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;

 private:
  struct sigaction old_int_ {}, old_term_ {};
};

}  // namespace firebot::cli
