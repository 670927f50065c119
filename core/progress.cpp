#include "core/progress.h"

#include <cmath>
#include <cstdio>
#include <unistd.h>

namespace firebot {

namespace {
int auto_mode() { return ::isatty(STDERR_FILENO) == 1 ? 1 : 2; }
}  // namespace

Progress::Progress(std::string label, std::size_t total, int enabled, std::FILE* out,
                   std::chrono::milliseconds log_interval)
    : label_(std::move(label)),
      total_(total),
      mode_([&] {
        switch (enabled < 0 ? auto_mode() : enabled) {
          case 1:
            return Mode::Redraw;
          case 2:
            return Mode::Log;
          default:
            return Mode::Off;
        }
      }()),
      out_(out),
      log_interval_(log_interval),
      start_(std::chrono::steady_clock::now()),
      last_draw_(start_) {}

Progress::~Progress() { finish(); }

std::string Progress::format(std::size_t done, std::size_t total, double elapsed_s) {
  const double rate = elapsed_s > 0.0 ? static_cast<double>(done) / elapsed_s : 0.0;
  char text[128];
  if (rate > 0.0 && done < total) {
    const double eta = static_cast<double>(total - done) / rate;
    std::snprintf(text, sizeof text, "%zu/%zu  %.1f/s  ETA %.0fs", done, total, rate, std::ceil(eta));
  } else {
    std::snprintf(text, sizeof text, "%zu/%zu  %.1f/s", done, total, rate);
  }
  return text;
}

void Progress::advance(std::size_t steps) {
  done_ += steps;
  draw(done_ >= total_);
}

void Progress::draw(bool force) {
  if (mode_ == Mode::Off) return;
  const auto now = std::chrono::steady_clock::now();
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  if (mode_ == Mode::Log) {
    // A line per interval; at the end only if the log already has one.
    if (force ? !drawn_ : now - last_draw_ < log_interval_) return;
    last_draw_ = now;
    std::fprintf(out_, "%s  %s\n", label_.c_str(), format(done_, total_, elapsed).c_str());
    std::fflush(out_);
    drawn_ = !force;
    return;
  }
  // Redraw at most 10 times a second: a terminal write per frame costs time.
  if (!force && now - last_draw_ < std::chrono::milliseconds(100)) return;
  last_draw_ = now;
  std::fprintf(out_, "\r%s  %s\033[K", label_.c_str(), format(done_, total_, elapsed).c_str());
  std::fflush(out_);
  drawn_ = true;
}

void Progress::finish() {
  if (mode_ == Mode::Off || !drawn_) return;
  draw(true);
  if (mode_ == Mode::Redraw) std::fputc('\n', out_);
  drawn_ = false;
}

}  // namespace firebot
