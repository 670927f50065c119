// The loop-candidate benchmark (places/loop_benchmark.h) and its parts:
// eq. 46 by hand, matching within direct-index nodes, precision and recall
// on a hand-made candidate list, camera places from body poses and T_BS,
// the place features' types, and on a simulated garage drive that passes
// one place twice: the revisit is the query's top candidate and is found.

#include <catch2/catch.hpp>
#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <set>

#include "core/error.h"
#include "datasets/sim/simulator.h"
#include "places/loop_benchmark.h"
#include "places/loop_outputs.h"
#include "places/vocabulary_training.h"
#include "tests/sim_fixtures.h"
#include "tests/tests_support.h"

namespace firebot::places {
namespace {
namespace fs = std::filesystem;
using testing::TempDir;

// ---- eq. 46 --------------------------------------------------------------------------

TEST_CASE("eq. 46: RMS of three matched pairs with known offsets", "[places][loops]") {
  // Offsets (3, 4), (0, 0) and (6, 8): squared lengths 25, 0, 100.
  const std::vector<cv::Point2f> first{{10, 10}, {50, 20}, {100, 200}};
  const std::vector<cv::Point2f> second{{13, 14}, {50, 20}, {94, 192}};
  CHECK(rms_error(first, second) == Approx(std::sqrt(125.0 / 3.0)));
  CHECK(rms_error(second, first) == Approx(std::sqrt(125.0 / 3.0)));

  // The same through keypoints and matches (query -> train rows in another order).
  std::vector<cv::KeyPoint> query, train;
  for (const auto& p : first) query.emplace_back(p, 5.f);
  for (int i = 2; i >= 0; --i) train.emplace_back(second[static_cast<std::size_t>(i)], 5.f);
  const std::vector<cv::DMatch> matches{{0, 2, 0.f}, {1, 1, 0.f}, {2, 0, 0.f}};
  CHECK(rms_error(query, train, matches) == Approx(std::sqrt(125.0 / 3.0)));
  CHECK(rms_error(std::vector<cv::Point2f>{}, std::vector<cv::Point2f>{}) == 0.0);
  CHECK_THROWS_AS(rms_error(first, std::vector<cv::Point2f>{{0, 0}}), Error);
}

TEST_CASE("verification: fewest matches first, then the RMS limit", "[places][loops]") {
  const VerificationLimits limits{20.0, 12};
  CHECK(verify(12, 19.9, limits).accepted);
  CHECK(verify(11, 1.0, limits).rejected_by == "matches");
  CHECK(verify(30, 20.1, limits).rejected_by == "rms");
  CHECK(verify(30, 20.0, limits).accepted);
}

TEST_CASE("epipolar check: planted outliers removed, matches of one geometry kept", "[places][loops]") {
  // 60 points seen from two poses 0.3 m apart, sideways: the epipolar lines
  // run nearly along the rows. 6 matches go to a point 40 px off their line.
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> across(-2.0, 2.0), deep(3.0, 8.0);
  const cv::Matx33d K(400, 0, 320, 0, 400, 256, 0, 0, 1);
  const double yaw = 0.05;
  const cv::Matx33d R(std::cos(yaw), 0, std::sin(yaw), 0, 1, 0, -std::sin(yaw), 0, std::cos(yaw));
  const cv::Vec3d t(-0.3, 0.0, 0.1);
  std::vector<cv::KeyPoint> query, train;
  for (int i = 0; i < 60; ++i) {
    const cv::Vec3d X(across(rng), across(rng) * 0.6, deep(rng));
    const cv::Vec3d a = K * X, b = K * (R * X + t);
    query.emplace_back(cv::Point2f(static_cast<float>(a[0] / a[2]), static_cast<float>(a[1] / a[2])), 5.f);
    train.emplace_back(cv::Point2f(static_cast<float>(b[0] / b[2]), static_cast<float>(b[1] / b[2])), 5.f);
  }
  std::vector<cv::DMatch> matches;
  for (int i = 0; i < 60; ++i) matches.emplace_back(i, i, 0.f);
  for (int i = 0; i < 6; ++i) {  // rows 0-5 matched wrongly
    train.emplace_back(train[static_cast<std::size_t>(i)].pt + cv::Point2f(0.f, 40.f), 5.f);
    matches[static_cast<std::size_t>(i)].trainIdx = static_cast<int>(train.size()) - 1;
  }
  const auto kept = epipolar_inliers(query, train, matches);
  std::set<int> kept_rows;
  for (const auto& m : kept) kept_rows.insert(m.queryIdx);
  for (int i = 0; i < 6; ++i) CHECK(kept_rows.count(i) == 0);
  CHECK(kept.size() >= 50);  // of the 54 right ones (RANSAC may drop a few near the threshold)
  CHECK(rms_error(query, train, kept) < rms_error(query, train, matches));
  CHECK(epipolar_inliers(query, train, {matches.begin(), matches.begin() + 7}).empty());  // 7 < 8: no model
  EpipolarCheck off;
  off.enabled = false;
  CHECK(epipolar_inliers(query, train, matches, off).size() == matches.size());
}

// ---- matching within direct-index nodes ------------------------------------------------

cv::Mat binary_rows(const std::vector<std::vector<int>>& set_bits) {
  cv::Mat m(static_cast<int>(set_bits.size()), 4, CV_8U, cv::Scalar(0));  // 32 bits per row
  for (std::size_t r = 0; r < set_bits.size(); ++r)
    for (const int bit : set_bits[r])
      m.at<std::uint8_t>(static_cast<int>(r), bit / 8) |= static_cast<std::uint8_t>(1 << (bit % 8));
  return m;
}

TEST_CASE("node matching: only within a node, ratio test, distance limit, one match per feature", "[places][loops]") {
  // Limit: 0.25 * 32 bits = 8 bits.
  const cv::Mat query = binary_rows({
      {},                                        // 0: train 0 at 1 bit, train 1 at 6: ratio 1/6 passes
      {0, 1, 2, 3, 4, 5, 6, 7},                  // 1: same node as 0; nearest train 1 (2 bits); train 0 at 8
      {20},                                      // 2: node 8: train 2 (distance 1) is the only row there
      {10, 11, 12, 13, 14, 15, 16, 17, 18, 19},  // 3: node 8, train 2 at 11 bits > limit
      {30},                                      // 4: node 9, no train node 9
  });
  const cv::Mat train = binary_rows({
      {31},                // 0
      {2, 3, 4, 5, 6, 7},  // 1
      {},                  // 2
  });
  const FeatureVector query_nodes{{7, {0, 1}}, {8, {2, 3}}, {9, {4}}};
  const FeatureVector train_nodes{{7, {0, 1}}, {8, {2}}};
  const auto matches = match_within_nodes(query, query_nodes, train, train_nodes, DescriptorNorm::Hamming);
  REQUIRE(matches.size() == 3);
  CHECK(matches[0].queryIdx == 0);
  CHECK(matches[0].trainIdx == 0);
  CHECK(matches[0].distance == 1.f);
  CHECK(matches[1].queryIdx == 1);
  CHECK(matches[1].trainIdx == 1);  // 2 < 0.8 * 8
  CHECK(matches[2].queryIdx == 2);
  CHECK(matches[2].trainIdx == 2);

  SECTION("the ratio test refuses an ambiguous nearest") {
    // Query 0 against train rows at 3 and 4 bits: 3 >= 0.8 * 4.
    const cv::Mat q = binary_rows({{0, 1, 2}});
    const cv::Mat t = binary_rows({{}, {0, 1, 2, 3, 4, 5, 6}});
    const FeatureVector nodes{{1, {0}}};
    CHECK(match_within_nodes(q, nodes, t, FeatureVector{{1, {0, 1}}}, DescriptorNorm::Hamming).size() == 1);
    const cv::Mat t2 = binary_rows({{}, {0, 1, 2, 3}});  // 3 and 1 bits from q: nearest 1, ratio 1/3
    CHECK(match_within_nodes(q, nodes, t2, FeatureVector{{1, {0, 1}}}, DescriptorNorm::Hamming).size() == 1);
    const cv::Mat t3 = binary_rows({{}, {0, 1, 2, 3, 4, 5}});  // 3 and 3 bits: a tie, refused
    CHECK(match_within_nodes(q, nodes, t3, FeatureVector{{1, {0, 1}}}, DescriptorNorm::Hamming).empty());
  }
  SECTION("two queries wanting one train row: the closer keeps it") {
    const cv::Mat q = binary_rows({{0, 1}, {0}});
    const cv::Mat t = binary_rows({{}});
    const auto m =
        match_within_nodes(q, FeatureVector{{1, {0, 1}}}, t, FeatureVector{{1, {0}}}, DescriptorNorm::Hamming);
    REQUIRE(m.size() == 1);
    CHECK(m[0].queryIdx == 1);
  }
  SECTION("float rows: L2 limit on unit rows") {
    cv::Mat q = (cv::Mat_<float>(2, 2) << 1, 0, 0, 1);
    cv::Mat t = (cv::Mat_<float>(1, 2) << 0.8f, 0.6f);  // 0.63 from row 0, 0.89 from row 1
    const FeatureVector nodes{{3, {0, 1}}};
    const auto m = match_within_nodes(q, nodes, t, FeatureVector{{3, {0}}}, DescriptorNorm::L2);
    REQUIRE(m.size() == 1);
    CHECK(m[0].queryIdx == 0);
    CHECK(m[0].distance == Approx(std::sqrt(0.04 + 0.36)));
  }
  SECTION("descriptors of the wrong type are refused") {
    CHECK_THROWS_AS(match_within_nodes(query, query_nodes, train, train_nodes, DescriptorNorm::L2), ConfigError);
  }
}

// ---- precision and recall -----------------------------------------------------------

TEST_CASE("precision-recall: counts, curve and best recall at precision 1 on a hand-made list", "[places][loops]") {
  // score, verified, same place, finds a revisit; 3 revisits in the sequence.
  const std::vector<CandidateOutcome> list{
      {0.30, true, true, true},    // a revisit found
      {0.25, true, true, false},   // true, but a neighbour in time: not a revisit
      {0.20, true, false, false},  // false
      {0.15, true, true, true},    // a second revisit
      {0.12, false, true, true},   // fails the feature check: never accepted
      {0.05, true, false, false},  // false
  };
  const std::size_t revisits = 3;

  const PrPoint at_020 = evaluate_at(list, revisits, 0.20);
  CHECK(at_020.accepted == 3);
  CHECK(at_020.true_accepted == 2);
  CHECK(at_020.revisits_found == 1);
  CHECK(*at_020.precision == Approx(2.0 / 3.0));
  CHECK(*at_020.recall == Approx(1.0 / 3.0));

  const PrPoint at_zero = evaluate_at(list, revisits, 0.0);
  CHECK(at_zero.accepted == 5);
  CHECK(*at_zero.precision == Approx(3.0 / 5.0));
  CHECK(*at_zero.recall == Approx(2.0 / 3.0));

  const PrPoint above_all = evaluate_at(list, revisits, 0.31);
  CHECK(above_all.accepted == 0);
  CHECK_FALSE(above_all.precision.has_value());
  CHECK(*above_all.recall == 0.0);
  CHECK_FALSE(evaluate_at(list, 0, 0.1).recall.has_value());

  const auto curve = precision_recall_curve(list, revisits, 4);  // 0, 0.1, 0.2, 0.3
  REQUIRE(curve.size() == 4);
  CHECK(curve[0].threshold == 0.0);
  CHECK(curve[1].threshold == Approx(0.1));
  CHECK(curve[3].threshold == Approx(0.30));
  CHECK(curve[1].accepted == 4);
  CHECK(curve[3].accepted == 1);
  CHECK(*curve[3].precision == 1.0);

  // Precision 1 holds at 0.30 and 0.25 (recall 1/3 both): the higher threshold is kept.
  const auto best = best_recall_at_full_precision(list, revisits);
  REQUIRE(best);
  CHECK(best->threshold == Approx(0.30));
  CHECK(*best->recall == Approx(1.0 / 3.0));
  CHECK(*best->precision == 1.0);

  const std::vector<CandidateOutcome> all_false{{0.4, true, false, false}};
  CHECK_FALSE(best_recall_at_full_precision(all_false, 1));
}

// ---- ground truth -------------------------------------------------------------------

TEST_CASE("camera places: body poses interpolated, T_BS applied, distance and heading", "[places][loops]") {
  // The body drives along +x, turning 90 deg about z between t = 1 s and 2 s.
  const double h = std::sqrt(0.5);
  std::vector<PoseStamped> body{{1'000'000'000, {0, 0, 0}, {1, 0, 0, 0}}, {2'000'000'000, {2, 0, 0}, {h, 0, 0, h}}};
  // The camera 1 m ahead of the body (body +x), looking along body +x.
  cv::Matx44d T_BS = cv::Matx44d::eye();
  const cv::Matx33d R_bs(0, 0, 1, -1, 0, 0, 0, -1, 0);  // camera z = body x, camera x = -body y
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) T_BS(r, c) = R_bs(r, c);
  T_BS(0, 3) = 1.0;
  const CameraTrack track(body, T_BS);
  const auto start = track.at(1'000'000'000);
  REQUIRE(start);
  CHECK(cv::norm(start->centre - cv::Vec3d(1, 0, 0)) < 1e-9);
  CHECK(cv::norm(start->axis - cv::Vec3d(1, 0, 0)) < 1e-9);
  const auto end = track.at(2'000'000'000);
  REQUIRE(end);
  CHECK(cv::norm(end->centre - cv::Vec3d(2, 1, 0)) < 1e-9);  // rotated 1 m offset: +y
  CHECK(cv::norm(end->axis - cv::Vec3d(0, 1, 0)) < 1e-9);
  const auto middle = track.at(1'500'000'000, 1'000'000'000);
  REQUIRE(middle);
  CHECK(heading_deg(*start, *middle) == Approx(45.0).margin(1e-6));
  CHECK(heading_deg(*start, *end) == Approx(90.0).margin(1e-6));
  CHECK(distance_m(*start, *end) == Approx(std::sqrt(2.0)));
  CHECK(same_place(*start, *middle, {1.5, 50.0}));
  CHECK_FALSE(same_place(*start, *middle, {1.5, 30.0}));
  CHECK_FALSE(track.at(999'999'999).has_value());
  CHECK_FALSE(track.at(2'000'000'001).has_value());
  CHECK_FALSE(track.at(1'500'000'000).has_value());  // inside a gap of 1 s > 0.5 s between poses
  CHECK(CameraTrack().empty());
}

// ---- place features -----------------------------------------------------------------

Json surf_brief() {
  return {
      {"name", "SURF-BRIEF"},
      {"extractor", {{"type", "surf"}, {"params", {{"hessianThreshold", 5.0}, {"nOctaves", 4}, {"nOctaveLayers", 3}}}}},
      {"descriptor", {{"type", "brief"}, {"params", {{"descriptorSize", 64}}}}},
      {"matcher", {{"type", "bruteforce"}, {"params", {{"crossCheck", true}}}}}};
}

Json surf_surf() {
  return {{"name", "SURF"},
          {"extractor", {{"type", "surf"}, {"params", {{"hessianThreshold", 5.0}}}}},
          {"descriptor", {{"type", "surf"}}},
          {"matcher", {{"type", "bruteforce"}}}};
}

TEST_CASE("place features: vocabulary info of binary and float pipelines, trackers refused", "[places][loops]") {
  const Pipeline brief(surf_brief(), "test");
  const VocabularyInfo b = vocabulary_info(brief, surf_brief());
  CHECK(b.descriptor_type == "brief");
  CHECK(b.descriptor_cols == 64);
  CHECK(b.descriptor_cv_type == CV_8U);
  CHECK(b.norm == DescriptorNorm::Hamming);
  CHECK(b.pipeline_name == "SURF-BRIEF");
  CHECK(b.pipeline_hash == pipeline_hash(surf_brief()));

  const Pipeline surf(surf_surf(), "test");
  const VocabularyInfo s = vocabulary_info(surf, surf_surf());
  CHECK(s.descriptor_type == "surf");
  CHECK(s.descriptor_cv_type == CV_32F);
  CHECK(s.norm == DescriptorNorm::L2);

  const Json gradient = {{"name", "Gradient"}, {"extractor", {{"type", "gradient8"}}}, {"matcher", {{"type", "ncc"}}}};
  const Pipeline tracker(gradient, "test");
  CHECK_THROWS_WITH(vocabulary_info(tracker, gradient), Catch::Contains("has no descriptor"));

  // Float rows of another depth become CV_32F unit rows; binary rows stay.
  const cv::Mat doubles = (cv::Mat_<double>(2, 2) << 3, 4, 0, 0);
  const cv::Mat rows = place_descriptors(doubles, DescriptorNorm::L2);
  CHECK(rows.type() == CV_32F);
  CHECK(rows.at<float>(0, 0) == Approx(0.6));
  CHECK(rows.at<float>(0, 1) == Approx(0.8));
  CHECK(rows.at<float>(1, 0) == 0.f);
  const cv::Mat bits(1, 8, CV_8U, cv::Scalar(7));
  CHECK(place_descriptors(bits, DescriptorNorm::Hamming).data == bits.data);
}

// ---- a simulated revisit -----------------------------------------------------------

// The middle of the first run of ground-truth loop closures (frame j sees
// the place of frame i again, at least 30 s later).
std::pair<int, int> first_revisit(const sim::Simulator& sim) {
  const auto loops = sim.loop_closures();
  REQUIRE(!loops.empty());
  std::size_t end = 1;
  while (end < loops.size() && loops[end].second == loops[end - 1].second + 1) ++end;
  return loops[end / 2];
}

// A short sequence cut from the whole garage-hot drive: three frames around
// the first visit of a place (1 s apart), three around the revisit, and
// distractors spread over the rest of the drive. Only the left camera is
// rendered (cam1 repeats it): place recognition reads the left image.
struct RevisitSequence {
  fs::path root;
  std::vector<int> frames;  // simulator frames, in time order
  int first_visit = 0, revisit = 0;
};

RevisitSequence write_revisit_sequence(const fs::path& root) {
  const sim::Simulator sim(sim::resolve_options("garage-hot", testing::half_resolution(0)));
  const auto [first, again] = first_revisit(sim);
  std::set<int> frames{first - 20, first, first + 20, again - 20, again, again + 20};
  const int distractors = 14;
  for (int k = 0; k < distractors; ++k) {
    const int f = (k * (sim.frame_count() - 1)) / (distractors - 1);
    if (std::abs(f - first) > 100 && std::abs(f - again) > 100) frames.insert(f);
  }
  AslWriter writer(root);
  writer.write_calibration(sim.calibration());
  std::vector<PoseStamped> poses;
  for (const int f : frames) {
    const cv::Mat left = sim.render(0, f);
    writer.add_image(0, sim.frame_stamp_ns(f), left);
    writer.add_image(1, sim.frame_stamp_ns(f), left);
    const sim::CameraState s = sim.trajectory().state(sim.frame_time_s(f));
    poses.push_back({sim.frame_stamp_ns(f), s.position, sim::quaternion_wxyz(s.R_wc)});
  }
  writer.write_camera_groundtruth(poses);
  writer.flush();
  return {root, std::vector<int>(frames.begin(), frames.end()), first, again};
}

int image_of(const RevisitSequence& seq, int frame) {
  return static_cast<int>(std::find(seq.frames.begin(), seq.frames.end(), frame) - seq.frames.begin());
}

TEST_CASE("loop benchmark: on a simulated drive that passes a place twice, the revisit is the top candidate",
          "[places][loops][sim]") {
  TempDir dir("firebot-loops");
  const RevisitSequence seq = write_revisit_sequence(dir.path() / "hot-revisit");
  const Pipeline pipeline(surf_brief(), "test");

  VocabularyTrainingOptions training;
  training.datasets = {seq.root};
  training.stride = 1;
  training.features.progress = 0;
  training.params.branching = 8;
  training.params.levels = 3;
  const VocabularyTrainingResult trained = train_vocabulary(pipeline, surf_brief(), training);
  CHECK(trained.images == seq.frames.size());
  REQUIRE(trained.vocabulary.words() > 100);

  LoopBenchmarkOptions options;
  options.dataset = seq.root;
  options.every = 1;
  options.min_gap_s = 10.0;
  options.features.progress = 0;
  const LoopBenchmarkResult result = run_loop_benchmark(trained.vocabulary, pipeline, surf_brief(), options);
  REQUIRE(result.images.size() == seq.frames.size());
  REQUIRE(result.has_ground_truth);
  CHECK(result.revisits >= 1);
  const int revisit = image_of(seq, seq.revisit);
  CHECK(result.images[revisit].revisit);

  // The query at the revisit finds an image of the first visit, and passes
  // the feature check with the protocol's limits.
  const auto query = std::find_if(result.candidates.begin(), result.candidates.end(),
                                  [&](const LoopCandidate& c) { return c.query == revisit; });
  REQUIRE(query != result.candidates.end());
  const std::set<int> first_visit{image_of(seq, seq.first_visit - 20), image_of(seq, seq.first_visit),
                                  image_of(seq, seq.first_visit + 20)};
  CHECK(first_visit.count(query->match) == 1);
  CHECK(query->same_place == true);
  CHECK(query->finds_revisit);
  CHECK(query->verification.accepted);
  CHECK(query->verification.rms_px < 20.0);

  // The best-scoring candidate of the whole sequence is a revisit found.
  const auto top = std::max_element(result.candidates.begin(), result.candidates.end(),
                                    [](const LoopCandidate& a, const LoopCandidate& b) { return a.score < b.score; });
  CHECK(top->finds_revisit);
  CHECK(result.best_at_full_precision.has_value());

  SECTION("the outputs: loops.json, loops.md and the heatmap") {
    write_loop_outputs(dir.path() / "out", result, options, trained.vocabulary, surf_brief(), "test");
    const Json j = read_json_file((dir.path() / "out" / "loops.json").string());
    CHECK(j["schema"] == "firebot.loops/1");
    CHECK(j["summary"]["revisits"] == result.revisits);
    CHECK(j["precision_recall"].size() == 40);
    CHECK(j["vocabulary"]["descriptor_type"] == "brief");
    const cv::Mat heatmap = cv::imread((dir.path() / "out" / "similarity.png").string());
    CHECK(heatmap.rows == heatmap.cols);
    CHECK(heatmap.rows >= static_cast<int>(seq.frames.size()));
    CHECK(fs::file_size(dir.path() / "out" / "loops.md") > 100);
  }
  SECTION("a vocabulary of another descriptor is refused, naming both") {
    const Json orb = {{"name", "ORB"},
                      {"extractor", {{"type", "orb"}}},
                      {"descriptor", {{"type", "orb"}}},
                      {"matcher", {{"type", "bruteforce"}}}};
    const Pipeline other(orb, "test");
    CHECK_THROWS_WITH(run_loop_benchmark(trained.vocabulary, other, orb, options),
                      Catch::Contains("'brief'") && Catch::Contains("'orb'"));
  }
}

}  // namespace
}  // namespace firebot::places
