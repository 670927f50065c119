// Gradient-based features (thesis sec. 4.2, after KTIO, Khattak et al.):
// Sobel gradient amplitude, 32x32 blocks, per-block threshold globalOffset +
// block median, the block maximum first, then the other candidates in a
// seeded random order, each kept only outside the minDistance discs of the
// features already kept. Two registrations share the code:
//   gradient8  - on the 8-bit image,            globalOffset 15   (sec. 4.4.1)
//   gradient16 - on the raw 16-bit radiometric, globalOffset 1000 (sec. 4.4.1)
// How the thesis's text is read where it leaves room is documented at
// select_gradient_features() in features/plugins/common/gradient_common.h; in short:
// candidates are > (not >=) the threshold, the median is over the block's
// usable (unmasked) pixels, block maxima are placed strongest first, the rest
// are shuffled over the whole image ("equal chance"), and "within the disc"
// means closer than minDistance.

#include "features/features.h"
#include "core/registry.h"
#include "features/plugins/common/gradient_common.h"

namespace firebot {
namespace {

class GradientExtractor final : public Extractor {
 public:
  GradientExtractor(const Json& p, InputDepth depth) : depth_(depth) {
    params_.global_offset = p["globalOffset"].get<double>();
    params_.min_distance = p["minDistance"].get<double>();
    params_.block_size = p["blockSize"].get<int>();
    params_.seed = static_cast<std::uint32_t>(p["seed"].get<long long>());
  }

  std::vector<cv::KeyPoint> detect_keypoints(const Frame& frame, DetectionScratch&) const override {
    const cv::Mat& image = input_image(frame, depth_);
    const cv::Mat mask = detection_mask(frame);
    if (!mask.empty() && mask.size() != image.size())
      throw ConfigError("gradient: frame mask must be the size of the image");
    return select_gradient_features(gradient_magnitude(image), mask, params_);
  }
  InputDepth input_depth() const override { return depth_; }

 private:
  InputDepth depth_;
  GradientFeatureParams params_;
};

ParamSchema gradient_schema(double global_offset, double max_offset) {
  return {
      {"globalOffset", global_offset, "added to the block median of the Sobel amplitude to form the threshold", 0.0,
       max_offset},
      {"minDistance", 15.0, "radius of the exclusion disc around each accepted feature [px]", 0.0, 1000.0},
      {"blockSize", 32, "side of the blocks the thresholds are computed in [px]", 1.0, 4096.0},
      {"seed", 0, "seed of the random order of the non-maximum candidates", 0.0, 4294967295.0},
  };
}

const Registrar<Extractor> kRegisterGradient8({
    "gradient8",
    "gradient-based features on the 8-bit image (thesis sec. 4.2)",
    gradient_schema(15.0, 8.0 * 255.0 * 1.5),
    [](const Json& p) { return std::make_unique<GradientExtractor>(p, InputDepth::Bits8); },
});

const Registrar<Extractor> kRegisterGradient16({
    "gradient16",
    "gradient-based features on the raw 16-bit image (thesis sec. 4.2)",
    gradient_schema(1000.0, 8.0 * 65535.0 * 1.5),
    [](const Json& p) { return std::make_unique<GradientExtractor>(p, InputDepth::Bits16); },
});

}  // namespace
}  // namespace firebot
