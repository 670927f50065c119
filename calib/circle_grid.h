#pragma once
// The heated asymmetric circle grid of the thesis (sec. 4.1.3: 4 x 11, 43 mm
// step) found in raw thermal frames. Thermal boards come in both polarities
// (warm circles on a cooler board, or holes in a heated board showing the
// cool backing), so both are tried. The grid is found by OpenCV's
// findCirclesGrid with a blob detector set for thermal blobs (few pixels,
// blurred edges, ellipses at steep tilt), then each centre is refined to the
// intensity centroid of its circle on the raw 16-bit data, which the 8-bit
// blob thresholds quantise.

#include <opencv2/core.hpp>
#include <vector>

namespace firebot::calib {

struct CircleGridOptions {
  cv::Size pattern{4, 11};  // circles per row, rows (OpenCV's asymmetric grid)
  bool refine = true;       // intensity-centroid refinement on the raw image
};

struct CircleGridDetection {
  bool found = false;
  bool warm_circles = true;          // the polarity it was found with
  std::vector<cv::Point2d> centres;  // pattern.area() centres in OpenCV's order
};

// `raw`: one channel, 8- or 16-bit.
CircleGridDetection detect_circle_grid(const cv::Mat& raw, const CircleGridOptions& options = {});

// The refinement on its own (exposed for tests): each centre moved to the
// intensity centroid of the blob around it, in a window of `window_px`
// radius, above the local board level (warm) or below it (cold); the board
// level is a plane fitted to the window's outer ring.
std::vector<cv::Point2d> refine_centres(const cv::Mat& raw, const std::vector<cv::Point2d>& centres, bool warm,
                                        double window_px);

}  // namespace firebot::calib
