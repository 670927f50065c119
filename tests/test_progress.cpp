#include <catch2/catch.hpp>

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
