#include "features/plugins/common/brisk_factory.h"

#include "core/error.h"

namespace firebot {

cv::Ptr<cv::BRISK> make_brisk(const std::string& plugin, int threshold, int octaves, double pattern_scale) {
  try {
    return cv::BRISK::create(threshold, octaves, static_cast<float>(pattern_scale));
  } catch (const cv::Exception& e) {
    throw ConfigError(plugin + ": OpenCV rejected the parameters: " + e.what());
  }
}

}  // namespace firebot
