#pragma once
// Linear automatic gain control (thesis sec. 4.1.2, eqs. 9-11; tuning sec. 5.1).
//
//   1. Dynamic range from the cumulative histogram (65536 bins) of the raw
//      16-bit image: I_pl, I_pu are the intensities at the cumulative
//      percentages p_l and p_u. I_p is the smallest intensity i whose
//      cumulative count C(i) reaches k = max(1, ceil(p/100 * N)): p = 0 gives
//      the minimum, p = 100 the maximum.
//   2. I_pu is capped at I_max (hot smoke and flames would darken the scene).
//   3. Eq. 9:  I8 = round(255 * (I16 - I_pl) / (I_pu - I_pl)), clipped to [0, 255].
//   4. Eq. 10: mean brightness b = mean(I8 / 255) (the V channel of HSV is the
//      gray value itself for a gray image).
//   5. Eq. 11: gain g = b_d / b;  output = saturate(round(g * I8)).
//
// Defined results for the degenerate inputs (no division by zero, no NaN):
//   - flat image (I_pl == I_pu < I_max): range collapses; output all 0, gain 1.
//   - all-hot image (every pixel > I_max): I_pl > I_pu after the cap; the range
//     becomes (I_max - 1, I_max], so output is all 255 before the gain, and the
//     gain then brings it to round(255 * b_d).
//   - a zero mean brightness (e.g. the flat case): gain 1.
//   - empty statistics mask (all pixels masked): the statistics fall back to
//     the whole image, flagged in the result.
//   - 8-bit input: passed through unchanged (range [0, 255], gain 1); the AGC
//     exists to bring 16-bit data to 8 bits.

#include <opencv2/core.hpp>

#include "core/params.h"

namespace firebot {

// The AGC's parameters with their defaults and ranges (the one place the
// defaults are written; AgcParams and configs/thermal.json follow it, tested).
const ParamSchema& agc_schema();

struct AgcParams {
  // p_l [%], sec. 5.1 (0)
  double lower_percent = schema_default(agc_schema(), "lower_percent").get<double>();
  // p_u [%], sec. 5.1 (99)
  double upper_percent = schema_default(agc_schema(), "upper_percent").get<double>();
  // I_max, sec. 5.1 (40000; fig. 5.1: the local minimum near 40000)
  int max_intensity = schema_default(agc_schema(), "max_intensity").get<int>();
  // b_d in (0, 1]. The thesis does not state its value; 0.5 puts the mean at
  // mid-gray, which leaves head-room both ways.
  double target_brightness = schema_default(agc_schema(), "target_brightness").get<double>();
  // apply eqs. 10-11
  bool brightness_correction = schema_default(agc_schema(), "brightness_correction").get<bool>();
};

AgcParams agc_params_from_json(const Json& params);  // validated (ConfigError)
Json to_json(const AgcParams& params);

struct AgcResult {
  cv::Mat img8;                  // CV_8UC1
  int low = 0;                   // I_pl
  int high = 0;                  // I_pu after the I_max cap (and collapse handling)
  double mean_brightness = 0.0;  // b, eq. 10, before the gain
  double gain = 1.0;             // g, eq. 11
  bool range_collapsed = false;  // flat or all-hot input
  bool stats_from_full_image = false;  // statistics mask was empty
};

// `raw` is CV_16UC1 (or CV_8UC1: pass-through). `stats_mask` (optional,
// CV_8UC1, non-zero = use) restricts the pixels the histogram and the mean are
// taken over; the default (empty) is the whole image, exactly as the thesis.
AgcResult apply_agc(const cv::Mat& raw, const AgcParams& params, const cv::Mat& stats_mask = {});

// The intensity at cumulative percentage `percent` of a 65536-bin histogram
// holding `total` pixels (step 1 above). Exposed for tests.
int histogram_percentile(const std::vector<std::uint64_t>& histogram, std::uint64_t total, double percent);

}  // namespace firebot
