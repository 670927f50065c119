// The Matcher interface's promises (features/features.h) checked for every
// registered matcher with its default parameters, so that a new matcher is
// covered without editing this file:
//   - knn (k = 1, 2, 3 and all) and match_ratio equal references written here
//     with cv::norm, without restrictions and with candidate masks, search
//     windows and both;
//   - the matcher's own restriction applies to knn too. It is probed through
//     match() alone: two keypoints with identical descriptors, alone in their
//     sets, are matched exactly when the matcher allows that pair. knn must
//     then equal the reference restricted to the probed pairs;
//   - bad input is a ConfigError;
//   - tracking matchers: track() from predicted positions recovers a known
//     image shift; knn refuses (ConfigError) or finds nothing.
// Float descriptors hold small integers: every summation order then gives the
// same squared distance, so exact distance ties are real (the tie rule is
// tested) and near-ties that rounding could flip do not occur.

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <opencv2/imgproc.hpp>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/registry.h"
#include "features/features.h"
#include "tests/feature_fixtures.h"

using namespace firebot;
using namespace firebot::testing;

namespace {

constexpr int kBinaryBytes = 32;
constexpr int kFloatLength = 64;

// Keypoints of a stereo pair and, per query keypoint, the train keypoint it
// truly corresponds to (-1: none).
struct Layout {
  std::vector<cv::KeyPoint> query, train;
  std::vector<int> partner;
  std::vector<int> twin;  // train keypoint with the query's exact descriptor outside any stereo band, or -1
};

// Every pair of a rectified stereo band: all keypoints within 1.5 rows, every
// query keypoint 10 to 85 px right of every train keypoint. Partners sit at a
// disparity of 35 to 60 px.
Layout band_layout(unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> qx(165.f, 190.f), y(100.f, 101.5f), disparity(35.f, 60.f), tx(105.f, 155.f);
  Layout l;
  const int queries = 40, partners = 30, extras = 30;
  for (int i = 0; i < queries; ++i) l.query.emplace_back(cv::Point2f(qx(rng), y(rng)), 7.f);
  std::vector<cv::KeyPoint> train;
  for (int i = 0; i < partners; ++i) {
    const cv::Point2f p = l.query[static_cast<std::size_t>(i)].pt;
    train.emplace_back(cv::Point2f(p.x - disparity(rng), y(rng)), 7.f);
  }
  for (int i = 0; i < extras; ++i) train.emplace_back(cv::Point2f(tx(rng), y(rng)), 7.f);
  // Shuffled, so that a partner's index tells nothing.
  std::vector<int> order(train.size());
  std::iota(order.begin(), order.end(), 0);
  std::shuffle(order.begin(), order.end(), rng);
  l.train.resize(train.size());
  std::vector<int> where(train.size());
  for (std::size_t j = 0; j < order.size(); ++j) {
    l.train[j] = train[static_cast<std::size_t>(order[j])];
    where[static_cast<std::size_t>(order[j])] = static_cast<int>(j);
  }
  l.partner.assign(queries, -1);
  l.twin.assign(queries, -1);
  for (int i = 0; i < partners; ++i) l.partner[static_cast<std::size_t>(i)] = where[static_cast<std::size_t>(i)];
  return l;
}

// A whole image of keypoints: partners at a disparity of 5 to 100 px within
// 1.5 rows, unrelated train keypoints anywhere, and "twins" with the query's
// exact descriptor off its row or at a negative disparity, where a stereo
// matcher's own restriction must keep them out; one train keypoint has a
// NaN position.
Layout image_layout(unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> qx(140.f, 600.f), qy(20.f, 490.f), disparity(5.f, 100.f), dy(-1.5f, 1.5f),
      ax(0.f, 640.f), ay(0.f, 512.f);
  Layout l;
  const int queries = 40, partners = 30, twins = 20, extras = 60;
  for (int i = 0; i < queries; ++i) l.query.emplace_back(cv::Point2f(qx(rng), qy(rng)), 7.f);
  l.partner.assign(queries, -1);
  l.twin.assign(queries, -1);
  for (int i = 0; i < partners; ++i) {
    const cv::Point2f p = l.query[static_cast<std::size_t>(i)].pt;
    l.partner[static_cast<std::size_t>(i)] = static_cast<int>(l.train.size());
    l.train.emplace_back(cv::Point2f(p.x - disparity(rng), p.y + dy(rng)), 7.f);
  }
  for (int i = 0; i < twins; ++i) {
    const int q = 10 + i;  // half of them also have a partner
    const cv::Point2f p = l.query[static_cast<std::size_t>(q)].pt;
    l.twin[static_cast<std::size_t>(q)] = static_cast<int>(l.train.size());
    const cv::Point2f off = i % 2 == 0 ? cv::Point2f(-disparity(rng), 25.f) : cv::Point2f(20.f, 0.f);
    l.train.emplace_back(p + off, 7.f);
  }
  for (int i = 0; i < extras; ++i) l.train.emplace_back(cv::Point2f(ax(rng), ay(rng)), 7.f);
  // A broken position lies within no window and no band, and must not upset the search.
  l.train.emplace_back(cv::Point2f(std::numeric_limits<float>::quiet_NaN(), 200.f), 7.f);
  return l;
}

// Descriptors for a layout: random rows; a partner is its query's row slightly
// changed, a twin its exact copy; the last train row repeats the first, so
// every query meets exact distance ties. Float rows: small integers, and with
// `with_nan` one train row holding a NaN (such pairs are never returned).
std::pair<cv::Mat, cv::Mat> descriptors(const Layout& l, DescriptorNorm norm, unsigned seed, bool with_nan) {
  std::mt19937 rng(seed);
  const int q_rows = static_cast<int>(l.query.size()), t_rows = static_cast<int>(l.train.size());
  cv::Mat query, train;
  if (norm == DescriptorNorm::Hamming) {
    std::uniform_int_distribution<int> byte(0, 255), bit(0, 8 * kBinaryBytes - 1), flips(4, 40);
    query.create(q_rows, kBinaryBytes, CV_8UC1);
    train.create(t_rows, kBinaryBytes, CV_8UC1);
    for (auto it = query.begin<std::uint8_t>(); it != query.end<std::uint8_t>(); ++it)
      *it = static_cast<std::uint8_t>(byte(rng));
    for (auto it = train.begin<std::uint8_t>(); it != train.end<std::uint8_t>(); ++it)
      *it = static_cast<std::uint8_t>(byte(rng));
    for (int q = 0; q < q_rows; ++q) {
      if (const int p = l.partner[static_cast<std::size_t>(q)]; p >= 0) {
        query.row(q).copyTo(train.row(p));
        for (int f = flips(rng); f > 0; --f) {
          const int b = bit(rng);
          train.at<std::uint8_t>(p, b / 8) ^= static_cast<std::uint8_t>(1u << (b % 8));
        }
      }
      if (const int t = l.twin[static_cast<std::size_t>(q)]; t >= 0) query.row(q).copyTo(train.row(t));
    }
  } else {
    std::uniform_int_distribution<int> value(-3, 3), dim(0, kFloatLength - 1), changes(1, 30);
    query.create(q_rows, kFloatLength, CV_32FC1);
    train.create(t_rows, kFloatLength, CV_32FC1);
    for (auto it = query.begin<float>(); it != query.end<float>(); ++it) *it = static_cast<float>(value(rng));
    for (auto it = train.begin<float>(); it != train.end<float>(); ++it) *it = static_cast<float>(value(rng));
    for (int q = 0; q < q_rows; ++q) {
      if (const int p = l.partner[static_cast<std::size_t>(q)]; p >= 0) {
        query.row(q).copyTo(train.row(p));
        for (int c = changes(rng); c > 0; --c) train.at<float>(p, dim(rng)) += static_cast<float>(value(rng));
      }
      if (const int t = l.twin[static_cast<std::size_t>(q)]; t >= 0) query.row(q).copyTo(train.row(t));
    }
    if (with_nan) train.at<float>(t_rows / 2, 5) = std::numeric_limits<float>::quiet_NaN();
  }
  train.row(0).copyTo(train.row(t_rows - 1));
  return {query, train};
}

FeatureSet feature_set(const std::vector<cv::KeyPoint>& keypoints, const cv::Mat& descriptors, DescriptorNorm norm) {
  FeatureSet set;
  set.keypoints = keypoints;
  set.descriptors = descriptors;
  set.norm = norm;
  return set;
}

// Which pairs the matcher's own restriction allows (CV_8UC1, query x train),
// probed with match() on one keypoint per side and identical descriptors.
cv::Mat own_restriction(const Matcher& matcher, const Layout& l) {
  cv::Mat allowed(static_cast<int>(l.query.size()), static_cast<int>(l.train.size()), CV_8UC1);
  const cv::Mat same(1, kBinaryBytes, CV_8UC1, cv::Scalar(0x5a));
  for (int q = 0; q < allowed.rows; ++q)
    for (int t = 0; t < allowed.cols; ++t) {
      const FeatureSet a = feature_set({l.query[static_cast<std::size_t>(q)]}, same, DescriptorNorm::Hamming);
      const FeatureSet b = feature_set({l.train[static_cast<std::size_t>(t)]}, same, DescriptorNorm::Hamming);
      allowed.at<std::uint8_t>(q, t) = matcher.match(a, b).size() == 1 ? 1 : 0;
    }
  return allowed;
}

struct Neighbour {
  int train = -1;
  double distance = 0.0;
};

// The reference: per query, every allowed train row with a finite distance,
// nearest first, ties by train index.
template <class Allowed>
std::vector<std::vector<Neighbour>> reference(const cv::Mat& query, const cv::Mat& train, DescriptorNorm norm,
                                              Allowed&& allowed) {
  const int cv_norm = norm == DescriptorNorm::Hamming ? cv::NORM_HAMMING : cv::NORM_L2;
  std::vector<std::vector<Neighbour>> all(static_cast<std::size_t>(query.rows));
  for (int q = 0; q < query.rows; ++q) {
    auto& row = all[static_cast<std::size_t>(q)];
    for (int t = 0; t < train.rows; ++t) {
      if (!allowed(q, t)) continue;
      const double d = cv::norm(query.row(q), train.row(t), cv_norm);
      if (std::isfinite(d)) row.push_back({t, d});
    }
    std::sort(row.begin(), row.end(), [](const Neighbour& a, const Neighbour& b) {
      return a.distance != b.distance ? a.distance < b.distance : a.train < b.train;
    });
  }
  return all;
}

// The first difference between knn's answer and the reference's first k, or "".
std::string knn_difference(const std::vector<std::vector<cv::DMatch>>& got,
                           const std::vector<std::vector<Neighbour>>& expected, int k) {
  std::ostringstream out;
  if (got.size() != expected.size()) {
    out << got.size() << " rows instead of " << expected.size();
    return out.str();
  }
  for (std::size_t q = 0; q < got.size(); ++q) {
    const std::size_t n = std::min(expected[q].size(), static_cast<std::size_t>(k));
    if (got[q].size() != n) {
      out << "query " << q << ": " << got[q].size() << " neighbours instead of " << n;
      return out.str();
    }
    for (std::size_t i = 0; i < n; ++i) {
      const cv::DMatch& m = got[q][i];
      const Neighbour& e = expected[q][i];
      if (m.queryIdx != static_cast<int>(q) || m.trainIdx != e.train ||
          std::abs(m.distance - e.distance) > 1e-5 * std::max(1.0, e.distance)) {
        out << "query " << q << ", neighbour " << i << ": (" << m.queryIdx << ", " << m.trainIdx << ", " << m.distance
            << ") instead of (" << q << ", " << e.train << ", " << e.distance << ")";
        return out.str();
      }
    }
  }
  return "";
}

// The first difference between match_ratio's answer and Lowe's test on the
// reference, or "". A query whose nearest distance lies within rounding of
// ratio x the second may go either way.
std::string ratio_difference(std::vector<cv::DMatch> got, const std::vector<std::vector<Neighbour>>& expected,
                             double ratio) {
  std::sort(got.begin(), got.end(), [](const cv::DMatch& a, const cv::DMatch& b) { return a.queryIdx < b.queryIdx; });
  std::ostringstream out;
  std::size_t next = 0;
  for (std::size_t q = 0; q < expected.size(); ++q) {
    const auto& e = expected[q];
    const bool here = next < got.size() && got[next].queryIdx == static_cast<int>(q);
    bool keep = false, either = false;
    if (e.size() == 1) keep = true;
    if (e.size() >= 2) {
      keep = e[0].distance < ratio * e[1].distance;
      either = std::abs(e[0].distance - ratio * e[1].distance) <= 1e-6 * e[1].distance;
    }
    if (here && (got[next].trainIdx != e.at(0).train || got[next].distance != Approx(e[0].distance).epsilon(1e-5))) {
      out << "query " << q << " kept train " << got[next].trainIdx << " instead of " << e[0].train;
      return out.str();
    }
    if (!either && here != keep) {
      out << "query " << q << (keep ? " should be kept" : " should be dropped");
      return out.str();
    }
    if (here) ++next;
  }
  if (next != got.size()) return "matches left over (unknown or repeated query rows)";
  return "";
}

cv::Mat random_mask(int rows, int cols, unsigned seed) {
  std::mt19937 rng(seed);
  std::bernoulli_distribution keep(0.6);
  cv::Mat mask(rows, cols, CV_8UC1);
  for (auto it = mask.begin<std::uint8_t>(); it != mask.end<std::uint8_t>(); ++it)
    *it = keep(rng) ? static_cast<std::uint8_t>(1 + rng() % 255) : 0;  // any nonzero value allows
  return mask;
}

// Where each query is expected: near its partner (a rough prediction), else
// somewhere; one query without a finite prediction and one predicted far
// outside the image, which therefore have no candidates.
std::vector<cv::Point2f> predictions(const Layout& l, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> noise(-3.f, 3.f), ax(0.f, 640.f), ay(0.f, 512.f);
  std::vector<cv::Point2f> predicted;
  for (std::size_t q = 0; q < l.query.size(); ++q) {
    const int p = l.partner[q];
    predicted.push_back(p >= 0 ? l.train[static_cast<std::size_t>(p)].pt + cv::Point2f(noise(rng), noise(rng))
                               : cv::Point2f(ax(rng), ay(rng)));
  }
  predicted[3] = cv::Point2f(std::numeric_limits<float>::quiet_NaN(), 100.f);
  predicted[4] = cv::Point2f(1e7f, -1e7f);
  return predicted;
}

bool in_window(const cv::Point2f& train, const cv::Point2f& predicted, float radius) {
  const double dx = static_cast<double>(train.x) - predicted.x, dy = static_cast<double>(train.y) - predicted.y;
  return dx * dx + dy * dy <= static_cast<double>(radius) * radius;  // false for NaN
}

std::vector<std::string> descriptor_matchers() {
  std::vector<std::string> names;
  for (const auto& [name, entry] : Registry<Matcher>::instance().entries())
    if (!Registry<Matcher>::instance().create(entry.name)->tracks()) names.push_back(name);
  return names;
}

// Every check of knn and match_ratio for one matcher, layout and norm.
// `all_allowed`: the layout lies inside every matcher's stereo band, so the
// probe must allow every pair (the comparisons are then unrestricted).
void check_knn_contract(const Matcher& matcher, const Layout& l, DescriptorNorm norm, bool all_allowed, unsigned seed) {
  const auto [query_desc, train_desc] = descriptors(l, norm, seed, !all_allowed);
  const FeatureSet query = feature_set(l.query, query_desc, norm);
  const FeatureSet train = feature_set(l.train, train_desc, norm);
  const cv::Mat own = own_restriction(matcher, l);
  if (all_allowed) REQUIRE(cv::countNonZero(own) == own.rows * own.cols);
  const cv::Mat mask = random_mask(own.rows, own.cols, seed + 1);
  const std::vector<cv::Point2f> predicted = predictions(l, seed + 2);
  const double ratio = 0.8;

  struct Case {
    std::string name;
    MatchWindow window;
  };
  std::vector<Case> cases;
  cases.push_back({"no window", {}});
  cases.push_back({"candidate mask", {mask, {}, 0.f}});
  for (const float radius : {0.75f, 20.f, 1000.f})
    cases.push_back({"predicted, radius " + std::to_string(radius), {cv::Mat(), predicted, radius}});
  cases.push_back({"candidate mask and predicted, radius 20", {mask, predicted, 20.f}});

  for (const Case& c : cases) {
    INFO("window: " << c.name);
    const MatchWindow& w = c.window;
    const auto expected = reference(query_desc, train_desc, norm, [&](int q, int t) {
      if (own.at<std::uint8_t>(q, t) == 0) return false;
      if (!w.candidates.empty() && w.candidates.at<std::uint8_t>(q, t) == 0) return false;
      if (!w.predicted.empty() &&
          !in_window(l.train[static_cast<std::size_t>(t)].pt, w.predicted[static_cast<std::size_t>(q)], w.radius_px))
        return false;
      return true;
    });
    // Not vacuous: on the band many queries have several candidates (the
    // order and the ratio test matter), and a window leaves some out.
    std::size_t with_two = 0, total = 0;
    for (const auto& row : expected) {
      with_two += row.size() >= 2 ? 1 : 0;
      total += row.size();
    }
    if (all_allowed && w.radius_px != 0.75f) CHECK(with_two >= 10);
    if (!w.predicted.empty() || !w.candidates.empty())
      CHECK(total < static_cast<std::size_t>(query_desc.rows) * static_cast<std::size_t>(train_desc.rows));

    // Compared with "" rather than .empty(), so that a failure prints the difference.
    for (const int k : {1, 2, 3, train_desc.rows + 5}) {
      INFO("k = " << k);
      CHECK(knn_difference(matcher.knn(query, train, k, w), expected, k) == "");
    }
    CHECK(ratio_difference(matcher.match_ratio(query, train, ratio, w), expected, ratio) == "");
    if (!w.predicted.empty()) {
      // The two queries without a usable prediction have no candidates at all.
      const auto knn = matcher.knn(query, train, 3, w);
      CHECK(knn[3].empty());
      CHECK(knn[4].empty());
    }
  }
}

}  // namespace

TEST_CASE("Every descriptor matcher: knn and match_ratio equal the brute-force reference on a stereo band") {
  const auto names = descriptor_matchers();
  REQUIRE(!names.empty());
  for (const std::string& name : names) {
    const auto matcher = Registry<Matcher>::instance().create(name);
    for (const DescriptorNorm norm : {DescriptorNorm::Hamming, DescriptorNorm::L2}) {
      INFO("matcher " << name << ", " << to_string(norm) << " descriptors");
      check_knn_contract(*matcher, band_layout(11), norm, true, 100);
    }
  }
}

TEST_CASE("Every descriptor matcher: knn and match_ratio honour the matcher's own restriction") {
  for (const std::string& name : descriptor_matchers()) {
    const auto matcher = Registry<Matcher>::instance().create(name);
    for (const DescriptorNorm norm : {DescriptorNorm::Hamming, DescriptorNorm::L2}) {
      INFO("matcher " << name << ", " << to_string(norm) << " descriptors");
      check_knn_contract(*matcher, image_layout(12), norm, false, 200);
    }
  }
}

TEST_CASE("Every descriptor matcher: the probe of its own restriction agrees with match() on whole sets") {
  // Every pair match() returns on the full sets must be one the probe allows:
  // otherwise the probe would not describe the matcher's restriction.
  const Layout l = image_layout(13);
  for (const std::string& name : descriptor_matchers()) {
    INFO("matcher " << name);
    const auto matcher = Registry<Matcher>::instance().create(name);
    const auto [query_desc, train_desc] = descriptors(l, DescriptorNorm::Hamming, 300, false);
    const cv::Mat own = own_restriction(*matcher, l);
    const auto matches = matcher->match(feature_set(l.query, query_desc, DescriptorNorm::Hamming),
                                        feature_set(l.train, train_desc, DescriptorNorm::Hamming));
    CHECK(matches.size() >= 20);
    for (const cv::DMatch& m : matches) CHECK(own.at<std::uint8_t>(m.queryIdx, m.trainIdx) != 0);
  }
}

TEST_CASE("The epipolar matcher's knn keeps to its band (checked by hand)") {
  // The restriction probed above, for the one matcher whose band is known:
  // left keypoint (200, 100); right keypoints and Hamming distances:
  //   0: (190, 103)   0  - |dy| = 3 > 2
  //   1: (205, 100)   0  - disparity -5 < 0
  //   2: ( 60, 100)   0  - disparity 140 > 128
  //   3: (150, 101.5) 8  - in the band
  //   4: (120,  98)  16  - in the band
  const auto matcher = Registry<Matcher>::instance().create("epipolar");
  const cv::Mat left_desc = (cv::Mat_<std::uint8_t>(1, 2) << 0, 0);
  const cv::Mat right_desc = (cv::Mat_<std::uint8_t>(5, 2) << 0, 0, 0, 0, 0, 0, 255, 0, 255, 255);
  const FeatureSet left = feature_set({cv::KeyPoint(200, 100, 7)}, left_desc, DescriptorNorm::Hamming);
  const FeatureSet right = feature_set({cv::KeyPoint(190, 103, 7), cv::KeyPoint(205, 100, 7), cv::KeyPoint(60, 100, 7),
                                        cv::KeyPoint(150, 101.5f, 7), cv::KeyPoint(120, 98, 7)},
                                       right_desc, DescriptorNorm::Hamming);
  const auto knn = matcher->knn(left, right, 5);
  REQUIRE(knn.size() == 1);
  REQUIRE(knn[0].size() == 2);
  CHECK(knn[0][0].trainIdx == 3);
  CHECK(knn[0][0].distance == 8.0f);
  CHECK(knn[0][1].trainIdx == 4);
  CHECK(knn[0][1].distance == 16.0f);
  MatchWindow window;
  window.predicted = {cv::Point2f(122, 99)};
  window.radius_px = 3.f;
  const auto windowed = matcher->knn(left, right, 5, window);
  REQUIRE(windowed[0].size() == 1);
  CHECK(windowed[0][0].trainIdx == 4);
  const auto ratio = matcher->match_ratio(left, right, 0.6);  // 8 < 0.6 * 16
  REQUIRE(ratio.size() == 1);
  CHECK(ratio[0].trainIdx == 3);
}

TEST_CASE("Every descriptor matcher: knn on empty sets, and bad input is a ConfigError") {
  const Layout l = band_layout(14);
  const auto [binary_query, binary_train] = descriptors(l, DescriptorNorm::Hamming, 400, false);
  const auto [float_query, float_train] = descriptors(l, DescriptorNorm::L2, 401, false);
  const FeatureSet query = feature_set(l.query, binary_query, DescriptorNorm::Hamming);
  const FeatureSet train = feature_set(l.train, binary_train, DescriptorNorm::Hamming);
  const FeatureSet float_train_set = feature_set(l.train, float_train, DescriptorNorm::L2);
  const int q_rows = binary_query.rows, t_rows = binary_train.rows;
  for (const std::string& name : descriptor_matchers()) {
    INFO("matcher " << name);
    const auto matcher = Registry<Matcher>::instance().create(name);
    const auto none = matcher->knn(query, FeatureSet{}, 2);
    CHECK(none.size() == l.query.size());
    CHECK(std::all_of(none.begin(), none.end(), [](const auto& row) { return row.empty(); }));
    CHECK(matcher->knn(FeatureSet{}, train, 2).empty());

    CHECK_THROWS_AS(matcher->knn(query, train, 0), ConfigError);
    CHECK_THROWS_AS(matcher->knn(query, float_train_set, 1), ConfigError);
    FeatureSet wrong_type = train;
    wrong_type.descriptors = cv::Mat(t_rows, kBinaryBytes, CV_32FC1, cv::Scalar(0));  // says Hamming, holds floats
    CHECK_THROWS_AS(matcher->knn(query, wrong_type, 1), ConfigError);
    FeatureSet fewer_rows = train;
    fewer_rows.descriptors = binary_train.rowRange(0, t_rows - 1);
    CHECK_THROWS_AS(matcher->knn(query, fewer_rows, 1), ConfigError);
    MatchWindow bad;
    bad.candidates = cv::Mat(q_rows, t_rows + 1, CV_8UC1, cv::Scalar(1));
    CHECK_THROWS_AS(matcher->knn(query, train, 1, bad), ConfigError);
    bad.candidates = cv::Mat(q_rows, t_rows, CV_32FC1, cv::Scalar(1));
    CHECK_THROWS_AS(matcher->knn(query, train, 1, bad), ConfigError);
    MatchWindow short_prediction;
    short_prediction.predicted.assign(static_cast<std::size_t>(q_rows - 1), cv::Point2f(100, 100));
    short_prediction.radius_px = 10.f;
    CHECK_THROWS_AS(matcher->knn(query, train, 1, short_prediction), ConfigError);
    MatchWindow no_radius;
    no_radius.predicted.assign(static_cast<std::size_t>(q_rows), cv::Point2f(100, 100));
    CHECK_THROWS_AS(matcher->knn(query, train, 1, no_radius), ConfigError);
    CHECK_THROWS_AS(matcher->match_ratio(query, train, 0.0), ConfigError);
    CHECK_THROWS_AS(matcher->match_ratio(query, train, 1.5), ConfigError);
    std::vector<cv::KeyPoint> right_keypoints;
    CHECK_THROWS_AS(matcher->track(query, Frame{}, right_keypoints), ConfigError);
  }
}

TEST_CASE("Every tracking matcher: track() from predicted positions recovers a known image shift") {
  const cv::Mat image = textured_image(cv::Size(320, 240), 21);
  // right(x, y) = left(x - dx, y - dy): a left point p is at p + (dx, dy). The
  // shift is far beyond a small search window around the left position, so
  // only a tracker that starts from the predictions finds it.
  const cv::Point2f shift(-23.f, 6.f);
  const cv::Matx23d move(1, 0, shift.x, 0, 1, shift.y);
  cv::Mat shifted;
  cv::warpAffine(image, shifted, move, image.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  const Frame left_frame = make_frame(image);
  const Frame right_frame = make_frame(shifted);
  std::vector<cv::Point2f> corners;
  cv::goodFeaturesToTrack(image, corners, 150, 0.01, 8.0);
  FeatureSet left;
  left.frame = &left_frame;
  const cv::Rect2f inner(30.f, 30.f, 260.f, 180.f);  // far enough from the borders, also after the shift
  for (const cv::Point2f& c : corners)
    if (inner.contains(c) && inner.contains(c + shift)) left.keypoints.emplace_back(c, 7.f);
  REQUIRE(left.keypoints.size() >= 40);
  std::vector<cv::Point2f> predicted;  // rough, as a motion model gives them
  for (const cv::KeyPoint& k : left.keypoints) predicted.push_back(k.pt + shift + cv::Point2f(1.4f, -1.2f));

  int tracking = 0;
  for (const auto& [name, entry] : Registry<Matcher>::instance().entries()) {
    const auto matcher = Registry<Matcher>::instance().create(name);
    if (!matcher->tracks()) continue;
    ++tracking;
    INFO("matcher " << name);
    std::vector<cv::KeyPoint> right_keypoints;
    const auto matches = matcher->track(left, right_frame, right_keypoints, predicted);
    REQUIRE(matches.size() == right_keypoints.size());
    std::size_t correct = 0;
    std::vector<bool> seen(left.keypoints.size(), false);
    for (std::size_t i = 0; i < matches.size(); ++i) {
      const cv::DMatch& m = matches[i];
      REQUIRE(m.trainIdx == static_cast<int>(i));
      REQUIRE(m.queryIdx >= 0);
      REQUIRE(m.queryIdx < static_cast<int>(left.keypoints.size()));
      CHECK_FALSE(seen[static_cast<std::size_t>(m.queryIdx)]);
      seen[static_cast<std::size_t>(m.queryIdx)] = true;
      const cv::Point2f truth = left.keypoints[static_cast<std::size_t>(m.queryIdx)].pt + shift;
      correct += cv::norm(right_keypoints[i].pt - truth) <= 0.5 ? 1 : 0;
    }
    WARN(name << ": " << matches.size() << " of " << left.keypoints.size() << " tracked, " << correct
              << " within 0.5 px of the shift");
    CHECK(matches.size() >= 0.7 * static_cast<double>(left.keypoints.size()));
    CHECK(correct >= 0.9 * static_cast<double>(matches.size()));

    // One prediction per left keypoint, or none.
    predicted.pop_back();
    CHECK_THROWS_AS(matcher->track(left, right_frame, right_keypoints, predicted), ConfigError);
    predicted.push_back(left.keypoints.back().pt + shift);

    // No descriptors to rank: knn refuses, or finds nothing.
    FeatureSet right;
    right.frame = &right_frame;
    right.keypoints = right_keypoints;
    try {
      const auto knn = matcher->knn(left, right, 2);
      for (const auto& row : knn) CHECK(row.empty());
    } catch (const ConfigError&) {
      SUCCEED("knn refused with a ConfigError");
    }
  }
  // The registry has one today (ncc); the checks above run for any other.
  CHECK(tracking >= 1);
}
