// Brute-force matching with optional cross-check (the thesis protocol,
// sec. 4.4.2): Hamming for binary descriptors, L2 for float ones; the norm is
// taken from the descriptors themselves, never configured separately.

#include <opencv2/features2d.hpp>

#include "core/error.h"
#include "features/features.h"
#include "core/registry.h"
#include "features/hamming.h"
#include "features/l2_match.h"

namespace firebot {
namespace {

class BruteForceMatcher final : public Matcher {
 public:
  explicit BruteForceMatcher(const Json& p) : cross_check_(p["crossCheck"].get<bool>()) {}

  std::vector<cv::DMatch> match(const FeatureSet& left, const FeatureSet& right) const override {
    if (left.descriptors.empty() || right.descriptors.empty()) return {};
    if (left.norm != right.norm || left.descriptors.type() != right.descriptors.type() ||
        left.descriptors.cols != right.descriptors.cols)
      throw ConfigError("bruteforce matcher: left and right descriptors differ in type, size or norm");
    // Binary descriptors: our popcount matcher, same matches as
    // cv::BFMatcher(NORM_HAMMING) but about 10x faster (bench_binary).
    if (left.norm == DescriptorNorm::Hamming)
      return binary::match_hamming(left.descriptors, right.descriptors, cross_check_);
    // Float descriptors: our blocked L2 matcher, same matches as
    // cv::BFMatcher(NORM_L2) but several times faster (bench_plugins).
    if (left.descriptors.type() == CV_32FC1) return l2::match_l2(left.descriptors, right.descriptors, cross_check_);
    cv::BFMatcher matcher(cv::NORM_L2, cross_check_);
    std::vector<cv::DMatch> matches;
    matcher.match(left.descriptors, right.descriptors, matches);
    return matches;
  }

 private:
  bool cross_check_;
};

const Registrar<Matcher> kRegisterBruteForce({
    "bruteforce",
    "brute-force nearest neighbour, Hamming or L2 from the descriptor",
    {{"crossCheck", true, "keep a match only if it is the best in both directions"}},
    [](const Json& p) { return std::make_unique<BruteForceMatcher>(p); },
});

}  // namespace
}  // namespace firebot
