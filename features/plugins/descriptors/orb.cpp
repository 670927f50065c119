// ORB descriptor (rotated BRIEF, Rublee et al. 2011), OpenCV features2d.
// Thesis setting (sec. 4.4.1): patchSize = 50. OpenCV requires the border in
// which it does not describe (edgeThreshold) to cover the patch, otherwise it
// reads outside the image; we therefore set edgeThreshold = patchSize, the
// nearest valid choice, and keypoints closer to the border are dropped.
// WTA_K stays 2: larger values need the HAMMING2 norm, which the matchers do
// not offer yet.
// Pyramid level: OpenCV describes a keypoint on the level its `octave` names,
// in a pyramid of its own scale factor. Keypoints may come from any extractor
// (features/features.h: descriptors never read `octave`), so the level is
// taken from the keypoint's size instead: the level whose scale is nearest to
// size / 31 px, 31 px being the size OpenCV's ORB gives its level-0
// keypoints. With the same scaleFactor as the "orb" extractor (1.3, the
// thesis setting) an ORB keypoint is described on the level it was found on.

#include <cmath>
#include <opencv2/features2d.hpp>

#include "core/error.h"
#include "core/registry.h"
#include "features/features.h"
#include "features/plugins/common/opencv_compute.h"

namespace firebot {
namespace {

constexpr int kOrbDescriptorBytes = 32;
constexpr float kLevelZeroSize = 31.f;

class OrbDescriptor final : public Descriptor {
 public:
  explicit OrbDescriptor(const Json& p)
      : patch_size_(p["patchSize"].get<int>()),
        scale_factor_(p["scaleFactor"].get<double>()),
        levels_(p["nlevels"].get<int>()) {}

  cv::Mat describe(const Frame& frame, std::vector<cv::KeyPoint>& keypoints, std::vector<int>& kept,
                   const DetectionScratch&) const override {
    const auto orb = cv::ORB::create(static_cast<int>(keypoints.size()) + 1, static_cast<float>(scale_factor_),
                                     levels_, patch_size_, 0, 2, cv::ORB::HARRIS_SCORE, patch_size_);
    std::vector<int> octaves(keypoints.size());
    for (std::size_t i = 0; i < keypoints.size(); ++i) {
      octaves[i] = keypoints[i].octave;
      keypoints[i].octave = level_of(keypoints[i].size);
    }
    cv::Mat descriptors =
        compute_with_opencv(*orb, input_image(frame, InputDepth::Bits8), keypoints, kept, "descriptor 'orb'");
    for (std::size_t i = 0; i < keypoints.size(); ++i) keypoints[i].octave = octaves[static_cast<std::size_t>(kept[i])];
    return descriptors;
  }
  DescriptorInfo info() const override { return {kOrbDescriptorBytes, CV_8U, DescriptorNorm::Hamming}; }
  InputDepth input_depth() const override { return InputDepth::Bits8; }

 private:
  int level_of(float size) const {
    if (!(size > kLevelZeroSize)) return 0;
    const double level = std::log(static_cast<double>(size / kLevelZeroSize)) / std::log(scale_factor_);
    return std::clamp(static_cast<int>(std::lround(level)), 0, levels_ - 1);
  }

  int patch_size_;
  double scale_factor_;
  int levels_;
};

const Registrar<Descriptor> kRegisterOrbDescriptor({
    "orb",
    "ORB binary descriptor, 32 bytes (OpenCV)",
    {
        {"patchSize", 50, "side of the square patch the pairs are drawn in [px]", 3.0, 255.0},
        {"scaleFactor", 1.3, "scale ratio of the pyramid the keypoints are described in (the orb extractor's)", 1.01,
         4.0},
        {"nlevels", 8, "levels of that pyramid: a keypoint's level is chosen from its size", 1.0, 32.0},
    },
    [](const Json& p) { return std::make_unique<OrbDescriptor>(p); },
});

}  // namespace
}  // namespace firebot
