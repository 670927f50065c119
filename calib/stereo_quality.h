#pragma once
// How good a stereo calibration is, in the thesis's numbers (sec. 4.1.3):
// the epipolar residual of eq. 16 on undistorted circle centres, with F and E
// of eqs. 17-18, and the row difference after rectification of eq. 19, plus
// where in the image those errors are (figs. 5.3-5.4 discuss their growth
// towards the top of the image).

#include <opencv2/core.hpp>
#include <vector>

#include "core/calibration.h"

namespace firebot::calib {

// The pairs of one observation: the same board points seen by both cameras,
// in raw (distorted) pixels, index by index.
struct StereoPoints {
  std::vector<cv::Point2d> left, right;
};

// Eq. 18, E = R * [t]x. The thesis's t is the baseline in the left camera's
// frame: with OpenCV's x_r = R x_l + T that is t = R^T T, and R [R^T T]x =
// [T]x R, the usual essential matrix, so x_r^T E x_l = 0 for normalised rays.
cv::Matx33d essential_matrix(const StereoCalibration& stereo);
// Eq. 17, F = K_r^-T E K_l^-1: p_r^T F p_l = 0 for undistorted pixels.
cv::Matx33d fundamental_matrix(const StereoCalibration& stereo);

struct EpipolarError {
  // Eq. 16: RMS over all N_c points of p'^T F p with p = (u, v, 1) the
  // undistorted pixels (each camera's own K), as the thesis defines it.
  double rms_eq16 = 0.0;
  // The same residual as a distance: RMS of the right point's distance to
  // the epipolar line of the left one [px], which does not depend on F's scale.
  double rms_line_distance_px = 0.0;
  std::size_t points = 0;
};
EpipolarError epipolar_error(const StereoCalibration& stereo, const std::vector<StereoPoints>& observations);

// Eq. 19: RMS of y_l - y_r of the points rectified with `rectification`
// (made from `stereo`) [px].
struct RowError {
  double rms_px = 0.0;
  std::size_t points = 0;
  // The same per cell of a cells_x x cells_y grid over the left raw image
  // (row-major, NaN where no point fell), to show where it is worst.
  int cells_x = 0, cells_y = 0;
  std::vector<double> cell_rms_px;
  std::vector<std::size_t> cell_points;
};
RowError rectified_row_error(const StereoCalibration& stereo, const Rectification& rectification,
                             const std::vector<StereoPoints>& observations, int cells_x = 8, int cells_y = 6);

}  // namespace firebot::calib
