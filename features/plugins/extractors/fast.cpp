// FAST corner detector (Rosten & Drummond), OpenCV features2d.
// Thesis settings (sec. 4.4.1): threshold = 8, nonMaxSuppression = true, type 9_16.

#include <opencv2/features2d.hpp>

#include "features/features.h"
#include "core/registry.h"

namespace firebot {
namespace {

class FastExtractor final : public Extractor {
 public:
  explicit FastExtractor(const Json& p)
      : threshold_(p["threshold"].get<int>()),
        non_max_suppression_(p["nonMaxSuppression"].get<bool>()),
        type_(to_detector_type(p["detectorType"].get<std::string>())) {}

  std::vector<cv::KeyPoint> detect_keypoints(const Frame& frame, DetectionScratch&) const override {
    const auto detector = cv::FastFeatureDetector::create(threshold_, non_max_suppression_, type_);
    std::vector<cv::KeyPoint> keypoints;
    detector->detect(input_image(frame, InputDepth::Bits8), keypoints, detection_mask(frame));
    return keypoints;
  }
  InputDepth input_depth() const override { return InputDepth::Bits8; }

 private:
  static cv::FastFeatureDetector::DetectorType to_detector_type(const std::string& name) {
    if (name == "5_8") return cv::FastFeatureDetector::TYPE_5_8;
    if (name == "7_12") return cv::FastFeatureDetector::TYPE_7_12;
    return cv::FastFeatureDetector::TYPE_9_16;
  }
  int threshold_;
  bool non_max_suppression_;
  cv::FastFeatureDetector::DetectorType type_;
};

const Registrar<Extractor> kRegisterFast({
    "fast",
    "FAST corners on the 8-bit image (OpenCV)",
    {
        {"threshold", 8, "intensity difference between centre and circle pixels", 0.0, 255.0},
        {"nonMaxSuppression", true, "suppress non-maximal corners"},
        {"detectorType", std::string("9_16"), "circle size and arc length", {}, {}, {"5_8", "7_12", "9_16"}},
    },
    [](const Json& p) { return std::make_unique<FastExtractor>(p); },
});

}  // namespace
}  // namespace firebot
