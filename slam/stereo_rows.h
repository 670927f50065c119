#pragma once
// How well the rectification fits the cameras, seen from the stereo matches.
// With an exact calibration the matches of a rectified pair share a row to
// within the keypoints' localisation (a few tenths of a pixel). A
// calibration that does not fit (a lens model with too few coefficients, a
// rig knocked since it was calibrated) shows as a row offset that grows
// towards the top or bottom of the image, the thesis's eq. 19 (sec. 5.2.1:
// 1.09 px RMS on its boards). Its depths are then biased (README,
// "Simulator: decisions"), so a run reports it; slam/stereo_self_calibration.h
// corrects what it can before the run, and these statistics then measure
// what is left.

#include <array>
#include <cstddef>
#include <optional>
#include <string>

#include "core/params.h"  // Json

namespace firebot::slam {

class StereoRowStats {
 public:
  explicit StereoRowStats(int image_height = 0) : height_(image_height) {}

  // One stereo match: the left keypoint's row and the right one's minus it [px].
  void add(double left_y, double row_difference_px);

  std::size_t count() const { return all_.total; }
  // Median of the signed / absolute row differences [px]; 0 without matches.
  double median_px() const { return all_.quantile(0.5, false); }
  double median_abs_px() const { return all_.quantile(0.5, true); }
  double quantile_abs_px(double q) const { return all_.quantile(q, true); }
  // The signed median in the top, middle and bottom third of the image.
  double third_median_px(int third) const { return thirds_.at(static_cast<std::size_t>(third)).quantile(0.5, false); }

  // {"matches", "median_px", "median_abs_px", "p90_abs_px", "thirds": [{"rows", "matches", "median_px"} x 3]}
  Json to_json() const;
  // The largest |signed median| of the three thirds: a systematic offset,
  // which localisation noise does not make (measured on 300 pairs of
  // garage-hot: 0.05 px with the exact calibration, 0.97 / 1.47 / 1.97 px
  // with calibration errors of 0.64 / 1.26 / 2.5 px RMS).
  double worst_third_offset_px() const;
  // A sentence for the user when worst_third_offset_px() exceeds `limit_px`,
  // naming the numbers and what to do; nothing otherwise.
  std::optional<std::string> warning(double limit_px = 0.5) const;

 private:
  // Row differences in bins of 0.02 px over +-8 px (beyond: the edge bins);
  // a run of any length costs the same memory.
  struct Histogram {
    static constexpr int kBins = 800;
    static constexpr double kBinPx = 0.02;
    std::array<std::size_t, kBins> bins{};
    std::size_t total = 0;
    void add(double value);
    double quantile(double q, bool absolute) const;
  };
  int height_ = 0;
  Histogram all_;
  std::array<Histogram, 3> thirds_{};
};

}  // namespace firebot::slam
