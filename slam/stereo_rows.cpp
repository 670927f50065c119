#include "slam/stereo_rows.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

namespace firebot::slam {

void StereoRowStats::Histogram::add(double value) {
  if (!std::isfinite(value)) return;
  const int bin = static_cast<int>(std::floor(value / kBinPx)) + kBins / 2;
  ++bins[static_cast<std::size_t>(std::clamp(bin, 0, kBins - 1))];
  ++total;
}

// The centre of the bin where the cumulative count passes q; of |value| when
// `absolute` (bins folded about 0).
double StereoRowStats::Histogram::quantile(double q, bool absolute) const {
  if (total == 0) return 0.0;
  const double wanted = q * static_cast<double>(total);
  double seen = 0.0;
  if (!absolute) {
    for (int b = 0; b < kBins; ++b) {
      seen += static_cast<double>(bins[static_cast<std::size_t>(b)]);
      if (seen >= wanted) return (b - kBins / 2 + 0.5) * kBinPx;
    }
    return (kBins / 2 - 0.5) * kBinPx;
  }
  for (int k = 0; k < kBins / 2; ++k) {  // |value| in [k, k + 1) bins
    seen += static_cast<double>(bins[static_cast<std::size_t>(kBins / 2 + k)] +
                                bins[static_cast<std::size_t>(kBins / 2 - 1 - k)]);
    if (seen >= wanted) return (k + 0.5) * kBinPx;
  }
  return (kBins / 2 - 0.5) * kBinPx;
}

void StereoRowStats::add(double left_y, double row_difference_px) {
  all_.add(row_difference_px);
  if (height_ <= 0) return;
  const int third = std::clamp(static_cast<int>(3.0 * left_y / height_), 0, 2);
  thirds_[static_cast<std::size_t>(third)].add(row_difference_px);
}

Json StereoRowStats::to_json() const {
  Json thirds = Json::array();
  for (int t = 0; t < 3; ++t)
    thirds.push_back({{"rows", {height_ * t / 3, height_ * (t + 1) / 3}},
                      {"matches", thirds_[static_cast<std::size_t>(t)].total},
                      {"median_px", third_median_px(t)}});
  return {{"matches", count()},
          {"median_px", median_px()},
          {"median_abs_px", median_abs_px()},
          {"p90_abs_px", quantile_abs_px(0.9)},
          {"thirds", thirds}};
}

double StereoRowStats::worst_third_offset_px() const {
  double worst = 0.0;
  for (int t = 0; t < 3; ++t)
    if (thirds_[static_cast<std::size_t>(t)].total > 0) worst = std::max(worst, std::abs(third_median_px(t)));
  return worst;
}

std::optional<std::string> StereoRowStats::warning(double limit_px) const {
  if (count() == 0 || !(worst_third_offset_px() > limit_px)) return std::nullopt;
  char text[400];
  std::snprintf(text, sizeof text,
                "the stereo matches' rows are offset by %+.2f / %+.2f / %+.2f px in the top / middle / bottom "
                "third of the image (median |difference| %.2f px over %zu matches), where the simulator's exact "
                "calibration leaves 0.05: the calibration does not fit these cameras, and depths will be biased. "
                "Recalibrate (firebot calib stereo).",
                third_median_px(0), third_median_px(1), third_median_px(2), median_abs_px(), count());
  return std::string(text);
}

}  // namespace firebot::slam
