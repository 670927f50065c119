// BRISK binary descriptor, 64 bytes, Hamming (Leutenegger et al. 2011),
// OpenCV features2d, computed on the keypoints it is given.
// Thesis settings (sec. 4.4.1): threshold = 1.0, octaves = 3, patternScale = 1.0.
// Only patternScale changes the descriptor; threshold and octaves belong to
// BRISK's detector and are accepted so the thesis setting is recorded.
// OpenCV measures each keypoint's orientation from the long-distance pairs and
// overwrites keypoint.angle; it picks the pattern scale from keypoint.size and
// drops keypoints whose pattern does not fit in the image.

#include <opencv2/features2d.hpp>

#include "core/error.h"
#include "core/features.h"
#include "core/registry.h"
#include "plugins/common/brisk_factory.h"

namespace firebot {
namespace {

constexpr int kBriskDescriptorBytes = 64;

class BriskDescriptor final : public Descriptor {
 public:
  explicit BriskDescriptor(const Json& p)
      : brisk_(make_brisk("descriptor 'brisk'", p["threshold"].get<int>(), p["octaves"].get<int>(), p["patternScale"].get<double>())) {}

  cv::Mat compute(const Frame& frame, std::vector<cv::KeyPoint>& keypoints) const override {
    const cv::Mat& image = input_image(frame, InputDepth::Bits8);
    cv::Mat descriptors;
    if (!keypoints.empty()) {
      try {
        brisk_->compute(image, keypoints, descriptors);
      } catch (const cv::Exception& e) {
        throw Error(std::string("descriptor 'brisk': OpenCV failed: ") + e.what());
      }
    }
    // Every keypoint may be dropped: keep the shape so matchers see 64 bytes.
    if (descriptors.empty()) return cv::Mat(0, kBriskDescriptorBytes, CV_8UC1);
    return descriptors;
  }
  DescriptorNorm norm() const override { return DescriptorNorm::Hamming; }
  InputDepth input_depth() const override { return InputDepth::Bits8; }

 private:
  // Created once (plugins/common/brisk_factory.h explains why).
  cv::Ptr<cv::BRISK> brisk_;
};

const Registrar<Descriptor> kRegisterBrisk({
    "brisk",
    "BRISK binary descriptor, 64 bytes, Hamming (OpenCV)",
    {
        {"threshold", 1, "detector threshold (thesis 1.0): recorded, no effect on descriptors", 0.0, 255.0},
        {"octaves", 3, "detector octaves: recorded, no effect on descriptors", 0.0, 8.0},
        {"patternScale", 1.0, "scale of the sampling pattern", 0.1, 10.0},
    },
    [](const Json& p) { return std::make_unique<BriskDescriptor>(p); },
});

}  // namespace
}  // namespace firebot
