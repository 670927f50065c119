#include "features/cnn_patch.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace firebot::cnn {

int window_side(const cv::KeyPoint& keypoint, const PatchGeometry& geometry) {
  const int scaled = static_cast<int>(std::lround(geometry.scale * static_cast<double>(keypoint.size)));
  return std::clamp(scaled, geometry.size, std::max(geometry.size, geometry.max_window));
}

bool extract_patch(const cv::Mat& image, const cv::KeyPoint& keypoint, const PatchGeometry& geometry,
                   cv::Mat& patch) {
  if (image.channels() != 1 || (image.depth() != CV_8U && image.depth() != CV_16U))
    throw ConfigError("cnn patch: the image must be 8- or 16-bit single-channel");
  const int side = window_side(keypoint, geometry);
  const double half = 0.5 * side;
  const double x = keypoint.pt.x, y = keypoint.pt.y;
  if (!std::isfinite(x) || !std::isfinite(y) || x - half < 0.0 || y - half < 0.0 || x + half > image.cols - 1.0 ||
      y + half > image.rows - 1.0)
    return false;
  // Only the pixels under the window (plus one for interpolation) are
  // converted to float: getRectSubPix has no 16-bit input.
  const int x0 = static_cast<int>(std::floor(x - half)), y0 = static_cast<int>(std::floor(y - half));
  const int x1 = std::min(image.cols, static_cast<int>(std::ceil(x + half)) + 2);
  const int y1 = std::min(image.rows, static_cast<int>(std::ceil(y + half)) + 2);
  cv::Mat roi;
  image(cv::Rect(x0, y0, x1 - x0, y1 - y0)).convertTo(roi, CV_32F);
  cv::Mat window;
  cv::getRectSubPix(roi, cv::Size(side, side), cv::Point2f(static_cast<float>(x - x0), static_cast<float>(y - y0)),
                    window, CV_32F);
  if (side == geometry.size)
    patch = window;
  else
    cv::resize(window, patch, cv::Size(geometry.size, geometry.size), 0.0, 0.0, cv::INTER_AREA);
  if (image.depth() == CV_8U) {
    cv::Mat rounded;
    patch.convertTo(rounded, CV_8U);  // rounds to nearest and saturates
    rounded.convertTo(patch, CV_32F);
  }
  return true;
}

void standardise_patch(const cv::Mat& patch, float* out) {
  CV_Assert(patch.type() == CV_32FC1 && patch.isContinuous());
  cv::Scalar mean, deviation;
  cv::meanStdDev(patch, mean, deviation);
  const double scale = 1.0 / std::max(deviation[0], 1.0);
  const auto* in = patch.ptr<float>();
  const std::size_t n = patch.total();
  for (std::size_t i = 0; i < n; ++i) out[i] = static_cast<float>((in[i] - mean[0]) * scale);
}

}  // namespace firebot::cnn
