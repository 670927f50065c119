// BRIEF binary descriptor (Calonder, Lepetit, Strecha, Fua, ECCV 2010),
// written here (OpenCV 4.6 has it only in xfeatures2d). Thesis setting
// (sec. 4.4.1): descriptorSize = 64 bytes.
//
// - Smoothing: a 9x9 box (the sum over the box, exact: 16-bit integers for
//   8-bit input, float for 16-bit input) instead of the paper's 9x9 Gaussian with sigma = 2, as OpenCV's
//   BriefDescriptorExtractor does: the paper reports both give the same
//   recognition rates, and the box is cheaper.
// - Patch S = 48 px (OpenCV's choice); the test pairs follow the paper's G II
//   (isotropic Gaussian, sigma^2 = S^2/25), generated once by
//   binary::generate_brief_pattern (seed 2010) and shipped as the versioned
//   data file features/plugins/data/brief_pattern_v1.txt (512 pairs); 16 and 32 bytes
//   use its first 128 and 256 pairs (the pairs are drawn independently, so a
//   prefix is itself a G II pattern).
// - Not rotation or scale invariant: keypoint angle and size are ignored. The
//   keypoint is rounded to the nearest pixel; keypoints whose patch (plus the
//   box) leaves the image are dropped.
// - depth "16" runs the same on raw counts.

#include <algorithm>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "features/features.h"
#include "core/registry.h"
#include "features/plugins/common/binary_pattern.h"

namespace firebot {
namespace {

constexpr int kPatchSize = 48;
constexpr int kBoxSize = 9;
constexpr int kPatternVersion = 1;
constexpr const char* kShippedPattern = "brief_pattern_v1.txt";

std::vector<binary::PointPair> load_pairs(const std::string& configured_file, int needed) {
  const auto file = binary::pattern_path(configured_file, kShippedPattern);
  const binary::BinaryPattern pattern = binary::read_binary_pattern(file, "brief", kPatternVersion, 4);
  if (pattern.rows() < needed)
    throw DataError(file, std::to_string(pattern.rows()) + " pairs, descriptorSize needs " + std::to_string(needed));
  const int limit = kPatchSize / 2 - 1;
  std::vector<binary::PointPair> pairs;
  for (int row = 0; row < needed; ++row) {
    const binary::PointPair pair{pattern.at(row, 0), pattern.at(row, 1), pattern.at(row, 2), pattern.at(row, 3)};
    for (const int offset : {pair.x1, pair.y1, pair.x2, pair.y2})
      if (offset < -limit || offset > limit)
        throw DataError(file, "pair " + std::to_string(row) + " leaves the " + std::to_string(kPatchSize) + " px patch");
    pairs.push_back(pair);
  }
  return pairs;
}

class BriefDescriptor final : public Descriptor {
 public:
  explicit BriefDescriptor(const Json& p)
      : bytes_(checked_size(p["descriptorSize"].get<int>())),
        depth_(p["depth"].get<std::string>() == "16" ? InputDepth::Bits16 : InputDepth::Bits8),
        pairs_(load_pairs(p["patternFile"].get<std::string>(), bytes_ * 8)) {}

  cv::Mat describe(const Frame& frame, std::vector<cv::KeyPoint>& keypoints, std::vector<int>& kept_index,
                   const DetectionScratch&) const override {
    const cv::Mat& image = input_image(frame, depth_);
    detection_mask(frame);  // validates the mask; description itself ignores it
    // Box sums, exact in both types: 16-bit integers for 8-bit images (at most
    // 81 * 255), which halves the memory the tests read; float for 16-bit.
    cv::Mat smoothed;
    cv::boxFilter(image, smoothed, image.depth() == CV_8U ? CV_16U : CV_32F, cv::Size(kBoxSize, kBoxSize),
                  cv::Point(-1, -1), false, cv::BORDER_REPLICATE);
    const binary::PairOffsets offsets = binary::pair_offsets(pairs_, bytes_ * 8, smoothed.step1());

    // Every test point and its box must lie inside the image.
    const int border = kPatchSize / 2 - 1 + kBoxSize / 2;
    std::vector<cv::KeyPoint> kept;
    std::vector<cv::Point> centres;
    kept.reserve(keypoints.size());
    for (std::size_t i = 0; i < keypoints.size(); ++i) {
      const cv::KeyPoint& kp = keypoints[i];
      const cv::Point centre(cvRound(kp.pt.x), cvRound(kp.pt.y));
      if (centre.x < border || centre.y < border || centre.x >= image.cols - border ||
          centre.y >= image.rows - border)
        continue;
      kept.push_back(kp);
      kept_index.push_back(static_cast<int>(i));
      centres.push_back(centre);
    }
    // Described top to bottom, so that neighbouring keypoints find the rows
    // of the smoothed image in cache; row k stays keypoint k's.
    std::vector<std::size_t> order(kept.size());
    for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
      return centres[a].y != centres[b].y ? centres[a].y < centres[b].y : a < b;
    });
    cv::Mat descriptors(static_cast<int>(kept.size()), bytes_, CV_8UC1);
    for (const std::size_t k : order)
      binary::brief_tests(smoothed, centres[k], offsets, descriptors.ptr<std::uint8_t>(static_cast<int>(k)));
    keypoints = std::move(kept);
    return descriptors;
  }
  DescriptorInfo info() const override { return {bytes_, CV_8U, DescriptorNorm::Hamming}; }
  InputDepth input_depth() const override { return depth_; }

 private:
  static int checked_size(int bytes) {
    if (bytes != 16 && bytes != 32 && bytes != 64)
      throw ConfigError("descriptor 'brief': parameter 'descriptorSize' = " + std::to_string(bytes) +
                        " is not one of: 16, 32, 64");
    return bytes;
  }
  int bytes_;
  InputDepth depth_;
  std::vector<binary::PointPair> pairs_;
};

const Registrar<Descriptor> kRegisterBrief({
    "brief",
    "BRIEF binary descriptor, 16/32/64 bytes, 48 px patch, not rotation invariant",
    {
        {"descriptorSize", 64, "bytes per descriptor: 16, 32 or 64", 16.0, 64.0},
        {"depth", std::string("8"), "input image: 8-bit view or 16-bit raw counts", {}, {}, {"8", "16"}},
        {"patternFile", std::string(""), "test pairs file; empty = the shipped features/plugins/data/brief_pattern_v1.txt"},
    },
    [](const Json& p) { return std::make_unique<BriefDescriptor>(p); },
});

}  // namespace
}  // namespace firebot
