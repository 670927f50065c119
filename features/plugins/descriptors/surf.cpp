// SURF descriptor (Bay et al., CVIU 2008), our own implementation
// (features/plugins/common/surf_core.h). Thesis setting (sec. 4.4.1): extended = true
// (128-d). Orientation (written to KeyPoint::angle, 0 when upright): by
// default (reuseOrientation = false) the SURF orientation is computed for
// every keypoint, as OpenCV's SURF::compute does, so keypoints of any
// detector are described the SURF way. With reuseOrientation = true a
// keypoint that already has an angle (>= 0) is described along it: meant for
// keypoints of our "surf" extractor (the same orientation from the same
// image), which saves computing it twice (the SURF pipeline of
// configs/thesis.json sets it). ORB, SIFT and BRISK keypoints carry angles of
// their own conventions (SIFT's runs the other way round), which is why it is
// not the default.
// Keypoints whose centre lies outside the image or whose size is not positive
// are dropped; windows that stick out of the image are described from the
// part inside (clipped Haar wavelets).

#include "features/features.h"
#include "core/registry.h"
#include "features/plugins/common/surf_core.h"

namespace firebot {
namespace {

class SurfDescriptor final : public Descriptor {
 public:
  explicit SurfDescriptor(const Json& p)
      : extended_(p["extended"].get<bool>()),
        upright_(p["upright"].get<bool>()),
        reuse_orientation_(p["reuseOrientation"].get<bool>()),
        depth_(p["depth"].get<std::string>() == "16" ? InputDepth::Bits16 : InputDepth::Bits8) {}

  cv::Mat describe(const Frame& frame, std::vector<cv::KeyPoint>& keypoints, std::vector<int>& kept,
                   const DetectionScratch& scratch) const override {
    const cv::Mat& image = input_image(frame, depth_);
    // The "surf" extractor's table when it has just detected on this image, else a new one.
    const auto* shared = std::any_cast<surf::IntegralScratch>(&scratch);
    const auto table = shared != nullptr && shared->built_from(image) ? shared->table
                                                                       : std::make_shared<const surf::IntegralImage>(image);
    const surf::IntegralImage& integral = *table;
    std::size_t out = 0;
    for (std::size_t i = 0; i < keypoints.size(); ++i) {
      const cv::KeyPoint& k = keypoints[i];
      if (!(k.size > 0) || !(k.pt.x >= 0 && k.pt.y >= 0 && k.pt.x <= integral.width() - 1 &&
                             k.pt.y <= integral.height() - 1))
        continue;
      keypoints[out++] = k;
      kept.push_back(static_cast<int>(i));
    }
    keypoints.resize(out);
    cv::Mat descriptors(static_cast<int>(keypoints.size()), surf::descriptor_length(extended_), CV_32F);
    for (const std::size_t k : surf::top_to_bottom_order(keypoints)) {
      cv::KeyPoint& keypoint = keypoints[k];
      if (upright_)
        keypoint.angle = 0.f;
      else if (!(reuse_orientation_ && keypoint.angle >= 0.f))
        keypoint.angle = surf::dominant_orientation(integral, keypoint);
      surf::describe(integral, keypoint, extended_, upright_, descriptors.ptr<float>(static_cast<int>(k)));
    }
    return descriptors;
  }
  DescriptorInfo info() const override { return {surf::descriptor_length(extended_), CV_32F, DescriptorNorm::L2}; }
  InputDepth input_depth() const override { return depth_; }

 private:
  bool extended_;
  bool upright_;
  bool reuse_orientation_;
  InputDepth depth_;
};

const Registrar<Descriptor> kRegisterSurfDescriptor({
    "surf",
    "SURF float descriptor, 64-d or 128-d (extended), 8-bit or raw 16-bit (own implementation)",
    {
        {"extended", true, "128-d descriptor (sums split by sign) instead of 64-d"},
        {"upright", false, "no rotation invariance: describe along the image axes (angle 0)"},
        {"reuseOrientation", false,
         "describe along the keypoint's angle when it has one (>= 0, e.g. from the surf extractor) instead of "
         "recomputing the SURF orientation"},
        {"depth", std::string("8"), "input image: 8 = img8, 16 = raw16", {}, {}, {"8", "16"}},
    },
    [](const Json& p) { return std::make_unique<SurfDescriptor>(p); },
});

}  // namespace
}  // namespace firebot
