// SIFT descriptor (Lowe 2004), 128 floats, L2, OpenCV features2d, computed on
// the keypoints it is given.
// The thesis lists no descriptor settings for SIFT (sec. 4.4.1): its SIFT row
// ran detect-and-compute with the extractor settings. The descriptor is
// sampled in the Gaussian pyramid, whose blur depends on nOctaveLayers and
// sigma, so those two are parameters here with the extractor's thesis values.
// OpenCV reads the pyramid level from the keypoint's packed `octave` field
// (octave | layer << 8). Descriptors never read `octave` (features/features.h),
// so the code is recovered from the keypoint's size
// (features/plugins/common/sift_octave.h): exactly the detector's for SIFT keypoints
// found with the same sigma and nOctaveLayers, the level of matching blur for
// any other extractor's.
// Measured: identical to cv::SIFT::compute, and within 6 % (relative L2) of
// OpenCV's one-call detectAndCompute (see tests/test_opencv_plugins.cpp).

#include <opencv2/features2d.hpp>

#include "core/error.h"
#include "features/features.h"
#include "core/registry.h"
#include "features/plugins/common/opencv_compute.h"
#include "features/plugins/common/sift_octave.h"

namespace firebot {
namespace {

constexpr int kSiftDescriptorLength = 128;

class SiftDescriptor final : public Descriptor {
 public:
  explicit SiftDescriptor(const Json& p)
      : n_octave_layers_(p["nOctaveLayers"].get<int>()), sigma_(p["sigma"].get<double>()) {}

  cv::Mat describe(const Frame& frame, std::vector<cv::KeyPoint>& keypoints, std::vector<int>& kept,
                   const DetectionScratch&) const override {
    const cv::Mat& image = input_image(frame, InputDepth::Bits8);
    std::vector<int> octaves(keypoints.size());
    for (std::size_t i = 0; i < keypoints.size(); ++i) {
      octaves[i] = keypoints[i].octave;
      keypoints[i].octave = sift::packed_from_size(keypoints[i].size, sigma_, n_octave_layers_, image.size());
    }
    // nFeatures and the thresholds only affect detection; 0 / defaults here.
    const auto sift = cv::SIFT::create(0, n_octave_layers_, 0.04, 10.0, sigma_);
    cv::Mat descriptors = compute_with_opencv(*sift, image, keypoints, kept, "descriptor 'sift'");
    for (std::size_t i = 0; i < keypoints.size(); ++i) keypoints[i].octave = octaves[static_cast<std::size_t>(kept[i])];
    return descriptors;
  }
  DescriptorInfo info() const override { return {kSiftDescriptorLength, CV_32F, DescriptorNorm::L2}; }
  InputDepth input_depth() const override { return InputDepth::Bits8; }

 private:
  int n_octave_layers_;
  double sigma_;
};

const Registrar<Descriptor> kRegisterSiftDescriptor({
    "sift",
    "SIFT gradient-histogram descriptor, 128 floats, L2 (OpenCV)",
    {
        {"nOctaveLayers", 3, "scales per octave of the pyramid the descriptor is sampled in", 1.0, 16.0},
        {"sigma", 0.5, "blur of the first octave [px] (the thesis's SIFT setting)", 0.01, 10.0},
    },
    [](const Json& p) { return std::make_unique<SiftDescriptor>(p); },
});

}  // namespace
}  // namespace firebot
