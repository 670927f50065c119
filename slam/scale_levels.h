#pragma once
// Scale levels of keypoints for matching: every extractor reports the size
// [px] of the region it measured (features/features.h), and a SLAM match is
// only accepted on the same or a directly neighbouring level (thesis sec. 4.5:
// "same octave or directly neighbouring octave"). Levels come from the size,
// not from KeyPoint::octave, so that every extractor (pyramid or scale space,
// or single-scale) gives comparable levels:
//
//   level = round(log(size / reference_size) / log(factor)), clamped to >= 0
//
// The uncertainty of a keypoint's position grows with its level: sigma =
// factor^level pixels, used to weight reprojection errors.

#include <vector>

namespace firebot::slam {

class ScaleLevels {
 public:
  // factor > 1 (single-scale extractors: any, they have one size); reference
  // size > 0: the size of level 0.
  ScaleLevels(double reference_size = 1.0, double factor = 1.2);

  int level(double size) const;
  // factor^level: the size ratio of a level to level 0.
  double scale(int level) const;
  // 1 / factor^(2 level): the weight of a squared reprojection error.
  double information(int level) const;
  double factor() const { return factor_; }
  double reference_size() const { return reference_size_; }
  // True when the two levels may match (|a - b| <= 1).
  static bool neighbours(int a, int b) { return a - b <= 1 && b - a <= 1; }

  // Levels for an extractor whose sizes are `sizes` (the first frame's): the
  // smallest size is level 0. `extractor_factor` <= 1 (single-scale) uses
  // sqrt(2), which only matters if sizes do vary.
  static ScaleLevels from_sizes(const std::vector<float>& sizes, double extractor_factor);

 private:
  double reference_size_;
  double factor_;
  double log_factor_;
};

}  // namespace firebot::slam
