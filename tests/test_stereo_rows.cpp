// slam/stereo_rows.h: the row differences of stereo matches, on hand-computed cases.

#include <catch2/catch.hpp>

#include <cmath>
#include <limits>

#include "slam/stereo_rows.h"

using firebot::slam::StereoRowStats;

TEST_CASE("stereo row statistics: medians per third from 0.02 px bins, hand-computed") {
  StereoRowStats rows(300);  // thirds: rows 0-99, 100-199, 200-299
  for (int k = 0; k < 3; ++k) {
    rows.add(10.0, 1.0);    // top: 1.0 px lower in the right image
    rows.add(150.0, 0.0);   // middle: on the row
    rows.add(250.0, -0.5);  // bottom: 0.5 px higher
  }
  rows.add(120.0, std::numeric_limits<double>::quiet_NaN());  // not counted
  CHECK(rows.count() == 9);
  // A value v falls in the bin [0.02 k, 0.02 (k + 1)) and reads as its centre.
  CHECK(rows.third_median_px(0) == Approx(1.01));
  CHECK(rows.third_median_px(1) == Approx(0.01));
  CHECK(rows.third_median_px(2) == Approx(-0.49));
  // Sorted: -0.5 x3, 0 x3, 1 x3: the 5th is 0; |.|: 0 x3, 0.5 x3, 1 x3: the
  // 5th is the |-0.5|, whose bin [-0.50, -0.48) folds to [0.48, 0.50): 0.49.
  CHECK(rows.median_px() == Approx(0.01));
  CHECK(rows.median_abs_px() == Approx(0.49));
  CHECK(rows.quantile_abs_px(0.9) == Approx(1.01));
  CHECK(rows.worst_third_offset_px() == Approx(1.01));
  REQUIRE(rows.warning(0.5).has_value());
  CHECK_THAT(*rows.warning(0.5), Catch::Contains("+1.01") && Catch::Contains("-0.49") && Catch::Contains("9 matches"));
  CHECK_FALSE(rows.warning(1.5).has_value());
  const auto j = rows.to_json();
  CHECK(j["matches"] == 9);
  CHECK(j["thirds"][0]["rows"][1] == 100);
  CHECK(j["thirds"][2]["matches"] == 3);
}

TEST_CASE("stereo row statistics: nothing yet, and differences beyond the histogram") {
  StereoRowStats empty(512);
  CHECK(empty.count() == 0);
  CHECK(empty.median_abs_px() == 0.0);
  CHECK_FALSE(empty.warning().has_value());
  StereoRowStats far(512);
  far.add(5.0, 20.0);  // clamped into the last bin: +7.99
  far.add(5.0, -20.0);
  far.add(5.0, -20.0);
  CHECK(far.third_median_px(0) == Approx(-7.99));
  CHECK(far.median_abs_px() == Approx(7.99));
}
