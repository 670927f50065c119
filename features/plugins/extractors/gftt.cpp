// Good Features To Track: Shi-Tomasi corners (Shi & Tomasi 1994), OpenCV
// features2d.
// Thesis settings (sec. 4.4.1): maxCorners = 1500, qualityLevel = 0.0005,
// minDistance = 0.25, blockSize = 3, k = 0.001.
// - useHarrisDetector = false (Shi-Tomasi, the min eigenvalue); k only matters
//   for the Harris variant and is kept so the thesis setting is recorded.
// - minDistance < 1 px: OpenCV then skips its distance test entirely, only the
//   3x3 non-maximum suppression remains.
// - Keypoint size = blockSize (OpenCV's choice, which the thesis used): a
//   3 px "scale". Scale-aware descriptors (SURF, BRISK, FREAK) then describe a
//   small region; the thesis's poor GFTT-SURF recall is consistent with that.

#include <opencv2/features2d.hpp>

#include "core/error.h"
#include "features/features.h"
#include "core/registry.h"

namespace firebot {
namespace {

class GfttExtractor final : public Extractor {
 public:
  explicit GfttExtractor(const Json& p)
      : max_corners_(p["maxCorners"].get<int>()),
        quality_level_(p["qualityLevel"].get<double>()),
        min_distance_(p["minDistance"].get<double>()),
        block_size_(p["blockSize"].get<int>()),
        use_harris_(p["useHarrisDetector"].get<bool>()),
        k_(p["k"].get<double>()) {
    // OpenCV asserts qualityLevel > 0; the schema's inclusive bounds cannot say "> 0".
    if (!(quality_level_ > 0.0)) throw ConfigError("extractor 'gftt': qualityLevel must be > 0");
  }

  std::vector<cv::KeyPoint> detect_keypoints(const Frame& frame, DetectionScratch&) const override {
    const cv::Mat& image = input_image(frame, InputDepth::Bits8);
    const cv::Mat mask = detection_mask(frame);
    std::vector<cv::KeyPoint> keypoints;
    try {
      const auto gftt = cv::GFTTDetector::create(max_corners_, quality_level_, min_distance_, block_size_, use_harris_, k_);
      gftt->detect(image, keypoints, mask);
    } catch (const cv::Exception& e) {
      throw Error(std::string("extractor 'gftt': OpenCV failed: ") + e.what());
    }
    return keypoints;
  }
  InputDepth input_depth() const override { return InputDepth::Bits8; }

 private:
  int max_corners_;
  double quality_level_;
  double min_distance_;
  int block_size_;
  bool use_harris_;
  double k_;
};

const Registrar<Extractor> kRegisterGftt({
    "gftt",
    "Shi-Tomasi corners (good features to track) on the 8-bit image (OpenCV)",
    {
        {"maxCorners", 1500, "keep the strongest n corners (0 = all)", 0.0, 1.0e6},
        {"qualityLevel", 0.0005, "minimum corner score relative to the best one (> 0)", 0.0, 1.0},
        {"minDistance", 0.25, "minimum distance between corners [px]", 0.0, 1000.0},
        {"blockSize", 3, "window of the structure tensor [px]; also the keypoint size", 1.0, 63.0},
        {"useHarrisDetector", false, "Harris score det - k trace^2 instead of Shi-Tomasi min eigenvalue"},
        {"k", 0.001, "Harris k (only with useHarrisDetector)", 0.0, 1.0},
    },
    [](const Json& p) { return std::make_unique<GfttExtractor>(p); },
});

}  // namespace
}  // namespace firebot
