#include <catch2/catch.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>

#include "core/progress.h"

using firebot::Progress;

TEST_CASE("progress text: done/total, rate and ETA") {
  CHECK(Progress::format(10, 40, 5.0) == "10/40  2.0/s  ETA 15s");
  CHECK(Progress::format(40, 40, 8.0) == "40/40  5.0/s");
  CHECK(Progress::format(0, 40, 0.0) == "0/40  0.0/s");
}

TEST_CASE("progress is silent when disabled") {
  Progress progress("test", 3, 0);
  CHECK_FALSE(progress.enabled());
  progress.advance(3);
  progress.finish();
}

namespace {
std::string read_all(std::FILE* file) {
  std::rewind(file);
  std::string text;
  for (int c = std::fgetc(file); c != EOF; c = std::fgetc(file)) text += static_cast<char>(c);
  return text;
}
}  // namespace

TEST_CASE("progress log lines (stderr not a terminal): one per interval, plain lines, a last one at the end") {
  std::FILE* file = std::tmpfile();
  REQUIRE(file != nullptr);
  {
    Progress progress("bench x", 3, 2, file, std::chrono::milliseconds(0));  // a line per step
    CHECK(progress.enabled());
    progress.advance();
    progress.advance();
    progress.advance();
  }
  const std::string text = read_all(file);
  CHECK(text.find('\r') == std::string::npos);  // no terminal redraws in a log
  CHECK(text.find("bench x  1/3") == 0);
  CHECK(text.find("bench x  2/3") != std::string::npos);
  CHECK(text.find("bench x  3/3") != std::string::npos);
  CHECK(std::count(text.begin(), text.end(), '\n') == 3);
  std::fclose(file);
}

TEST_CASE("progress log lines: work shorter than the interval writes nothing") {
  std::FILE* file = std::tmpfile();
  REQUIRE(file != nullptr);
  {
    Progress progress("quick", 5, 2, file, std::chrono::hours(1));
    for (int i = 0; i < 5; ++i) progress.advance();
    progress.finish();
  }
  CHECK(read_all(file).empty());
  std::fclose(file);
}
