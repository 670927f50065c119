// The NCC template tracker of the gradient method (thesis sec. 4.2, 5.3.1) as
// a Matcher: each left keypoint is tracked into the right image with
// track_ncc() (features/plugins/common/ncc.h): an 11x11 template on the Sobel
// amplitude image, searched over a 15x15 window of centres at the same
// position (the thesis: "search area of size 15x15 pixels along with a
// matching template of size 11x11"), accepted at NCC >= 0.7.
//
// Reading of the thesis: the search window is centred at the left keypoint's
// (x, y) in the right image, +-7 px in both directions; the rows above and
// below the epipolar line cover imperfect rectification, and the thesis notes
// that a close object's position can fall outside the window. maxDisparity
// (default 0 = thesis) widens the window along the row to x - maxDisparity - 7.
// "15x15" is read as the window of template centres, not the image region
// containing the templates (which would leave only +-2 px of search).
//
// Use track() (tracks() is true): it needs no right keypoints and returns the
// tracked positions as right keypoints, as the thesis's gradient method does.
// With predicted positions (SLAM: a map point's projection, the last
// disparity) the same window is placed around each prediction instead of the
// left position; the template is still the left one.
// match() exists for pipelines that detect in both images: a DMatch can only
// point at an existing right keypoint, so there a tracked point is
// matched to the nearest right keypoint within 1 px; if two left points claim
// the same right keypoint, the one with the higher NCC keeps it.
// knn() and match_ratio() are a ConfigError: the tracker compares image
// patches, not descriptors, so there is no distance to rank train rows by
// (an empty answer would read as "nothing matched" and hide the mistake).

#include <algorithm>
#include <cmath>
#include <map>
#include <string>

#include "core/error.h"
#include "features/features.h"
#include "core/registry.h"
#include "features/plugins/common/ncc.h"

namespace firebot {
namespace {

constexpr double kAttachRadius = 1.0;  // px between a tracked position and the right keypoint it is reported as

class NccMatcher final : public Matcher {
 public:
  explicit NccMatcher(const Json& p) {
    params_.template_size = p["templateSize"].get<int>();
    params_.search_size = p["searchSize"].get<int>();
    params_.max_disparity = p["maxDisparity"].get<int>();
    params_.min_ncc = p["minNcc"].get<double>();
    params_.depth = p["depth"].get<std::string>() == "16" ? InputDepth::Bits16 : InputDepth::Bits8;
    params_.image = p["image"].get<std::string>() == "intensity" ? NccImage::Intensity : NccImage::Gradient;
    if (params_.template_size % 2 == 0 || params_.search_size % 2 == 0)
      throw ConfigError("matcher 'ncc': templateSize and searchSize must be odd");
  }

  std::vector<cv::DMatch> match(const FeatureSet& left, const FeatureSet& right) const override {
    if (left.frame == nullptr || right.frame == nullptr)
      throw ConfigError("matcher 'ncc': both feature sets need their frame (the tracker reads the images)");
    if (left.keypoints.empty() || right.keypoints.empty()) return {};
    const std::vector<TrackedPoint> tracked = track_ncc(*left.frame, left.keypoints, *right.frame, params_);

    // Right keypoints bucketed by integer pixel, so the 1 px search is local.
    std::multimap<std::pair<int, int>, int> buckets;
    for (std::size_t j = 0; j < right.keypoints.size(); ++j) {
      const cv::Point2f& q = right.keypoints[j].pt;
      buckets.emplace(std::make_pair(static_cast<int>(std::floor(q.y)), static_cast<int>(std::floor(q.x))),
                      static_cast<int>(j));
    }
    std::map<int, cv::DMatch> by_right;  // right index -> best claim (highest NCC)
    std::map<int, double> claim_score;
    for (const TrackedPoint& t : tracked) {
      const int nearest = nearest_keypoint(t.position, right.keypoints, buckets);
      if (nearest < 0) continue;
      const auto existing = claim_score.find(nearest);
      if (existing != claim_score.end() && existing->second >= t.score) continue;
      claim_score[nearest] = t.score;
      // distance = 1 - NCC, so smaller is better as for descriptor distances.
      by_right[nearest] = cv::DMatch(t.index, nearest, static_cast<float>(1.0 - t.score));
    }
    std::vector<cv::DMatch> matches;
    for (const auto& [unused, m] : by_right) matches.push_back(m);
    std::sort(matches.begin(), matches.end(),
              [](const cv::DMatch& a, const cv::DMatch& b) { return a.queryIdx < b.queryIdx; });
    return matches;
  }

  bool tracks() const override { return true; }

  std::vector<std::vector<cv::DMatch>> knn(const FeatureSet&, const FeatureSet&, int,
                                           const MatchWindow&) const override {
    throw ConfigError(
        "matcher 'ncc' tracks image patches and has no descriptors to compare: call track() (or match() with "
        "right keypoints) instead of knn() or match_ratio()");
  }

  // The thesis's use (sec. 4.2): no right detection; each tracked position
  // becomes a right keypoint with the left keypoint's size and angle.
  std::vector<cv::DMatch> track(const FeatureSet& left, const Frame& right_frame,
                                std::vector<cv::KeyPoint>& right_keypoints,
                                const std::vector<cv::Point2f>& predicted) const override {
    if (left.frame == nullptr) throw ConfigError("matcher 'ncc': the left feature set needs its frame");
    if (!predicted.empty() && predicted.size() != left.keypoints.size())
      throw ConfigError("matcher 'ncc': one predicted position per left keypoint is needed (" +
                        std::to_string(left.keypoints.size()) + "), got " + std::to_string(predicted.size()));
    right_keypoints.clear();
    std::vector<cv::DMatch> matches;
    if (left.keypoints.empty()) return matches;
    for (const TrackedPoint& t : track_ncc(*left.frame, left.keypoints, right_frame, params_, predicted)) {
      cv::KeyPoint k = left.keypoints[static_cast<std::size_t>(t.index)];
      k.pt = t.position;
      k.response = static_cast<float>(t.score);
      matches.emplace_back(t.index, static_cast<int>(right_keypoints.size()), static_cast<float>(1.0 - t.score));
      right_keypoints.push_back(k);
    }
    return matches;
  }

 private:
  static int nearest_keypoint(const cv::Point2f& p, const std::vector<cv::KeyPoint>& keypoints,
                              const std::multimap<std::pair<int, int>, int>& buckets) {
    const int row = static_cast<int>(std::floor(p.y)), col = static_cast<int>(std::floor(p.x));
    int best = -1;
    double best_sq = 0.0;
    for (int y = row - 1; y <= row + 1; ++y) {
      for (int x = col - 1; x <= col + 1; ++x) {
        const auto range = buckets.equal_range({y, x});
        for (auto it = range.first; it != range.second; ++it) {
          const cv::Point2f d = keypoints[static_cast<std::size_t>(it->second)].pt - p;
          const double sq = static_cast<double>(d.x) * d.x + static_cast<double>(d.y) * d.y;
          if (sq > kAttachRadius * kAttachRadius) continue;
          if (best < 0 || sq < best_sq || (sq == best_sq && it->second < best)) {
            best_sq = sq;
            best = it->second;
          }
        }
      }
    }
    return best;
  }
  NccParams params_;
};

const Registrar<Matcher> kRegisterNcc({
    "ncc",
    "NCC template tracking along the epipolar line (gradient method, thesis sec. 4.2)",
    {
        {"templateSize", 11, "odd side of the template [px]", 3.0, 101.0},
        {"searchSize", 15, "odd side of the window of template centres searched [px]", 1.0, 201.0},
        {"maxDisparity", 0, "extra search to the left along the row [px]; 0 = thesis (window at the same x)", 0.0,
         1024.0},
        {"minNcc", 0.7, "minimum NCC of an accepted peak", -1.0, 1.0},
        {"depth", std::string("8"), "image the tracker reads: img8 or raw16", {}, {}, {"8", "16"}},
        {"image", std::string("gradient"), "correlate the Sobel amplitude (thesis) or the intensities", {}, {},
         {"gradient", "intensity"}},
    },
    [](const Json& p) { return std::make_unique<NccMatcher>(p); },
});

}  // namespace
}  // namespace firebot
