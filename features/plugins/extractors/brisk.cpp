// BRISK keypoints: AGAST corners in a scale space (Leutenegger et al. 2011),
// OpenCV features2d.
// Thesis settings (sec. 4.4.1, listed for BRISK): threshold = 1.0, octaves = 3,
// patternScale = 1.0. OpenCV's `thresh` is an int, so 1. With threshold 1
// almost every textured pixel is a corner candidate: expect many keypoints.
// patternScale only affects the descriptor; it is accepted here so one
// parameter set serves both BRISK plugins.

#include <cmath>
#include <opencv2/features2d.hpp>

#include "core/error.h"
#include "features/features.h"
#include "core/registry.h"
#include "features/plugins/common/brisk_factory.h"

namespace firebot {
namespace {

class BriskExtractor final : public Extractor {
 public:
  explicit BriskExtractor(const Json& p)
      : brisk_(make_brisk("extractor 'brisk'", p["threshold"].get<int>(), p["octaves"].get<int>(), p["patternScale"].get<double>())) {}

  std::vector<cv::KeyPoint> detect_keypoints(const Frame& frame, DetectionScratch&) const override {
    const cv::Mat& image = input_image(frame, InputDepth::Bits8);
    const cv::Mat mask = detection_mask(frame);
    std::vector<cv::KeyPoint> keypoints;
    try {
      brisk_->detect(image, keypoints, mask);
    } catch (const cv::Exception& e) {
      throw Error(std::string("extractor 'brisk': OpenCV failed: ") + e.what());
    }
    return keypoints;
  }
  InputDepth input_depth() const override { return InputDepth::Bits8; }
  // OpenCV's BRISK numbers its layers octave, intra-octave, octave, ...
  // (scales 1, 1.5, 2, 3, 4, ...): about sqrt(2) per level.
  double scale_factor() const override { return std::sqrt(2.0); }

 private:
  // Created once (features/plugins/common/brisk_factory.h explains why).
  cv::Ptr<cv::BRISK> brisk_;
};

const Registrar<Extractor> kRegisterBriskExtractor({
    "brisk",
    "BRISK scale-space AGAST corners on the 8-bit image (OpenCV)",
    {
        {"threshold", 1, "AGAST intensity threshold (thesis 1.0; an int in OpenCV)", 0.0, 255.0},
        {"octaves", 3, "scale-space octaves (0 = single scale)", 0.0, 8.0},
        {"patternScale", 1.0, "sampling pattern scale: descriptor only, recorded here", 0.1, 10.0},
    },
    [](const Json& p) { return std::make_unique<BriskExtractor>(p); },
});

}  // namespace
}  // namespace firebot
