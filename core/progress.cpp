#include "core/progress.h"

#include <cmath>
#include <cstdio>
#include <unistd.h>

namespace firebot {

Progress::Progress(std::string label, std::size_t total, int enabled)
    : label_(std::move(label)),
      total_(total),
      enabled_(enabled < 0 ? ::isatty(STDERR_FILENO) == 1 : enabled == 1),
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
  if (!enabled_) return;
  const auto now = std::chrono::steady_clock::now();
  // Redraw at most 10 times a second: a terminal write per frame costs time.
  if (!force && now - last_draw_ < std::chrono::milliseconds(100)) return;
  last_draw_ = now;
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  std::fprintf(stderr, "\r%s  %s\033[K", label_.c_str(), format(done_, total_, elapsed).c_str());
  std::fflush(stderr);
  drawn_ = true;
}

void Progress::finish() {
  if (!enabled_ || !drawn_) return;
  draw(true);
  std::fputc('\n', stderr);
  drawn_ = false;
}

}  // namespace firebot
