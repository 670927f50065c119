#include "core/features.h"

#include "core/error.h"

namespace firebot {

const cv::Mat& input_image(const Frame& frame, InputDepth depth) {
  const cv::Mat& image = depth == InputDepth::Bits8 ? frame.img8 : frame.raw16;
  if (image.empty())
    throw ConfigError(std::string("frame has no ") + to_string(depth) +
                      " image (was the AGC run before the 8-bit plugins?)");
  const int expected = depth == InputDepth::Bits8 ? CV_8UC1 : CV_16UC1;
  if (image.type() != expected)
    throw ConfigError(std::string("frame's ") + to_string(depth) + " image has the wrong type (" +
                      std::to_string(image.channels()) + " channel(s), depth code " + std::to_string(image.depth()) +
                      ")");
  return image;
}

cv::Mat detection_mask(const Frame& frame) {
  if (frame.mask.empty()) return {};
  const cv::Mat& image = !frame.img8.empty() ? frame.img8 : frame.raw16;
  if (frame.mask.size() != image.size() || frame.mask.type() != CV_8UC1)
    throw ConfigError("frame mask must be CV_8UC1 and the size of the image");
  return frame.mask;
}

}  // namespace firebot

namespace firebot {

std::vector<cv::DMatch> Matcher::track(const FeatureSet&, const Frame&, std::vector<cv::KeyPoint>&) const {
  throw ConfigError("this matcher does not track: give it right keypoints and call match()");
}

}  // namespace firebot
