#pragma once
// Online correction of a stereo calibration that does not fit the cameras,
// from the rows of the stereo matches of the run's first frames.
//
// Why: a lens model a little off (a rig knocked since it was calibrated, a
// calibration from too few boards) leaves the rectified rows of the two
// cameras apart by a pixel or two towards the top and bottom of the image
// (slam/stereo_rows.h). The same error moves the right image's columns, so
// every disparity, and with it every depth, is biased in a way that changes
// across the image: measured on 300 pairs of garage-hot, 1.26 px RMS of row
// error takes the SLAM from 0.46 % to 5.3 % of the path (README, SLAM).
//
// What can be seen: a true correspondence of a rectified pair lies on one
// row, so every row difference is calibration error (plus localisation
// noise). Only the difference between the two cameras shows, and only that
// difference biases disparities (a common error bends both images alike), so
// all of it is given to the right camera:
//   - radial: the right lens's first two distortion coefficients (k1, k2 of
//     every OpenCV model and of the equidistant one) move by delta_k1/k2;
//   - rotation about the right camera's x axis (pitch: a row offset) and its
//     optical axis (roll: an offset that grows across the image).
// The rotation about the y axis (yaw) is left out: it moves columns, not
// rows, so the rows cannot measure it, and a wrong guess would bias every
// disparity by the same amount.
//
// The correction is fitted by robust Gauss-Newton on the row differences
// (Huber) and applied (new right-camera rectification maps, the same P2, so
// the rectified camera of slam/stereo_camera.h stays) only when it explains
// them: see StereoSelfCalibrationParams.

#include <cstddef>
#include <string>
#include <vector>

#include "core/calibration.h"
#include "core/params.h"  // Json

namespace firebot {
class AslDataset;
class Pipeline;
}  // namespace firebot

namespace firebot::slam {

struct SlamConfig;

// One stereo match of a rectified pair: the keypoints' positions [px].
struct StereoMatchSample {
  double left_u = 0, left_v = 0, right_u = 0, right_v = 0;
};

struct RightCameraCorrection {
  double delta_k1 = 0, delta_k2 = 0;   // added to the right lens's first two coefficients
  double pitch_rad = 0, roll_rad = 0;  // the right camera's rays rotated about its x / z axis
  // "k1 +0.0000, k2 +0.0000, pitch +0.000 deg, roll +0.000 deg", for the console.
  std::string text() const;
};

struct StereoSelfCalibrationParams {
  bool enabled = true;
  int frames = 20;             // pairs whose stereo matches are fitted
  int span_frames = 200;       // spread over the run's first this many pairs
  int min_matches = 500;       // fewer: nothing is fitted
  double min_offset_px = 0.2;  // median |row difference| below this: the calibration fits
  double max_after_ratio = 0.7;  // applied only if the fit leaves at most this share of it
};

struct StereoSelfCalibration {
  bool applied = false;
  std::string reason;  // why it was or was not applied, for slam.json and the console
  std::size_t frames = 0, matches = 0;
  bool radial = false;  // the lens model has radial coefficients to correct
  RightCameraCorrection correction;
  double median_abs_before_px = 0, median_abs_after_px = 0;
  double largest_shift_px = 0;  // the most the correction moves a pixel of the right image
  double elapsed_ms = 0;  // in slam.json's timing (a deterministic run's slam.json has no times)
  // {"enabled", "applied", "reason", "frames", "matches", "median_abs_row_difference_px": {"before", "after"},
  //  "largest_shift_px", "right_camera": {"delta_k1", "delta_k2", "pitch_deg", "roll_deg"}}
  Json to_json(bool enabled) const;
};

// The fit and the decision (`frames` is reported only). Never throws on
// odd samples: too few, or a fit that does not converge, leaves it unapplied
// with the reason.
StereoSelfCalibration fit_right_camera_correction(const std::vector<StereoMatchSample>& samples,
                                                  const StereoCalibration& calibration, const Rectification& rect,
                                                  const StereoSelfCalibrationParams& params);

// The stereo matches of config.self_calibration.frames pairs spread over the
// first span_frames of `indices` (pairs of `dataset`), found by `pipeline`
// with the frontend's settings and a 4 px row band through `rect`, then
// fitted. A pair that cannot be read or described is left out (whoever
// processes the sequence meets it and reports it).
StereoSelfCalibration self_calibrate(const AslDataset& dataset, const std::vector<std::size_t>& indices,
                                     const SlamConfig& config, const Pipeline& pipeline, const Rectification& rect);

// The right camera of a corrected calibration file: the lens's coefficients
// moved and T_BS's rotation turned, so that a rectification built from it
// (any tool's) meets the left camera's rows.
CameraModel corrected_right_camera(const CameraModel& right, const RightCameraCorrection& correction);

// The rectification with the right camera's maps rebuilt for the corrected
// lens and rotation; R1, P1, P2, Q and the left maps unchanged.
Rectification corrected_rectification(const StereoCalibration& calibration, const Rectification& rect,
                                      const RightCameraCorrection& correction);

}  // namespace firebot::slam
