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
#include "features/features.h"
#include "core/registry.h"
#include "features/plugins/common/brisk_factory.h"
#include "features/plugins/common/opencv_compute.h"

namespace firebot {
namespace {

constexpr int kBriskDescriptorBytes = 64;

class BriskDescriptor final : public Descriptor {
 public:
  explicit BriskDescriptor(const Json& p)
      : brisk_(make_brisk("descriptor 'brisk'", p["threshold"].get<int>(), p["octaves"].get<int>(), p["patternScale"].get<double>())) {}

  cv::Mat describe(const Frame& frame, std::vector<cv::KeyPoint>& keypoints, std::vector<int>& kept,
                   const DetectionScratch&) const override {
    const cv::Mat& image = input_image(frame, InputDepth::Bits8);
    return compute_with_opencv(*brisk_, image, keypoints, kept, "descriptor 'brisk'");
  }
  DescriptorInfo info() const override { return {kBriskDescriptorBytes, CV_8U, DescriptorNorm::Hamming}; }
  InputDepth input_depth() const override { return InputDepth::Bits8; }

 private:
  // Created once (features/plugins/common/brisk_factory.h explains why).
  cv::Ptr<cv::BRISK> brisk_;
};

const Registrar<Descriptor> kRegisterBriskDescriptor({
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
