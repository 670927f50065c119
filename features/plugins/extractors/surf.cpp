// SURF Fast-Hessian detector (Bay et al., CVIU 2008), our own implementation
// (features/plugins/common/surf_core.h): Debian's OpenCV has no xfeatures2d.
// Thesis settings (sec. 4.4.1): hessianThreshold = 5.0, nOctaves = 4,
// nOctaveLayers = 3, on the scale of OpenCV-contrib's SURF (box responses of
// an image in 0..255 units). With depth "16" it runs directly on the raw
// 16-bit image, converted to the same units (value * 255 / 65535): a thermal
// image that spans only part of the 16-bit range gives proportionally weaker
// responses, so lower hessianThreshold by the square of that fraction to get
// as many blobs as on its AGC'd 8-bit view.
// Each keypoint gets its SURF orientation (angle in degrees) unless upright,
// the sign of the Laplacian in class_id and its octave. The "surf"
// descriptor can reuse that angle (its reuseOrientation), so the
// orientation is computed once per keypoint, and through detect_and_describe
// the integral image, so it is built once per image.

#include "features/features.h"
#include "core/registry.h"
#include "features/plugins/common/surf_core.h"

namespace firebot {
namespace {

class SurfExtractor final : public Extractor {
 public:
  explicit SurfExtractor(const Json& p)
      : upright_(p["upright"].get<bool>()),
        depth_(p["depth"].get<std::string>() == "16" ? InputDepth::Bits16 : InputDepth::Bits8) {
    params_.hessian_threshold = p["hessianThreshold"].get<double>();
    params_.octaves = p["nOctaves"].get<int>();
    params_.octave_layers = p["nOctaveLayers"].get<int>();
  }

  std::vector<cv::KeyPoint> detect_keypoints(const Frame& frame, DetectionScratch& scratch) const override {
    const cv::Mat& image = input_image(frame, depth_);
    const auto integral = std::make_shared<const surf::IntegralImage>(image);
    // Left for the "surf" descriptor (detect_and_describe).
    scratch = surf::IntegralScratch{image.data, image.size(), image.type(), integral};
    std::vector<cv::KeyPoint> keypoints = surf::detect_fast_hessian(*integral, params_, detection_mask(frame));
    for (const std::size_t k : surf::top_to_bottom_order(keypoints))
      keypoints[k].angle = upright_ ? 0.f : surf::dominant_orientation(*integral, keypoints[k]);
    return keypoints;
  }
  InputDepth input_depth() const override { return depth_; }
  double scale_factor() const override { return 2.0; }  // octave o: filters and sampling step 2^o

 private:
  surf::DetectorParams params_;
  bool upright_;
  InputDepth depth_;
};

const Registrar<Extractor> kRegisterSurfExtractor({
    "surf",
    "SURF Fast-Hessian blobs with orientation, 8-bit or raw 16-bit (own implementation)",
    {
        {"hessianThreshold", 5.0, "minimum det(H) of the box-filter Hessian, image in 0..255 units", 0.0, {}},
        {"nOctaves", 4, "number of octaves (filter sizes and sampling step double per octave)", 1.0, 8.0},
        {"nOctaveLayers", 3, "detection layers per octave (the octave has nOctaveLayers + 2 filters)", 1.0, 10.0},
        {"upright", false, "skip the orientation assignment (angle 0)"},
        {"depth", std::string("8"), "input image: 8 = img8, 16 = raw16", {}, {}, {"8", "16"}},
    },
    [](const Json& p) { return std::make_unique<SurfExtractor>(p); },
});

}  // namespace
}  // namespace firebot
