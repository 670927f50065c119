#include "slam/scale_levels.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace firebot::slam {

ScaleLevels::ScaleLevels(double reference_size, double factor)
    : reference_size_(reference_size), factor_(factor), log_factor_(std::log(factor)) {
  if (!(reference_size > 0.0) || !std::isfinite(reference_size))
    throw ConfigError("scale levels: the reference size must be a positive number of pixels");
  if (!(factor > 1.0) || !std::isfinite(factor)) throw ConfigError("scale levels: the level factor must be > 1");
}

int ScaleLevels::level(double size) const {
  if (!(size > reference_size_)) return 0;  // also NaN
  const double l = std::round(std::log(size / reference_size_) / log_factor_);
  return static_cast<int>(std::min(l, 64.0));
}

double ScaleLevels::scale(int level) const { return std::pow(factor_, level); }

double ScaleLevels::information(int level) const { return 1.0 / std::pow(factor_, 2.0 * level); }

ScaleLevels ScaleLevels::from_sizes(const std::vector<float>& sizes, double extractor_factor) {
  float smallest = 0.f;
  for (float s : sizes)
    if (s > 0.f && std::isfinite(s) && (smallest == 0.f || s < smallest)) smallest = s;
  const double factor = extractor_factor > 1.0 ? extractor_factor : std::sqrt(2.0);
  return ScaleLevels(smallest > 0.f ? smallest : 1.0, factor);
}

}  // namespace firebot::slam
