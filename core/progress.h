#pragma once
// Progress of long work: "label  done/total  rate/s  ETA" redrawn in place on a
// terminal, silent when stderr is not a TTY (CI logs, pipes), so logs stay clean.

#include <chrono>
#include <cstddef>
#include <string>

namespace firebot {

class Progress {
 public:
  // enabled: -1 = auto (on when stderr is a TTY), 0 = off, 1 = on.
  Progress(std::string label, std::size_t total, int enabled = -1);
  ~Progress();  // ends the line if anything was drawn
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  void advance(std::size_t steps = 1);
  void finish();
  bool enabled() const { return enabled_; }
  // "12/40  3.1/s  ETA 9s" for the given state; exposed for tests.
  static std::string format(std::size_t done, std::size_t total, double elapsed_s);

 private:
  void draw(bool force);
  std::string label_;
  std::size_t total_;
  std::size_t done_ = 0;
  bool enabled_;
  bool drawn_ = false;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_draw_;
};

}  // namespace firebot
