#pragma once
// One place that creates OpenCV's BRISK for both the "brisk" extractor and
// the "brisk" descriptor. Building BRISK's pattern tables (every scale x 1024
// rotations) costs tens of milliseconds, more than describing 1500 keypoints,
// so each plugin does it once, in its constructor; detect/compute only read
// the tables, so using the object from const methods is safe.

#include <opencv2/features2d.hpp>
#include <string>

namespace firebot {

// `plugin` names the caller in errors ("extractor 'brisk'"). OpenCV's
// rejection of the parameters becomes a ConfigError.
cv::Ptr<cv::BRISK> make_brisk(const std::string& plugin, int threshold, int octaves, double pattern_scale);

}  // namespace firebot
