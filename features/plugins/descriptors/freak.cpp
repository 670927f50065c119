// FREAK binary descriptor (Alahi, Ortiz, Vandergheynst, CVPR 2012), written
// here (OpenCV 4.6 has it only in xfeatures2d). Thesis settings (sec. 4.4.1):
// orientationNormalized = true, scaleNormalized = true, patternScale = 15.0;
// nOctaves = 4 as OpenCV.
//
// The 43-point retinal pattern, the receptive-field means and the orientation
// of eq. 3 are in features/plugins/common/freak_training.h (shared with the training
// tool). The 512 pairs (64 bytes) were selected by the paper's procedure with
// `firebot train-freak` and ship as the versioned data file
// features/plugins/data/freak_pairs_v1.txt (its header says what it was trained on).
// Keypoints whose pattern leaves the image, or that are larger than the
// largest pattern scale (2^nOctaves x the smallest), are dropped. The computed
// orientation replaces kp.angle (degrees) when orientationNormalized.

#include "core/error.h"
#include "features/features.h"
#include "core/registry.h"
#include "features/plugins/common/binary_pattern.h"
#include "features/plugins/common/freak_training.h"

namespace firebot {
namespace {

constexpr int kPairsVersion = 1;
constexpr const char* kShippedPairs = "freak_pairs_v1.txt";

std::vector<freak::PointIndexPair> load_pairs(const std::string& configured_file) {
  const auto file = binary::pattern_path(configured_file, kShippedPairs);
  const binary::BinaryPattern pattern = binary::read_binary_pattern(file, "freak", kPairsVersion, 2);
  if (pattern.rows() != freak::kDescriptorPairs)
    throw DataError(file, std::to_string(pattern.rows()) + " pairs, FREAK needs " +
                              std::to_string(freak::kDescriptorPairs));
  std::vector<freak::PointIndexPair> pairs;
  for (int row = 0; row < pattern.rows(); ++row) {
    const int a = pattern.at(row, 0), b = pattern.at(row, 1);
    if (a < 0 || b < 0 || a >= freak::kPoints || b >= freak::kPoints || a == b)
      throw DataError(file, "pair " + std::to_string(row) + " is not two different points of 0.." +
                                std::to_string(freak::kPoints - 1));
    pairs.emplace_back(a, b);
  }
  return pairs;
}

class FreakDescriptor final : public Descriptor {
 public:
  explicit FreakDescriptor(const Json& p)
      : depth_(p["depth"].get<std::string>() == "16" ? InputDepth::Bits16 : InputDepth::Bits8),
        pairs_(load_pairs(p["pairsFile"].get<std::string>())) {
    options_.pattern_scale = p["patternScale"].get<double>();
    options_.n_octaves = p["nOctaves"].get<int>();
    options_.scale_normalized = p["scaleNormalized"].get<bool>();
    options_.orientation_normalized = p["orientationNormalized"].get<bool>();
  }

  cv::Mat describe(const Frame& frame, std::vector<cv::KeyPoint>& keypoints, std::vector<int>& kept_index,
                   const DetectionScratch&) const override {
    const cv::Mat& image = input_image(frame, depth_);
    detection_mask(frame);  // validates the mask; description itself ignores it
    const freak::RetinaSampler sampler(image, options_);
    constexpr int bytes = freak::kDescriptorPairs / 8;
    cv::Mat descriptors(static_cast<int>(keypoints.size()), bytes, CV_8UC1);
    std::vector<cv::KeyPoint> kept;
    kept.reserve(keypoints.size());
    std::array<float, freak::kPoints> means{};
    for (std::size_t i = 0; i < keypoints.size(); ++i) {
      cv::KeyPoint kp = keypoints[i];
      if (!sampler.sample(kp, means)) continue;
      freak::freak_tests(means, pairs_, descriptors.ptr<std::uint8_t>(static_cast<int>(kept.size())));
      kept.push_back(kp);
      kept_index.push_back(static_cast<int>(i));
    }
    keypoints = std::move(kept);
    return descriptors.rowRange(0, static_cast<int>(keypoints.size())).clone();
  }
  DescriptorInfo info() const override { return {freak::kDescriptorPairs / 8, CV_8U, DescriptorNorm::Hamming}; }
  InputDepth input_depth() const override { return depth_; }

 private:
  InputDepth depth_;
  std::vector<freak::PointIndexPair> pairs_;
  freak::SamplingOptions options_;
};

const Registrar<Descriptor> kRegisterFreak({
    "freak",
    "FREAK binary descriptor, 64 bytes, 43-point retinal pattern, trained pairs",
    {
        {"orientationNormalized", true, "turn the pattern by the orientation of the paper's eq. 3"},
        {"scaleNormalized", true, "grow the pattern with the keypoint size"},
        {"patternScale", 15.0, "pattern size for the smallest keypoint (outer ring at 2/3 of it) [px]", 1.0, 200.0},
        {"nOctaves", 4, "octaves of pattern scales covered by scaleNormalized", 1.0, 8.0},
        {"depth", std::string("8"), "input image: 8-bit view or 16-bit raw counts", {}, {}, {"8", "16"}},
        {"pairsFile", std::string(""), "test pairs file; empty = the shipped features/plugins/data/freak_pairs_v1.txt"},
    },
    [](const Json& p) { return std::make_unique<FreakDescriptor>(p); },
});

}  // namespace
}  // namespace firebot
