// ORB keypoints: oriented FAST on a scale pyramid (Rublee et al. 2011),
// OpenCV features2d.
// Thesis settings (sec. 4.4.1): nFeatures = 1500, scaleFactor = 1.3, nlevels
// (left blank in the thesis), edgeThreshold = 1, firstLevel = 0, WTA_K = 4,
// scoreType = FAST, fastThreshold = 2.0. Choices made here:
// - nlevels = 8, OpenCV's default (the thesis does not give a value).
// - fastThreshold is an int in OpenCV: 2.
// - patchSize = 31 (OpenCV default): the patch over which the orientation
//   (intensity centroid) is measured.
// - edgeThreshold = 1 is kept as the thesis ran it. It is memory-safe in
//   OpenCV 4.6: ORB pads every pyramid level by max(edgeThreshold,
//   ceil(patchSize/2 * sqrt 2)) + 1 px with BORDER_REFLECT_101 and measures the
//   orientation in that padded buffer. Checked by experiment (see
//   tests/test_opencv_plugins.cpp): the angles of keypoints near the border are
//   exactly those computed on a reflect-101 padded copy of the image, i.e. near
//   the border the orientation comes partly from mirrored pixels. FAST itself
//   needs 3 px, so no keypoint is closer than 3 px to the border.
// - WTA_K does not change the keypoints (only ORB's own descriptor); it is
//   accepted so the thesis setting is recorded with the results. Our "orb"
//   descriptor plugin is a separate step fixed at WTA_K = 2 (plain Hamming),
//   because the matchers have no HAMMING2 norm; the thesis's ORB rows used
//   ORB's own descriptor with WTA_K = 4, so the "ORB" pipeline differs there.
// - scoreType FAST: ties in the integer FAST score are all kept by OpenCV's
//   retainBest, so a frame can give more than nFeatures keypoints (the thesis
//   reports ~1700-1800 for nFeatures = 1500).
// The pyramid masks are resized from frame.mask, so a keypoint found on a
// coarse level could land on a masked pixel of the full-resolution mask near
// its edge. On the test masks OpenCV 4.6 gave none, but the contract ("no
// keypoint where the mask is 0") is cheap to guarantee: keypoints are
// filtered against the full-resolution mask at the end.

#include <opencv2/features2d.hpp>

#include "core/error.h"
#include "features/features.h"
#include "core/registry.h"

namespace firebot {
namespace {

class OrbExtractor final : public Extractor {
 public:
  explicit OrbExtractor(const Json& p)
      : n_features_(p["nFeatures"].get<int>()),
        scale_factor_(p["scaleFactor"].get<double>()),
        n_levels_(p["nlevels"].get<int>()),
        edge_threshold_(p["edgeThreshold"].get<int>()),
        first_level_(p["firstLevel"].get<int>()),
        wta_k_(p["WTA_K"].get<int>()),
        score_type_(p["scoreType"].get<std::string>() == "HARRIS" ? cv::ORB::HARRIS_SCORE : cv::ORB::FAST_SCORE),
        patch_size_(p["patchSize"].get<int>()),
        fast_threshold_(p["fastThreshold"].get<int>()) {
    if (first_level_ >= n_levels_)
      throw ConfigError("extractor 'orb': firstLevel (" + std::to_string(first_level_) +
                        ") must be below nlevels (" + std::to_string(n_levels_) + ")");
  }

  std::vector<cv::KeyPoint> detect_keypoints(const Frame& frame, DetectionScratch&) const override {
    const cv::Mat& image = input_image(frame, InputDepth::Bits8);
    const cv::Mat mask = detection_mask(frame);
    std::vector<cv::KeyPoint> keypoints;
    try {
      const auto orb = cv::ORB::create(n_features_, static_cast<float>(scale_factor_), n_levels_, edge_threshold_,
                                       first_level_, wta_k_, score_type_, patch_size_, fast_threshold_);
      orb->detect(image, keypoints, mask);
    } catch (const cv::Exception& e) {
      throw Error(std::string("extractor 'orb': OpenCV failed: ") + e.what());
    }
    if (!mask.empty()) cv::KeyPointsFilter::runByPixelsMask(keypoints, mask);
    return keypoints;
  }
  InputDepth input_depth() const override { return InputDepth::Bits8; }
  double scale_factor() const override { return scale_factor_; }

 private:
  int n_features_;
  double scale_factor_;
  int n_levels_;
  int edge_threshold_;
  int first_level_;
  int wta_k_;
  cv::ORB::ScoreType score_type_;
  int patch_size_;
  int fast_threshold_;
};

const Registrar<Extractor> kRegisterOrbExtractor({
    "orb",
    "ORB oriented FAST corners on a scale pyramid, 8-bit image (OpenCV)",
    {
        {"nFeatures", 1500, "keypoints to keep, spread over the levels (FAST-score ties may add more)", 1.0, 1.0e6},
        {"scaleFactor", 1.3, "pyramid decimation ratio", 1.01, 4.0},
        {"nlevels", 8, "pyramid levels (thesis: not given; OpenCV default)", 1.0, 32.0},
        {"edgeThreshold", 1, "border without keypoints [px] (orientation uses mirrored pixels inside it)", 0.0, 255.0},
        {"firstLevel", 0, "pyramid level of the source image", 0.0, 31.0},
        {"WTA_K", 4, "points per BRIEF comparison of ORB's own descriptor: recorded, no effect on keypoints", 2.0, 4.0},
        {"scoreType", std::string("FAST"), "keypoint ranking score", {}, {}, {"FAST", "HARRIS"}},
        {"patchSize", 31, "side of the orientation patch [px]", 2.0, 255.0},
        {"fastThreshold", 2, "FAST intensity threshold", 0.0, 255.0},
    },
    [](const Json& p) { return std::make_unique<OrbExtractor>(p); },
});

}  // namespace
}  // namespace firebot
