#include "calib/circle_grid.h"

#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "core/agc.h"
#include "core/error.h"

namespace firebot::calib {
namespace {

// 8-bit stretch of the whole range (0.5 % to the maximum), without the
// thesis AGC's I_max cap and brightness gain: a heated board is often the
// warmest thing in view and would otherwise saturate.
cv::Mat stretch_to_8bit(const cv::Mat& raw) {
  if (raw.depth() == CV_8U) return raw;
  AgcParams params;
  params.lower_percent = 0.5;
  params.upper_percent = 100.0;
  params.max_intensity = 65535;
  params.brightness_correction = false;
  return apply_agc(raw, params).img8;
}

cv::Ptr<cv::SimpleBlobDetector> thermal_blob_detector(const cv::Size& image, bool warm) {
  cv::SimpleBlobDetector::Params p;
  p.minThreshold = 20;
  p.maxThreshold = 240;
  p.thresholdStep = 10;
  p.minRepeatability = 2;
  p.minDistBetweenBlobs = 3;
  p.filterByColor = true;
  p.blobColor = warm ? 255 : 0;
  p.filterByArea = true;
  p.minArea = 6;  // a 25 mm circle at 1.5 m is ~12 px^2 with f = 408 px
  p.maxArea = static_cast<float>(0.01 * image.area());
  p.filterByCircularity = true;
  p.minCircularity = 0.5f;  // blurred ellipses at 60 deg tilt
  p.filterByInertia = true;
  p.minInertiaRatio = 0.2f;
  p.filterByConvexity = true;
  p.minConvexity = 0.8f;
  return cv::SimpleBlobDetector::create(p);
}

bool find_grid(const cv::Mat& image8, const cv::Size& pattern, bool warm, std::vector<cv::Point2f>& centres) {
  const auto detector = thermal_blob_detector(image8.size(), warm);
  // Clustering copes with strong perspective and distortion, the default
  // search with clutter around the board: try both.
  const int asymmetric = cv::CALIB_CB_ASYMMETRIC_GRID;
  for (int flags : {asymmetric, asymmetric | cv::CALIB_CB_CLUSTERING}) {
    centres.clear();
    if (cv::findCirclesGrid(image8, pattern, centres, flags, detector) &&
        centres.size() == static_cast<std::size_t>(pattern.area()))
      return true;
  }
  return false;
}

}  // namespace

namespace {

// The board's level around a circle as a plane a + b (x - cx) + c (y - cy)
// fitted to the ring, so an unevenly heated board does not pull the
// centroid towards its warm side (a median level would).
struct Plane {
  double a = 0, b = 0, c = 0;
  double at(double dx, double dy) const { return a + b * dx + c * dy; }
};
bool fit_plane(const std::vector<cv::Vec3d>& samples, Plane& plane) {  // (dx, dy, value)
  cv::Matx33d A = cv::Matx33d::zeros();
  cv::Vec3d rhs(0, 0, 0);
  for (const cv::Vec3d& s : samples) {
    const cv::Vec3d row(1.0, s[0], s[1]);
    A += row * row.t();
    rhs += row * s[2];
  }
  cv::Vec3d x;
  if (samples.size() < 3 || !cv::solve(A, rhs, x, cv::DECOMP_CHOLESKY)) return false;
  plane = {x[0], x[1], x[2]};
  return true;
}

}  // namespace

std::vector<cv::Point2d> refine_centres(const cv::Mat& raw, const std::vector<cv::Point2d>& centres, bool warm,
                                        double window_px) {
  cv::Mat image;
  raw.convertTo(image, CV_64F);
  std::vector<cv::Point2d> refined = centres;
  const double inner = 0.76 * window_px;  // the board ring: beyond the circle, short of the neighbours
  for (cv::Point2d& c : refined) {
    for (int iteration = 0; iteration < 3; ++iteration) {
      const int x0 = std::max(0, static_cast<int>(std::floor(c.x - window_px)));
      const int x1 = std::min(image.cols - 1, static_cast<int>(std::ceil(c.x + window_px)));
      const int y0 = std::max(0, static_cast<int>(std::floor(c.y - window_px)));
      const int y1 = std::min(image.rows - 1, static_cast<int>(std::ceil(c.y + window_px)));
      std::vector<cv::Vec3d> ring;
      for (int y = y0; y <= y1; ++y)
        for (int x = x0; x <= x1; ++x) {
          const double r = std::hypot(x - c.x, y - c.y);
          if (r > inner && r <= window_px) ring.emplace_back(x - c.x, y - c.y, image.at<double>(y, x));
        }
      Plane board;
      if (!fit_plane(ring, board)) break;
      double extreme = 0.0;  // the circle's largest departure from the board
      for (int y = y0; y <= y1; ++y)
        for (int x = x0; x <= x1; ++x)
          if (std::hypot(x - c.x, y - c.y) <= inner) {
            const double departure = image.at<double>(y, x) - board.at(x - c.x, y - c.y);
            extreme = warm ? std::max(extreme, departure) : std::min(extreme, departure);
          }
      if (std::abs(extreme) < 1e-9) break;
      double sw = 0, sx = 0, sy = 0;
      for (int y = y0; y <= y1; ++y)
        for (int x = x0; x <= x1; ++x) {
          if (std::hypot(x - c.x, y - c.y) > inner) continue;
          const double departure = image.at<double>(y, x) - board.at(x - c.x, y - c.y);
          const double w = std::clamp(departure / extreme, 0.0, 1.0);
          sw += w;
          sx += w * x;
          sy += w * y;
        }
      if (sw <= 0) break;
      const cv::Point2d next(sx / sw, sy / sw);
      const double moved = std::hypot(next.x - c.x, next.y - c.y);
      if (moved > 0.5 * inner) break;  // not this circle's blob: keep the detector's centre
      c = next;
      if (moved < 1e-3) break;
    }
  }
  return refined;
}

CircleGridDetection detect_circle_grid(const cv::Mat& raw, const CircleGridOptions& options) {
  if (raw.empty() || raw.channels() != 1 || (raw.depth() != CV_8U && raw.depth() != CV_16U))
    throw ConfigError("calib: circle-grid detection needs a one-channel 8- or 16-bit image");
  const cv::Mat image8 = stretch_to_8bit(raw);
  CircleGridDetection detection;
  std::vector<cv::Point2f> centres;
  for (bool warm : {true, false}) {
    if (!find_grid(image8, options.pattern, warm, centres)) continue;
    detection.found = true;
    detection.warm_circles = warm;
    break;
  }
  if (!detection.found) return detection;
  for (const cv::Point2f& p : centres) detection.centres.emplace_back(p.x, p.y);
  if (!options.refine) return detection;
  // The window from the grid's own spacing: the nearest neighbour of a
  // circle is one diagonal step away, the circle's radius about a fifth of
  // that, so 0.42 of it holds the circle and its blur but no neighbour.
  std::vector<cv::Point2d> refined;
  refined.reserve(detection.centres.size());
  for (std::size_t i = 0; i < detection.centres.size(); ++i) {
    double own = 1e300;
    for (std::size_t j = 0; j < detection.centres.size(); ++j)
      if (j != i) own = std::min(own, cv::norm(detection.centres[i] - detection.centres[j]));
    const double window = 0.42 * own;
    refined.push_back(refine_centres(raw, {detection.centres[i]}, detection.warm_circles, window)[0]);
  }
  detection.centres = std::move(refined);
  return detection;
}

}  // namespace firebot::calib
