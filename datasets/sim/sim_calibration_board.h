#pragma once
// What a user records to calibrate the stereo pair (thesis sec. 4.1.3): a
// heated plywood board with an asymmetric 4 x 11 circle grid of 43 mm step,
// held in front of the fixed stereo pair at many poses, some near the image
// borders where the distortion is strongest. Rendered with the simulator's
// cameras (simulated_calibration) and detector model, with exact truth: the
// calibration, the board pose of every frame and the projected circle centres.
//
// Written as (`firebot simulate --preset calib-board`):
//   <out>/mav0/cam0|cam1/data/<t_ns>.png, data.csv   16-bit, as the garage drives
//   <out>/truth/stereo.yaml                          the true calibration (OpenCV form)
//   <out>/truth/cam0|cam1_sensor.yaml                the same as EuRoC sensor.yaml
//   <out>/truth.json                                 options, board geometry, poses
// No mav0/cam*/sensor.yaml: a calibration recording has no calibration yet.

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "core/calibration.h"
#include "core/params.h"
#include "datasets/sim/sim_options.h"

namespace firebot::sim {

struct BoardOptions {
  std::uint64_t seed = 1;
  int frames = 300;
  double fps = 4.0;  // a user moving the board and pausing; stamps only
  // OpenCV's asymmetric grid: `columns` circles per row, `rows` rows; row i
  // is shifted by one step every other row, circle (i, j) at
  // ((2 j + i % 2) step, i step) on the board.
  int columns = 4, rows = 11;
  double step_m = 0.043;
  double circle_diameter_m = 0.025;  // laser-cut holes; about 0.6 of the step
  double margin_m = 0.04;            // plywood around the outer circles
  // Polarity: warm circles on a cooler board (true), or the holes of a heated
  // board showing the cool backing sheet (false, the thesis's fig. 4.4).
  bool warm_circles = true;
  double ambient_c = 18.0, board_c = 28.0, circle_c = 40.0;
  // An infrared panel never heats evenly: the board (and warm circles) are
  // this much warmer at one long edge than at the other [degC], along a
  // direction drawn from the seed.
  double heating_gradient_c = 2.0;
  // Heat spreads in the plywood: the circles' edges are blurred by this
  // (Gaussian sigma on the board [mm]) before the optics blur them again.
  double heat_blur_mm = 1.5;
  double min_distance_m = 0.45, max_distance_m = 1.3;
  double max_tilt_deg = 45.0;       // board normal away from the optical axis
  double max_roll_deg = 15.0;       // in-plane rotation
  double border_fraction = 0.35;    // share of poses aimed at the outer 20 % of the image
  std::string camera_preset = "garage-warm";  // cameras and detector of this preset
};

// The declared options (core/params.h), for `--config` and truth.json.
ParamSchema board_option_schema();
BoardOptions resolve_board_options(const Json& overrides);
Json to_json(const BoardOptions& options);

class BoardSimulator {
 public:
  // `camera`: the cameras and detector effects (size, intrinsics,
  // distortion, optics blur, noise, right camera's gain) to render with.
  BoardSimulator(BoardOptions board, SimOptions camera);

  const BoardOptions& options() const { return board_; }
  const StereoCalibration& calibration() const { return calibration_; }
  int frame_count() const { return board_.frames; }
  // Circle centres in the board frame (z = 0), in OpenCV's order for
  // findCirclesGrid(..., Size(columns, rows), CALIB_CB_ASYMMETRIC_GRID).
  std::vector<cv::Point3d> object_points() const;
  // Board -> left camera.
  cv::Matx33d board_rotation(int frame) const;
  cv::Vec3d board_translation(int frame) const;
  // The true centres of the circles in camera `camera`'s raw image (the
  // centres projected through the camera model); empty when any is outside
  // the image or behind the camera.
  std::vector<cv::Point2d> true_centres(int camera, int frame) const;
  cv::Mat render(int camera, int frame) const;  // CV_16UC1
  void write(const std::filesystem::path& root, const std::function<void(int, int)>& progress = {}) const;

 private:
  double temperature(double x, double y) const;  // on the board [degC]
  cv::Vec2d gradient_direction_;  // of heating_gradient_c, on the board
  BoardOptions board_;
  SimOptions camera_;
  StereoCalibration calibration_;
  std::vector<cv::Vec3d> rays_[2];  // per pixel the undistorted ray (x, y, 1)
  std::vector<cv::Matx33d> R_;      // per frame board -> left camera
  std::vector<cv::Vec3d> t_;
};

}  // namespace firebot::sim
