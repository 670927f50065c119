// SIFT descriptor (Lowe 2004), 128 floats, L2, OpenCV features2d, computed on
// the keypoints it is given.
// The thesis lists no descriptor settings for SIFT (sec. 4.4.1): its SIFT row
// ran detect-and-compute with the extractor settings. The descriptor is
// sampled in the Gaussian pyramid, whose blur depends on nOctaveLayers and
// sigma, so those two are parameters here with the extractor's thesis values.
// OpenCV reads the pyramid level from the keypoint's packed `octave` field
// (octave | layer << 8). Keypoints of other detectors: octave 0 (GFTT, FAST)
// is described on the full-resolution octave at the keypoint's size; a small
// level number (ORB's, SURF's) is read as a SIFT octave, i.e. described on
// that coarser octave (geometry stays right, blur grows); a code that decodes
// to no valid octave makes OpenCV assert, which becomes a firebot::Error.
// Measured: identical to cv::SIFT::compute, and within 6 % (relative L2) of
// OpenCV's one-call detectAndCompute (see tests/test_opencv_plugins.cpp).

#include <opencv2/features2d.hpp>

#include "core/error.h"
#include "core/features.h"
#include "core/registry.h"

namespace firebot {
namespace {

constexpr int kSiftDescriptorLength = 128;

class SiftDescriptor final : public Descriptor {
 public:
  explicit SiftDescriptor(const Json& p)
      : n_octave_layers_(p["nOctaveLayers"].get<int>()), sigma_(p["sigma"].get<double>()) {}

  cv::Mat compute(const Frame& frame, std::vector<cv::KeyPoint>& keypoints) const override {
    const cv::Mat& image = input_image(frame, InputDepth::Bits8);
    if (keypoints.empty()) return cv::Mat(0, kSiftDescriptorLength, CV_32FC1);
    cv::Mat descriptors;
    try {
      // nFeatures and the thresholds only affect detection; 0 / defaults here.
      const auto sift = cv::SIFT::create(0, n_octave_layers_, 0.04, 10.0, sigma_);
      sift->compute(image, keypoints, descriptors);
    } catch (const cv::Exception& e) {
      throw Error(std::string("descriptor 'sift': OpenCV failed: ") + e.what());
    }
    return descriptors;
  }
  DescriptorNorm norm() const override { return DescriptorNorm::L2; }
  InputDepth input_depth() const override { return InputDepth::Bits8; }

 private:
  int n_octave_layers_;
  double sigma_;
};

const Registrar<Descriptor> kRegisterSift({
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
