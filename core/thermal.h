#pragma once
// Thermal preprocessing of a frame: AGC to 8 bits, the hot-region mask and
// frozen-frame (flat-field correction) detection. Configured by one JSON
// object, e.g. configs/thermal.json:
//
//   { "agc":      { "lower_percent": 0, "upper_percent": 99, "max_intensity": 40000, ... },
//     "hot_mask": { "enabled": true, "margin_px": 5 },
//     "frozen":   { "max_mean_abs_diff": 0.5 } }

#include <opencv2/core.hpp>

#include "core/agc.h"
#include "core/frame.h"
#include "core/params.h"

namespace firebot {

// The schemas of the "hot_mask" and "frozen" sections (the AGC's: agc_schema()),
// the one place their defaults are written.
const ParamSchema& hot_mask_schema();
const ParamSchema& frozen_schema();

// Pixels above `max_intensity`, dilated by a disc of radius `margin_px`, are
// unusable for detection: hot smoke under the ceiling and flames change from
// frame to frame and their edges are not fixed in the scene (sec. 3, 5.1).
// Returns CV_8UC1, 255 = usable. `raw16` must be CV_16UC1.
cv::Mat hot_region_mask(const cv::Mat& raw16, int max_intensity, int margin_px);

// Flags a frame whose raw data equals (mean absolute difference <= threshold)
// the previous frame of the same camera. A FLIR Boson repeats its last image
// for up to ~2 s during a flat-field correction; those frames must not be read
// as "the robot stands still".
class FrozenFrameDetector {
 public:
  explicit FrozenFrameDetector(
      double max_mean_abs_diff = schema_default(frozen_schema(), "max_mean_abs_diff").get<double>())
      : threshold_(max_mean_abs_diff) {}
  // True when `raw` repeats the previous image. A size or type change is never frozen.
  bool update(const cv::Mat& raw);
  // Consecutive frozen frames up to and including the last update.
  std::size_t run_length() const { return run_length_; }
  double last_mean_abs_diff() const { return last_diff_; }
  void reset();

 private:
  double threshold_;
  cv::Mat previous_;
  std::size_t run_length_ = 0;
  double last_diff_ = -1.0;  // -1: no previous frame
};

struct ThermalParams {
  AgcParams agc;
  bool hot_mask_enabled = schema_default(hot_mask_schema(), "enabled").get<bool>();
  int hot_mask_margin_px = schema_default(hot_mask_schema(), "margin_px").get<int>();
  double frozen_max_mean_abs_diff = schema_default(frozen_schema(), "max_mean_abs_diff").get<double>();
};

// Parses {"agc": {...}, "hot_mask": {...}, "frozen": {...}}; every section and
// key optional, unknown ones are ConfigErrors.
ThermalParams thermal_params_from_json(const Json& config);
// The same for a file: its ConfigErrors name it (tests/bad_inputs: an
// unknown key in --config or --thermal said only "agc: unknown parameter").
ThermalParams thermal_params_from_file(const std::string& file);
Json to_json(const ThermalParams& params);

// Per-frame record of what the preprocessing did (the `firebot agc` output).
struct ThermalStats {
  AgcResult agc;           // img8 also moved into the frame
  double masked_fraction = 0.0;  // share of pixels marked unusable
  bool frozen = false;
};

// Fills frame.img8 (AGC), frame.mask (hot region; pixels masked before stay
// masked) and frame.frozen. For an 8-bit source the AGC passes the image
// through and there is no hot mask (I_max is a 16-bit intensity).
ThermalStats preprocess_frame(Frame& frame, const ThermalParams& params, FrozenFrameDetector& frozen);

}  // namespace firebot
