#pragma once
// Stereo calibration from a recording of a heated circle-grid board (thesis
// secs. 4.1.3 and 5.2.1): the grid found in every frame of both cameras,
// a subset chosen for coverage and tilt (as ROS image_pipeline's calibrator
// does, instead of every frame), cv::stereoCalibrate, and the thesis's
// quality numbers on the frames not used for the fit (eqs. 16 and 19), with
// table 4's comparison (2 / 3 / 4 radial coefficients, stereo vs two
// monocular calibrations) in the same run.

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "calib/circle_grid.h"
#include "calib/stereo_quality.h"
#include "core/calibration.h"
#include "core/frame.h"

namespace firebot::calib {

// Lens models by their count of radial coefficients, as image_pipeline's
// k-coefficients and table 4: k2 (k1 k2 p1 p2), k3 (k1 k2 p1 p2 k3), k4
// (rational with k4, k5 = k6 = 0), k3p (k3 plus the thin-prism s1-s4).
const std::vector<std::string>& distortion_choices();

struct StereoCalibrationOptions {
  cv::Size pattern{4, 11};
  double step_m = 0.043;
  std::string distortion = "k3";
  // Intrinsics from two monocular calibrations (each on every frame its
  // camera saw the board in, border frames included), then only R, T.
  bool mono_first = false;
  int max_frames = 60;       // frames chosen for each fit
  int max_held_out = 200;    // frames the quality numbers use (not fitted)
  double alpha = 0.2;        // free scaling of the rectification (sec. 5.2.1)
  bool table4 = true;        // also the four settings of table 4
  int threads = 0;           // detection threads; 0 = hardware
};

// What was found in one stereo pair.
struct BoardObservation {
  std::size_t pair = 0;
  TimestampNs t_ns = 0;
  CircleGridDetection left, right;
  bool stereo() const { return left.found && right.found; }
};

// image_pipeline's measures of a detection, each in [0, 1]: the grid's
// centre (x, y) over the image size, its size (the square root of its
// outline's area over the image's) and its skew (how far the outline's
// corner angle is from 90 degrees).
struct BoardView {
  double x = 0, y = 0, size = 0, skew = 0;
};
BoardView board_view(const std::vector<cv::Point2d>& centres, const cv::Size& pattern, const cv::Size& image);
// Up to `count` of `views`, spread out: the first the one nearest the
// middle of the views, then each the one farthest (sum of absolute
// differences of the four measures) from all chosen so far. Indices into `views`.
std::vector<std::size_t> select_spread(const std::vector<BoardView>& views, int count);

// One calibration: how it was made, the result and its quality.
struct CalibrationFit {
  std::string name;        // e.g. "settings 2"
  std::string method;      // "stereo" | "mono + fixed extrinsics" | "mono first"
  std::string distortion;  // k2 | k3 | k4 | k3p
  int frames_left = 0, frames_right = 0, frames_stereo = 0;
  double reprojection_rms_px = 0.0;  // of the fit (both cameras)
  EpipolarError held_out_epipolar;   // eq. 16 on held-out frames
  RowError held_out_rows;            // eq. 19 on held-out frames
  StereoCalibration calibration;
};

struct StereoCalibrationResult {
  cv::Size image_size;
  std::vector<BoardObservation> observations;  // every pair, found or not
  std::vector<std::size_t> selected;           // stereo observations fitted
  std::vector<std::size_t> held_out;           // stereo observations for eqs. 16/19
  CalibrationFit result;                       // with the options' distortion and method
  std::vector<CalibrationFit> table4;          // settings 1-4 when options.table4
  Rectification rectification;                 // of `result`
  double seconds_detection = 0, seconds_calibration = 0;
};

// Detection over pairs of images (loaded by `load(i)` -> left, right raw).
std::vector<BoardObservation> detect_boards(std::size_t pairs,
                                            const std::function<std::pair<cv::Mat, cv::Mat>(std::size_t)>& load,
                                            const std::vector<TimestampNs>& stamps,
                                            const StereoCalibrationOptions& options,
                                            const std::function<void(std::size_t)>& progress = {});

// The calibration from detections. ConfigError (with the counts) when too
// few frames hold the whole grid in both cameras.
StereoCalibrationResult calibrate_stereo(std::vector<BoardObservation> observations, const cv::Size& image_size,
                                         const StereoCalibrationOptions& options);

// The ASL recording `dataset` (mav0/cam0|cam1 data.csv + PNGs) calibrated.
StereoCalibrationResult calibrate_stereo_dataset(const std::filesystem::path& dataset,
                                                 const StereoCalibrationOptions& options,
                                                 const std::function<void(std::size_t, std::size_t)>& progress = {});

// How far `estimate` is from `reference` (for a known calibration, e.g.
// the simulator's truth): relative errors of fx fy cx cy [%] per camera,
// the baseline [%] and the rotation between the two R's [deg].
struct CalibrationDifference {
  double fx_percent[2] = {0, 0}, fy_percent[2] = {0, 0}, cx_percent[2] = {0, 0}, cy_percent[2] = {0, 0};
  double baseline_percent = 0.0;
  double rotation_deg = 0.0;
};
CalibrationDifference compare_calibrations(const StereoCalibration& estimate, const StereoCalibration& reference);

}  // namespace firebot::calib
