// SIFT keypoints (Lowe 2004), OpenCV features2d.
// Thesis settings (sec. 4.4.1): nFeatures = 2500, nOctaveLayers = 3,
// contrastThreshold = 0.01, edgeThreshold = 3.0, sigma = 0.5.
//
// sigma = 0.5 is far below Lowe's 1.6. OpenCV assumes the input already has a
// blur of 0.5 and doubles the image first (blur 1.0), so it then blurs the
// first level by max(sqrt(sigma^2 - 1), 0.1) = 0.1: almost no smoothing, many
// small, noise-driven blobs. That is valid for OpenCV (no assertion) and is
// what the thesis ran, so we keep it.
// OpenCV's packed octave/layer code is turned into a plain level
// (features/plugins/common/sift_octave.h), 2^(1/nOctaveLayers) coarser per level, as
// features/features.h asks; the "sift" descriptor recovers OpenCV's code
// from the keypoint's size.

#include <cmath>
#include <opencv2/features2d.hpp>

#include "core/error.h"
#include "features/features.h"
#include "core/registry.h"
#include "features/plugins/common/sift_octave.h"

namespace firebot {
namespace {

class SiftExtractor final : public Extractor {
 public:
  explicit SiftExtractor(const Json& p)
      : n_features_(p["nFeatures"].get<int>()),
        n_octave_layers_(p["nOctaveLayers"].get<int>()),
        contrast_threshold_(p["contrastThreshold"].get<double>()),
        edge_threshold_(p["edgeThreshold"].get<double>()),
        sigma_(p["sigma"].get<double>()) {}

  std::vector<cv::KeyPoint> detect_keypoints(const Frame& frame, DetectionScratch&) const override {
    const cv::Mat& image = input_image(frame, InputDepth::Bits8);
    const cv::Mat mask = detection_mask(frame);
    std::vector<cv::KeyPoint> keypoints;
    try {
      const auto sift = cv::SIFT::create(n_features_, n_octave_layers_, contrast_threshold_, edge_threshold_, sigma_);
      sift->detect(image, keypoints, mask);
    } catch (const cv::Exception& e) {
      throw Error(std::string("extractor 'sift': OpenCV failed: ") + e.what());
    }
    for (cv::KeyPoint& kp : keypoints) kp.octave = sift::level_from_packed(kp.octave, n_octave_layers_);
    return keypoints;
  }
  InputDepth input_depth() const override { return InputDepth::Bits8; }
  double scale_factor() const override { return std::exp2(1.0 / n_octave_layers_); }

 private:
  int n_features_;
  int n_octave_layers_;
  double contrast_threshold_;
  double edge_threshold_;
  double sigma_;
};

const Registrar<Extractor> kRegisterSiftExtractor({
    "sift",
    "SIFT difference-of-Gaussian blobs on the 8-bit image (OpenCV)",
    {
        {"nFeatures", 2500, "keep the best n keypoints by contrast (0 = all)", 0.0, 1.0e6},
        {"nOctaveLayers", 3, "scales per octave", 1.0, 16.0},
        {"contrastThreshold", 0.01, "reject weak extrema (divided by nOctaveLayers in OpenCV)", 0.0, 1.0},
        {"edgeThreshold", 3.0, "reject edge-like extrema: ratio of principal curvatures", 1.0, 1000.0},
        {"sigma", 0.5, "blur of the first octave [px]", 0.01, 10.0},
    },
    [](const Json& p) { return std::make_unique<SiftExtractor>(p); },
});

}  // namespace
}  // namespace firebot
