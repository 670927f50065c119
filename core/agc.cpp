#include "core/agc.h"

#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "core/error.h"

namespace firebot {
namespace {

constexpr int kBins = 65536;

std::vector<std::uint64_t> histogram16(const cv::Mat& raw, const cv::Mat& mask, std::uint64_t& total) {
  std::vector<std::uint64_t> histogram(kBins, 0);
  total = 0;
  for (int r = 0; r < raw.rows; ++r) {
    const auto* row = raw.ptr<std::uint16_t>(r);
    const auto* mask_row = mask.empty() ? nullptr : mask.ptr<std::uint8_t>(r);
    for (int c = 0; c < raw.cols; ++c) {
      if (mask_row && mask_row[c] == 0) continue;
      ++histogram[row[c]];
      ++total;
    }
  }
  return histogram;
}

// Eq. 9 for every possible 16-bit value.
std::vector<std::uint8_t> linear_lut(int low, int high) {
  std::vector<std::uint8_t> lut(kBins);
  const auto range = static_cast<double>(high - low);
  for (int i = 0; i < kBins; ++i) {
    // 255 * (i - low) first, then the division: exact halves (127.5) stay exact.
    const double value = std::round(255.0 * static_cast<double>(i - low) / range);
    lut[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(std::clamp(value, 0.0, 255.0));
  }
  return lut;
}

AgcResult pass_through_8bit(const cv::Mat& raw) {
  AgcResult result;
  result.img8 = raw.clone();
  result.low = 0;
  result.high = 255;
  result.mean_brightness = raw.empty() ? 0.0 : cv::mean(raw)[0] / 255.0;
  result.gain = 1.0;
  return result;
}

}  // namespace

const ParamSchema& agc_schema() {
  static const ParamSchema schema = {
      {"lower_percent", 0.0, "p_l: lower cumulative-histogram percentage of the dynamic range [%]", 0.0, 100.0},
      {"upper_percent", 99.0, "p_u: upper cumulative-histogram percentage of the dynamic range [%]", 0.0, 100.0},
      {"max_intensity", 40000, "I_max: cap on the upper intensity I_pu; hotter pixels are masked", 1.0, 65535.0},
      {"target_brightness", 0.5, "b_d: desired mean brightness after the gain (eq. 11)", 1e-6, 1.0},
      {"brightness_correction", true, "apply the brightness gain of eqs. 10-11"},
  };
  return schema;
}

AgcParams agc_params_from_json(const Json& params) {
  const Json p = resolve_params(agc_schema(), params, "agc");
  AgcParams out;
  out.lower_percent = p["lower_percent"].get<double>();
  out.upper_percent = p["upper_percent"].get<double>();
  out.max_intensity = p["max_intensity"].get<int>();
  out.target_brightness = p["target_brightness"].get<double>();
  out.brightness_correction = p["brightness_correction"].get<bool>();
  if (out.lower_percent >= out.upper_percent)
    throw ConfigError("agc: lower_percent (" + std::to_string(out.lower_percent) + ") must be below upper_percent (" +
                      std::to_string(out.upper_percent) + ")");
  return out;
}

Json to_json(const AgcParams& params) {
  return {{"lower_percent", params.lower_percent},
          {"upper_percent", params.upper_percent},
          {"max_intensity", params.max_intensity},
          {"target_brightness", params.target_brightness},
          {"brightness_correction", params.brightness_correction}};
}

int histogram_percentile(const std::vector<std::uint64_t>& histogram, std::uint64_t total, double percent) {
  if (total == 0) throw Error("histogram_percentile: empty histogram");
  // ceil(p/100 * N) computed as ceil(p * N / 100) so that 99 % of 100 is exactly 99.
  const double wanted = std::ceil(percent * static_cast<double>(total) / 100.0 - 1e-9);
  const auto k = static_cast<std::uint64_t>(std::clamp(wanted, 1.0, static_cast<double>(total)));
  std::uint64_t cumulative = 0;
  for (std::size_t i = 0; i < histogram.size(); ++i) {
    cumulative += histogram[i];
    if (cumulative >= k) return static_cast<int>(i);
  }
  return static_cast<int>(histogram.size()) - 1;
}

AgcResult apply_agc(const cv::Mat& raw, const AgcParams& params, const cv::Mat& stats_mask) {
  if (raw.empty()) throw Error("apply_agc: empty image");
  if (raw.type() == CV_8UC1) return pass_through_8bit(raw);
  if (raw.type() != CV_16UC1) throw Error("apply_agc: expected a CV_16UC1 or CV_8UC1 image");
  if (!stats_mask.empty() && (stats_mask.size() != raw.size() || stats_mask.type() != CV_8UC1))
    throw Error("apply_agc: statistics mask must be CV_8UC1 and the size of the image");

  AgcResult result;
  std::uint64_t total = 0;
  auto histogram = histogram16(raw, stats_mask, total);
  if (total == 0) {  // every pixel masked: fall back to the whole image
    histogram = histogram16(raw, cv::Mat(), total);
    result.stats_from_full_image = true;
  }

  int low = histogram_percentile(histogram, total, params.lower_percent);
  int high = std::min(histogram_percentile(histogram, total, params.upper_percent), params.max_intensity);
  if (high <= low) {
    result.range_collapsed = true;
    if (low >= params.max_intensity) {
      low = params.max_intensity - 1;  // all hot: everything maps to 255
      high = params.max_intensity;
    } else {
      high = low + 1;  // flat: everything maps to 0
    }
  }
  result.low = low;
  result.high = high;

  const auto lut = linear_lut(low, high);
  // Eq. 10 from the histogram: the mean of I8/255 over the statistics pixels.
  double sum = 0.0;
  for (std::size_t i = 0; i < histogram.size(); ++i) sum += static_cast<double>(histogram[i]) * lut[i];
  result.mean_brightness = sum / (255.0 * static_cast<double>(total));

  // Eq. 11, folded into the same lookup table: out = saturate(round(g * I8)).
  std::array<std::uint8_t, 256> gain_lut{};
  result.gain = (params.brightness_correction && result.mean_brightness > 0.0)
                    ? params.target_brightness / result.mean_brightness
                    : 1.0;
  for (int v = 0; v < 256; ++v)
    gain_lut[static_cast<std::size_t>(v)] =
        static_cast<std::uint8_t>(std::clamp(std::round(result.gain * v), 0.0, 255.0));

  result.img8.create(raw.size(), CV_8UC1);
  for (int r = 0; r < raw.rows; ++r) {
    const auto* in = raw.ptr<std::uint16_t>(r);
    auto* out = result.img8.ptr<std::uint8_t>(r);
    for (int c = 0; c < raw.cols; ++c) out[c] = gain_lut[lut[in[c]]];
  }
  return result;
}

}  // namespace firebot
