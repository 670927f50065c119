// ORB descriptor (rotated BRIEF, Rublee et al. 2011), OpenCV features2d.
// Thesis setting (sec. 4.4.1): patchSize = 50. OpenCV requires the border in
// which it does not describe (edgeThreshold) to cover the patch, otherwise it
// reads outside the image; we therefore set edgeThreshold = patchSize, the
// nearest valid choice, and keypoints closer to the border are dropped.
// WTA_K stays 2: larger values need the HAMMING2 norm, which the matchers do
// not offer yet.

#include <opencv2/features2d.hpp>

#include "core/features.h"
#include "core/registry.h"

namespace firebot {
namespace {

class OrbDescriptor final : public Descriptor {
 public:
  explicit OrbDescriptor(const Json& p) : patch_size_(p["patchSize"].get<int>()) {}

  cv::Mat compute(const Frame& frame, std::vector<cv::KeyPoint>& keypoints) const override {
    const auto orb = cv::ORB::create(static_cast<int>(keypoints.size()) + 1, 1.2f, kLevels, patch_size_, 0, 2,
                                     cv::ORB::HARRIS_SCORE, patch_size_);
    // OpenCV reads keypoint.octave as a level of its own 1.2x pyramid and
    // builds as many levels as the largest value asks for. Other detectors
    // use the field differently (SIFT packs octave and layer into it), which
    // would make OpenCV build hundreds of levels: levels outside the pyramid
    // are described at full resolution instead.
    for (auto& kp : keypoints)
      if (kp.octave < 0 || kp.octave >= kLevels) kp.octave = 0;
    cv::Mat descriptors;
    orb->compute(input_image(frame, InputDepth::Bits8), keypoints, descriptors);
    return descriptors;
  }
  DescriptorNorm norm() const override { return DescriptorNorm::Hamming; }
  InputDepth input_depth() const override { return InputDepth::Bits8; }

 private:
  static constexpr int kLevels = 8;
  int patch_size_;
};

const Registrar<Descriptor> kRegisterOrb({
    "orb",
    "ORB binary descriptor, 32 bytes (OpenCV)",
    {
        {"patchSize", 50, "side of the square patch the pairs are drawn in [px]", 3.0, 255.0},
    },
    [](const Json& p) { return std::make_unique<OrbDescriptor>(p); },
});

}  // namespace
}  // namespace firebot
