#pragma once
// Progress of long work: "label  done/total  rate/s  ETA".
// - On a terminal it is redrawn in place, at most 10 times a second.
// - When stderr is not a terminal (CI logs, pipes, nohup) it is written as a
//   plain line every 30 s, and once more at the end if a line was written.
//   Work shorter than that prints nothing, so logs stay clean and users of
//   long runs (a benchmark of many minutes) still see that it moves.

#include <chrono>
#include <cstddef>
#include <cstdio>
#include <string>

namespace firebot {

// Seconds of steady-clock time since `start` (the timings the runs report).
inline double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

class Progress {
 public:
  // enabled: -1 = auto (redraw on a terminal, log lines otherwise), 0 = off,
  // 1 = redraw, 2 = log lines. `out` and `log_interval` are for tests.
  Progress(std::string label, std::size_t total, int enabled = -1, std::FILE* out = stderr,
           std::chrono::milliseconds log_interval = std::chrono::seconds(30));
  ~Progress();  // ends the line (or writes the last log line) if anything was written
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  void advance(std::size_t steps = 1);
  void finish();
  bool enabled() const { return mode_ != Mode::Off; }
  // "12/40  3.1/s  ETA 9s" for the given state; exposed for tests.
  static std::string format(std::size_t done, std::size_t total, double elapsed_s);

 private:
  enum class Mode { Off, Redraw, Log };
  void draw(bool force);
  std::string label_;
  std::size_t total_;
  std::size_t done_ = 0;
  Mode mode_;
  std::FILE* out_;
  std::chrono::milliseconds log_interval_;
  bool drawn_ = false;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_draw_;
};

}  // namespace firebot
