// SURF descriptor (Bay et al., CVIU 2008), our own implementation
// (plugins/common/surf_core.h). Thesis setting (sec. 4.4.1): extended = true
// (128-d). Like OpenCV's SURF::compute, the orientation is (re)computed from
// the image for every keypoint, whichever detector found it, and written to
// KeyPoint::angle (0 when upright). Keypoints whose centre lies outside the
// image or whose size is not positive are dropped; windows that stick out of
// the image are described from the part inside (clipped Haar wavelets).

#include "core/features.h"
#include "core/registry.h"
#include "plugins/common/surf_core.h"

namespace firebot {
namespace {

class SurfDescriptor final : public Descriptor {
 public:
  explicit SurfDescriptor(const Json& p)
      : extended_(p["extended"].get<bool>()),
        upright_(p["upright"].get<bool>()),
        depth_(p["depth"].get<std::string>() == "16" ? InputDepth::Bits16 : InputDepth::Bits8) {}

  cv::Mat compute(const Frame& frame, std::vector<cv::KeyPoint>& keypoints) const override {
    const surf::IntegralImage integral(input_image(frame, depth_));
    std::erase_if(keypoints, [&](const cv::KeyPoint& k) {
      return !(k.size > 0) || !(k.pt.x >= 0 && k.pt.y >= 0 && k.pt.x <= integral.width() - 1 &&
                                k.pt.y <= integral.height() - 1);
    });
    cv::Mat descriptors(static_cast<int>(keypoints.size()), surf::descriptor_length(extended_), CV_32F);
    for (std::size_t k = 0; k < keypoints.size(); ++k) {
      cv::KeyPoint& keypoint = keypoints[k];
      keypoint.angle = upright_ ? 0.f : surf::dominant_orientation(integral, keypoint);
      surf::describe(integral, keypoint, extended_, upright_, descriptors.ptr<float>(static_cast<int>(k)));
    }
    return descriptors;
  }
  DescriptorNorm norm() const override { return DescriptorNorm::L2; }
  InputDepth input_depth() const override { return depth_; }

 private:
  bool extended_;
  bool upright_;
  InputDepth depth_;
};

const Registrar<Descriptor> kRegisterSurf({
    "surf",
    "SURF float descriptor, 64-d or 128-d (extended), 8-bit or raw 16-bit (own implementation)",
    {
        {"extended", true, "128-d descriptor (sums split by sign) instead of 64-d"},
        {"upright", false, "no rotation invariance: describe along the image axes (angle 0)"},
        {"depth", std::string("8"), "input image: 8 = img8, 16 = raw16", {}, {}, {"8", "16"}},
    },
    [](const Json& p) { return std::make_unique<SurfDescriptor>(p); },
});

}  // namespace
}  // namespace firebot
