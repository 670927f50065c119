// The benchmark protocol (bench/): each formula of sec. 4.4 on hand-computed
// cases, the RANSAC wrapper on synthetic correspondences, the depth-based
// ground truth, pipeline configs, the runner end to end on a small simulated
// sequence, and the baseline comparison.

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "bench/baseline.h"
#include "bench/bench_runner.h"
#include "bench/ground_truth.h"
#include "bench/metrics.h"
#include "core/camera_models.h"
#include "features/pipeline.h"
#include "core/error.h"
#include "datasets/sim/simulator.h"
#include "tests/tests_support.h"

using namespace firebot;
using Catch::Matchers::Contains;

namespace {

// A 12-pair tiny sequence with depth for every pair, made once per process.
const std::filesystem::path& tiny_sequence() {
  static testing::TempDir dir("firebot-bench-test");
  static const std::filesystem::path root = [] {
    const auto options = sim::resolve_options("tiny", Json{{"frames", 12}, {"depth_every", 1}, {"seed", 5}});
    sim::Simulator(options).write(dir.path() / "tiny12", {});
    return dir.path() / "tiny12";
  }();
  return root;
}

Json pipeline_json(const std::string& name, const std::string& extractor, const std::string& descriptor,
                   const std::string& matcher) {
  Json p = {{"name", name}, {"extractor", {{"type", extractor}}}, {"matcher", {{"type", matcher}}}};
  if (!descriptor.empty()) p["descriptor"] = {{"type", descriptor}};
  return p;
}

Json small_config() {
  return {{"schema", "firebot.pipelines/1"},
          {"pipelines",
           {pipeline_json("ORB", "orb", "orb", "bruteforce"), pipeline_json("GFTT-BRIEF", "gftt", "brief", "bruteforce"),
            {{"name", "Gradient-based (16-bit)"},
             {"extractor", {{"type", "gradient16"}}},
             {"matcher", {{"type", "ncc"}, {"params", {{"depth", "16"}}}}}}}}};
}

}  // namespace

TEST_CASE("eq. 39-41: match rate, recall and efficiency on hand-computed cases", "[bench]") {
  CHECK(match_rate(300, 1200) == Approx(0.25));
  CHECK(match_rate(0, 0) == 0.0);  // no keypoints: defined as 0
  CHECK(recall(240, 300) == Approx(0.8));
  CHECK(recall(0, 0) == 0.0);  // no matches: recall 0, as the protocol counts it
  // Table 10, SIFT: 0.533 x 0.670 = 0.357 (a product of the means).
  CHECK(efficiency(0.533, 0.670) == Approx(0.357).margin(5e-4));
}

TEST_CASE("eqs. 42-44: entropy of the feature distribution", "[bench]") {
  const cv::Size image(640, 512);
  const EntropyGrid grid;  // 20 x 16 bins of 32 x 32 px
  REQUIRE(grid.bins() == 320);
  SECTION("one point in the centre of every bin: perfectly uniform, H = 0") {
    std::vector<cv::Point2f> points;
    for (int r = 0; r < 16; ++r)
      for (int c = 0; c < 20; ++c) points.emplace_back(32.f * c + 16.f, 32.f * r + 16.f);
    CHECK(distribution_entropy(points, image).value() == Approx(0.0).margin(1e-12));
  }
  SECTION("all points in one bin: H = 319") {
    const std::vector<cv::Point2f> points(17, cv::Point2f(100.f, 100.f));
    CHECK(distribution_entropy(points, image).value() == Approx(319.0));
  }
  SECTION("half the bins with two points each: H = 1") {
    // P = 2/320 in 160 bins, 0 in 160: each bin Q (P/Q - 1)^2 = 1/320 * 1.
    std::vector<cv::Point2f> points;
    for (int r = 0; r < 16; ++r)
      for (int c = 0; c < 20; c += 2) {
        points.emplace_back(32.f * c + 5.f, 32.f * r + 5.f);
        points.emplace_back(32.f * c + 20.f, 32.f * r + 20.f);
      }
    CHECK(distribution_entropy(points, image).value() == Approx(1.0));
  }
  SECTION("four inliers in three bins (2, 1, 1): H = 119") {
    // P = 1/2, 1/4, 1/4 in three bins, 0 in 317:
    // (1/320) [(160 - 1)^2 + 2 (80 - 1)^2 + 317] = (25281 + 12482 + 317) / 320.
    const std::vector<cv::Point2f> points = {{40.f, 40.f}, {63.f, 33.f}, {300.f, 200.f}, {639.f, 511.f}};
    CHECK(distribution_entropy(points, image).value() == Approx(119.0));
  }
  SECTION("no points: undefined, not a number pretending to be one") {
    CHECK_FALSE(distribution_entropy({}, image).has_value());
  }
  SECTION("points on or beyond the border fall into the border bins") {
    const std::vector<cv::Point2f> points = {{640.f, 512.f}, {-3.f, 0.f}};
    // Two bins with P = 1/2: 2 * Q (160 - 1)^2 + 318 * Q = (2 * 25281 + 318) / 320.
    CHECK(distribution_entropy(points, image).value() == Approx((2 * 25281.0 + 318.0) / 320.0));
  }
}

TEST_CASE("mean and standard deviation", "[bench]") {
  const MeanStd s = mean_std({2, 4, 4, 4, 5, 5, 7, 9});
  CHECK(s.mean == Approx(5.0));
  CHECK(s.std == Approx(2.0));  // population standard deviation
  CHECK(mean_std({}).n == 0);
}

TEST_CASE("RANSAC on the fundamental matrix finds the known outliers", "[bench]") {
  // Two cameras looking at random 3D points; 30 of 150 correspondences are
  // replaced with random points far from their epipolar line.
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-2.0, 2.0), z(4.0, 10.0), px(0.0, 640.0);
  const cv::Matx33d K(400, 0, 320, 0, 400, 256, 0, 0, 1);
  const cv::Vec3d rvec(0.02, -0.05, 0.01), t(-0.3, 0.02, 0.05);
  std::vector<cv::Point3d> world;
  for (int i = 0; i < 150; ++i) world.emplace_back(u(rng), u(rng), z(rng));
  std::vector<cv::Point2d> a, b;
  cv::projectPoints(world, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, cv::noArray(), a);
  cv::projectPoints(world, rvec, t, K, cv::noArray(), b);
  std::vector<cv::Point2f> left, right;
  std::vector<bool> outlier(150, false);
  for (int i = 0; i < 150; ++i) {
    left.emplace_back(static_cast<float>(a[i].x), static_cast<float>(a[i].y));
    right.emplace_back(static_cast<float>(b[i].x), static_cast<float>(b[i].y));
    if (i % 5 == 0) {
      right.back() = cv::Point2f(static_cast<float>(px(rng)), static_cast<float>(px(rng)) * 0.8f);
      outlier[static_cast<std::size_t>(i)] = true;
    }
  }
  const auto inliers = ransac_fundamental_inliers(left, right, {});
  int true_inliers_kept = 0, outliers_kept = 0;
  for (std::size_t i = 0; i < inliers.size(); ++i) {
    if (inliers[i] && !outlier[i]) ++true_inliers_kept;
    if (inliers[i] && outlier[i]) ++outliers_kept;
  }
  CHECK(true_inliers_kept == 120);
  // A random point can land within 3 px of its epipolar line by chance; of 30
  // uniform points over a 640-px-wide image, a handful at most.
  CHECK(outliers_kept <= 3);

  SECTION("fewer than 8 correspondences: no model, no inliers") {
    const std::vector<cv::Point2f> few(left.begin(), left.begin() + 7), few_r(right.begin(), right.begin() + 7);
    const auto none = ransac_fundamental_inliers(few, few_r, {});
    CHECK(std::count(none.begin(), none.end(), true) == 0);
  }
  SECTION("degenerate input gives no inliers instead of an exception") {
    const std::vector<cv::Point2f> same(20, cv::Point2f(5.f, 5.f));
    const auto none = ransac_fundamental_inliers(same, same, {});
    CHECK(std::count(none.begin(), none.end(), true) == 0);
  }
}

TEST_CASE("ground truth from depth looks the depth up through the left camera's model (fisheye)", "[bench]") {
  // A wide equidistant pair (about 120 deg across) looking at a slanted
  // plane z = 3 / (1 - 0.1 x/z) (left camera frame). The depth image holds z in mm
  // at each raw pixel, found through the fisheye model; right_position must
  // find the raw pixel of a rectified left pixel through the same model (a
  // pinhole projection would read the depth hundreds of pixels off).
  StereoCalibration s;
  s.left.resolution = s.right.resolution = cv::Size(640, 512);
  s.left.K = cv::Matx33d(300, 0, 326, 0, 301.5, 258, 0, 0, 1);
  s.right.K = cv::Matx33d(300, 0, 315, 0, 301.5, 253, 0, 0, 1);
  s.left.distortion_model = s.right.distortion_model = "equidistant";
  s.left.distortion = {0.05, -0.01, 0.002, -0.0005};
  s.right.distortion = {0.045, -0.008, 0.001, -0.0004};
  s.T = cv::Vec3d(-0.08, 0.0, 0.002);
  const Rectification rect = build_rectification(s, 0.2);
  auto plane_z = [](const cv::Point2d& normalised) { return 3.0 / (1.0 - 0.1 * normalised.x); };

  testing::TempDir root("firebot-gt-fisheye");
  std::filesystem::create_directories(root.path() / "mav0" / "depth0" / "data");
  std::vector<cv::Point2d> raw;
  for (int v = 0; v < 512; ++v)
    for (int u = 0; u < 640; ++u) raw.emplace_back(u, v);
  const std::vector<cv::Point2d> rays = undistort_points(s.left, raw);
  cv::Mat depth_mm(512, 640, CV_16UC1);
  for (std::size_t i = 0; i < raw.size(); ++i)
    depth_mm.at<std::uint16_t>(static_cast<int>(raw[i].y), static_cast<int>(raw[i].x)) =
        static_cast<std::uint16_t>(std::lround(1000.0 * plane_z(rays[i])));
  REQUIRE(cv::imwrite((root.path() / "mav0" / "depth0" / "data" / "1000.png").string(), depth_mm));
  const StereoGroundTruth truth(root.path(), s, rect);
  REQUIRE(truth.available());
  const cv::Mat depth = truth.depth_for(1000);
  REQUIRE_FALSE(depth.empty());

  int checked = 0;
  double worst = 0.0;
  for (int y = 20; y < 512; y += 30)
    for (int x = 20; x < 640; x += 30) {
      const auto r = truth.right_position(depth, cv::Point2f(static_cast<float>(x), static_cast<float>(y)));
      // The expected position: the rectified left ray hits the plane, P2 images it.
      const cv::Vec3d ray_rect((x - rect.P1(0, 2)) / rect.P1(0, 0), (y - rect.P1(1, 2)) / rect.P1(1, 1), 1.0);
      const cv::Vec3d ray = rect.R1.t() * ray_rect;
      const cv::Point2d n(ray[0] / ray[2], ray[1] / ray[2]);
      const cv::Point2d raw_px = project_points(s.left, {{n.x, n.y, 1.0}})[0];
      if (!(raw_px.x > 2 && raw_px.y > 2 && raw_px.x < 637 && raw_px.y < 509)) continue;
      REQUIRE(r);
      const cv::Vec3d X_rect = rect.R1 * (cv::Vec3d(n.x, n.y, 1.0) * plane_z(n));
      const cv::Vec3d q = rect.P2 * cv::Vec4d(X_rect[0], X_rect[1], X_rect[2], 1.0);
      worst = std::max(worst, cv::norm(cv::Point2d(r->x, r->y) - cv::Point2d(q[0] / q[2], q[1] / q[2])));
      CHECK(std::abs(r->y - static_cast<float>(y)) < 0.01f);  // the same rectified row
      ++checked;
    }
  INFO(checked << " rectified pixels, worst right-position error " << worst << " px");
  CHECK(checked > 200);
  // The raw pixel is rounded for the lookup and depth is in mm: hundredths
  // of a pixel of disparity at most, out in the fisheye's corners.
  CHECK(worst < 0.05);
}

TEST_CASE("ground truth from depth agrees with the rectified stereo geometry", "[bench]") {
  const AslDataset dataset(tiny_sequence());
  REQUIRE(dataset.calibration());
  const Rectification rect = build_rectification(*dataset.calibration(), 0.2);
  const StereoGroundTruth truth(tiny_sequence(), *dataset.calibration(), rect);
  REQUIRE(truth.available());
  const StereoFrame pair = dataset.load_pair(3);
  const cv::Mat depth = truth.depth_for(pair.t_ns);
  REQUIRE_FALSE(depth.empty());
  CHECK(truth.depth_for(pair.t_ns + 1).empty());  // no depth for another stamp

  // The rectified images, as 8-bit views normalised the same way.
  cv::Mat left8, right8;
  cv::normalize(rect.rectify_left(pair.left.raw16), left8, 0, 255, cv::NORM_MINMAX, CV_8U);
  cv::normalize(rect.rectify_right(pair.right.raw16), right8, 0, 255, cv::NORM_MINMAX, CV_8U);
  int evaluated = 0, same_row = 0, similar = 0;
  for (int y = 40; y < left8.rows - 40; y += 12)
    for (int x = 40; x < left8.cols - 40; x += 12) {
      const auto r = truth.right_position(depth, cv::Point2f(static_cast<float>(x), static_cast<float>(y)));
      if (!r || r->x < 8 || r->x > right8.cols - 9) continue;
      // The 15x15 patches around the two positions should look alike.
      cv::Mat a, b, score;
      cv::getRectSubPix(left8, {15, 15}, cv::Point2f(static_cast<float>(x), static_cast<float>(y)), a);
      cv::getRectSubPix(right8, {15, 15}, *r, b);
      cv::Scalar ma, sa, mb, sb;
      cv::meanStdDev(a, ma, sa);
      cv::meanStdDev(b, mb, sb);
      if (sa[0] < 2.0 || sb[0] < 2.0) continue;  // flat patch: similarity says nothing
      ++evaluated;
      if (std::abs(r->y - static_cast<float>(y)) < 0.5f && r->x <= static_cast<float>(x) + 0.5f) ++same_row;
      cv::matchTemplate(a, b, score, cv::TM_CCOEFF_NORMED);
      if (score.at<float>(0, 0) > 0.7f) ++similar;
    }
  INFO("evaluated " << evaluated << ", on the epipolar row " << same_row << ", similar patches " << similar);
  REQUIRE(evaluated > 50);
  CHECK(same_row == evaluated);           // rectified: same row, disparity >= 0
  CHECK(similar >= 0.8 * evaluated);     // and the true position shows the same surface
}

TEST_CASE("pipeline configs: clear errors for what a user can get wrong", "[bench]") {
  CHECK(load_pipelines(small_config(), "small").size() == 3);
  Json typo = small_config();
  typo["pipelines"][0]["extractr"] = typo["pipelines"][0]["extractor"];
  CHECK_THROWS_WITH(load_pipelines(typo, "cfg.json"), Contains("unknown key \"extractr\"") && Contains("cfg.json"));
  Json unknown = small_config();
  unknown["pipelines"][1]["extractor"]["type"] = "surff";
  CHECK_THROWS_WITH(load_pipelines(unknown, "cfg.json"), Contains("surff") && Contains("GFTT-BRIEF"));
  Json bad_param = small_config();
  bad_param["pipelines"][0]["extractor"]["params"] = {{"nFeaturez", 10}};
  CHECK_THROWS_AS(load_pipelines(bad_param, "cfg.json"), ConfigError);
  Json twice = small_config();
  twice["pipelines"][1]["name"] = "ORB";
  CHECK_THROWS_WITH(load_pipelines(twice, "cfg.json"), Contains("used twice"));
  Json no_descriptor = small_config();
  no_descriptor["pipelines"][0].erase("descriptor");
  CHECK_THROWS_WITH(load_pipelines(no_descriptor, "cfg.json"), Contains("descriptor"));
  CHECK_THROWS_WITH(load_pipelines(Json{{"pipelines", Json::array()}}, "cfg.json"), Contains("non-empty"));
  CHECK_THROWS_AS(load_pipelines(std::filesystem::path("/nonexistent/cfg.json")), DataError);
}

TEST_CASE("runner end to end on a small simulated sequence", "[bench]") {
  const auto pipelines = load_pipelines(small_config(), "small");
  BenchOptions options;
  options.datasets = {tiny_sequence()};
  options.config_text = small_config().dump();
  options.per_frame = true;
  options.progress = 0;
  Json run;
  run_benchmark(options, pipelines, run);
  CHECK(run["schema"] == "firebot.bench/1");
  CHECK(run["completed"] == true);
  CHECK(run["reference_pipeline"] == "ORB");
  REQUIRE(run["datasets"].size() == 1);
  CHECK(run["datasets"][0]["ground_truth"] == "depth");
  CHECK(run["datasets"][0]["pairs_used"].get<int>() + run["datasets"][0]["frozen_skipped"].get<int>() == 12);
  REQUIRE(run["results"].size() == 3);
  for (const Json& r : run["results"]) {
    INFO(r["pipeline"]);
    const Json& m = r["metrics"];
    CHECK(r["frames"] == run["datasets"][0]["pairs_used"]);
    CHECK(m["keypoints"]["mean"].get<double>() > 10);
    CHECK(m["match_rate"]["mean"].get<double>() > 0.1);
    CHECK(m["recall"]["mean"].get<double>() > 0.5);
    CHECK(m["efficiency"].get<double>() ==
          Approx(m["match_rate"]["mean"].get<double>() * m["recall"]["mean"].get<double>()));
    CHECK(m["fps"].get<double>() > 0.0);
    CHECK(m["true_precision"]["mean"].get<double>() > 0.2);
    CHECK(m["ground_truth_frames"] == r["frames"]);
    REQUIRE(r["per_frame"].size() == r["frames"]);
    CHECK(r["per_frame"][0]["inliers"].get<int>() <= r["per_frame"][0]["matches"].get<int>());
    // Eq. 42-44 is H = bins * sum(P^2) - 1, so N inliers can be no more even
    // than one per bin: H >= bins / min(N, bins) - 1 (points spread evenly
    // over k bins give exactly bins / k - 1).
    double entropy_sum = 0.0, counts_sum = 0.0;
    int with_inliers = 0;
    for (const Json& f : r["per_frame"]) {
      if (f["entropy"].is_null()) continue;
      const double h = f["entropy"].get<double>(), n = f["inliers"].get<double>();
      INFO("pair " << f["index"] << ": " << n << " inliers, H = " << h);
      CHECK(h >= 320.0 / std::min(n, 320.0) - 1.0 - 1e-9);
      ++with_inliers;
      entropy_sum += h;
      counts_sum += h * n;
    }
    // The summary is the mean over the pairs with inliers; its counts form
    // weighs each pair's H by its number of inliers.
    REQUIRE(with_inliers > 0);
    CHECK(m["entropy"]["mean"].get<double>() == Approx(entropy_sum / with_inliers));
    CHECK(m["entropy_counts"]["mean"].get<double>() == Approx(counts_sum / with_inliers));
    // Measured 1.5 (gradient) to 5.7 (ORB, whose inliers cluster); 10 would
    // mean the inliers crowd as if evenly into 29 of the 320 bins.
    CHECK(m["entropy"]["mean"].get<double>() < 10.0);
  }
  CHECK(run["results"][2]["descriptor"].is_null());  // the tracker has no descriptor
  // Each speed ratio is the pipeline's mean time over the reference's (ORB).
  REQUIRE(run["results"][0]["pipeline"] == "ORB");
  const double orb_ms = run["results"][0]["metrics"]["time_ms"]["mean"].get<double>();
  REQUIRE(orb_ms > 0.0);
  for (const Json& r : run["results"]) {
    INFO(r["pipeline"]);
    CHECK(r["metrics"]["speed_ratio"].get<double>() == Approx(r["metrics"]["time_ms"]["mean"].get<double>() / orb_ms));
  }

  SECTION("the baseline check passes on itself and fails on a perturbed copy, naming the metric") {
    CHECK(compare_to_baseline(run, run, {}).empty());
    Json better = run;  // a baseline that was better: the run is now worse
    better["results"][1]["metrics"]["recall"]["mean"] = run["results"][1]["metrics"]["recall"]["mean"].get<double>() + 0.1;
    const auto changes = compare_to_baseline(run, better, {});
    REQUIRE(changes.size() == 1);
    CHECK(changes[0].metric == "recall");
    CHECK(changes[0].pipeline == "GFTT-BRIEF");
    CHECK_THAT(format_changes(changes), Contains("recall") && Contains("GFTT-BRIEF"));
    Json missing = run;
    missing["results"].erase(missing["results"].begin());
    CHECK(compare_to_baseline(missing, run, {}).at(0).problem == "missing from the run");
    CHECK_THROWS_AS(compare_to_baseline(Json::object(), run, {}), ConfigError);
  }
}

TEST_CASE("eq. 39 divides by the detected keypoints: a descriptor that drops some (FREAK on ORB's large ones) lowers the match rate, not the keypoints", "[bench]") {
  // The thesis's tables give every descriptor on one detector the same
  // keypoint count (table 12: 1682 for each ORB row), so N_kl counts detections.
  const Json config = {{"schema", "firebot.pipelines/1"},
                       {"pipelines", {pipeline_json("ORB-BRIEF", "orb", "brief", "bruteforce"),
                                      pipeline_json("ORB-FREAK", "orb", "freak", "bruteforce")}}};
  const auto pipelines = load_pipelines(config, "drop");
  BenchOptions options;
  options.datasets = {tiny_sequence()};
  options.config_text = config.dump();
  options.per_frame = true;
  options.progress = 0;
  Json run;
  run_benchmark(options, pipelines, run);
  REQUIRE(run["results"].size() == 2);
  const Json& brief = run["results"][0];
  const Json& freak = run["results"][1];
  // One detector, one count, whatever describes it.
  CHECK(brief["metrics"]["keypoints"]["mean"].get<double>() == freak["metrics"]["keypoints"]["mean"].get<double>());
  std::size_t dropped = 0;
  double rate_sum = 0.0;
  for (const Json& f : freak["per_frame"]) {
    const auto detected = f["keypoints"].get<std::size_t>(), described = f["described"].get<std::size_t>();
    CHECK(described <= detected);
    CHECK(f["described_right"].get<std::size_t>() <= f["keypoints_right"].get<std::size_t>());
    CHECK(f["matches"].get<std::size_t>() <= described);
    dropped += detected - described;
    rate_sum += static_cast<double>(f["matches"].get<std::size_t>()) / static_cast<double>(detected);
  }
  CHECK(dropped > 0);  // FREAK's pattern does not fit around the large keypoints near the border
  CHECK(freak["metrics"]["described"]["mean"].get<double>() < freak["metrics"]["keypoints"]["mean"].get<double>());
  CHECK(freak["metrics"]["match_rate"]["mean"].get<double>() == Approx(rate_sum / freak["per_frame"].size()));
}

TEST_CASE("ground truth through truth/: with a wrong sensor.yaml, the true precision uses the rendered lenses", "[bench]") {
  // The simulator's calibration_error_*: images rectified with a wrong
  // calibration, the rendered one in truth/. Judged through the truth, the
  // matches are about as correct as on the exact sequence; judged through
  // the wrong files, far fewer seem so.
  testing::TempDir dir("firebot-bench-truth");
  auto sequence = [&](const std::string& name, bool with_error) {
    Json overrides = {{"frames", 8}, {"depth_every", 1}, {"seed", 5}};
    if (with_error) {
      overrides["calibration_error_left"] = {-0.016, 0.0, 0.0, 0.0, 0.0};
      overrides["calibration_error_right"] = {0.048, -0.016, 0.0, 0.0, 0.0};
    }
    sim::Simulator(sim::resolve_options("tiny", overrides)).write(dir.path() / name, {});
    return dir.path() / name;
  };
  const auto exact = sequence("exact", false), wrong = sequence("wrong", true);
  const Json config = {{"schema", "firebot.pipelines/1"}, {"pipelines", {pipeline_json("GFTT-BRIEF", "gftt", "brief", "bruteforce")}}};
  const auto pipelines = load_pipelines(config, "truth");
  auto precision = [&](const std::filesystem::path& dataset) {
    BenchOptions options;
    options.datasets = {dataset};
    options.config_text = config.dump();
    options.progress = 0;
    Json run;
    run_benchmark(options, pipelines, run);
    return run["results"][0]["metrics"]["true_precision"]["mean"].get<double>();
  };
  const double on_exact = precision(exact), through_truth = precision(wrong);
  std::filesystem::rename(wrong / "truth", wrong / "truth-hidden");
  const double through_files = precision(wrong);
  INFO("true precision: exact " << on_exact << ", wrong files judged through truth/ " << through_truth
                                << ", through the files " << through_files);
  CHECK(std::abs(through_truth - on_exact) < 0.1);
  CHECK(through_files < through_truth - 0.1);
}

TEST_CASE("a baseline whose results are not dataset x pipeline objects is a ConfigError") {
  // Found by tests/fuzz/fuzz_baseline: get<std::string>() on a missing name
  // was a json type_error (exit 2), and const operator[] on a missing key
  // undefined behaviour.
  const Json run = Json::parse(R"({"schema": "firebot.bench/1", "results": [{"dataset": "d", "pipeline": "p"}]})");
  for (const char* results : {R"([{"dataset": "d"}])", R"([7])", R"([{"dataset": 3, "pipeline": "p"}])"}) {
    INFO(results);
    Json baseline = run;
    baseline["results"] = Json::parse(results);
    CHECK_THROWS_WITH(compare_to_baseline(run, baseline, {}), Contains("results[0]"));
  }
  Json odd_run = run;  // results of the run that are not objects are ignored; metrics may be absent
  odd_run["results"] = Json::parse(R"([5, {"dataset": "d", "pipeline": "p"}])");
  CHECK(compare_to_baseline(odd_run, run, {}).empty());
}

TEST_CASE("baseline: keypoint and match counts may not move, inliers may not drop", "[bench]") {
  // One result with round counts; the default count tolerance is 5 %.
  auto run_with = [](double keypoints, double keypoints_right, double matches, double inliers) {
    auto stat = [](double mean) { return Json{{"mean", mean}, {"std", 1.0}}; };
    return Json{{"schema", "firebot.bench/1"},
                {"results",
                 {{{"dataset", "tiny"},
                   {"pipeline", "ORB"},
                   {"metrics",
                    {{"keypoints", stat(keypoints)},
                     {"keypoints_right", stat(keypoints_right)},
                     {"matches", stat(matches)},
                     {"correct_matches", stat(inliers)},
                     {"recall", stat(0.8)}}}}}}};
  };
  const Json baseline = run_with(1000, 800, 500, 400);
  REQUIRE(BaselineTolerances{}.count_rel == 0.05);
  // Within 5 % either way, and more inliers: no change.
  CHECK(compare_to_baseline(run_with(1049, 761, 476, 900), baseline, {}).empty());

  SECTION("keypoints falling beyond the tolerance") {
    const auto changes = compare_to_baseline(run_with(940, 800, 500, 400), baseline, {});
    REQUIRE(changes.size() == 1);
    CHECK(changes[0].metric == "keypoints");
    CHECK(changes[0].problem == "fell");
    CHECK(changes[0].baseline == 1000.0);
    CHECK(changes[0].current == 940.0);
    CHECK(changes[0].allowed == Approx(950.0));
  }
  SECTION("right keypoints rising beyond the tolerance: the detector changed too") {
    const auto changes = compare_to_baseline(run_with(1000, 850, 500, 400), baseline, {});
    REQUIRE(changes.size() == 1);
    CHECK(changes[0].metric == "keypoints_right");
    CHECK(changes[0].problem == "rose");
    CHECK(changes[0].allowed == Approx(840.0));
  }
  SECTION("matches moving either way") {
    const auto more = compare_to_baseline(run_with(1000, 800, 530, 400), baseline, {});
    REQUIRE(more.size() == 1);
    CHECK(more[0].metric == "matches");
    CHECK(more[0].problem == "rose");
    CHECK(more[0].allowed == Approx(525.0));
    const auto fewer = compare_to_baseline(run_with(1000, 800, 470, 400), baseline, {});
    REQUIRE(fewer.size() == 1);
    CHECK(fewer[0].metric == "matches");
    CHECK(fewer[0].problem == "fell");
  }
  SECTION("inliers dropping is worse") {
    const auto changes = compare_to_baseline(run_with(1000, 800, 500, 379), baseline, {});
    REQUIRE(changes.size() == 1);
    CHECK(changes[0].metric == "correct_matches");
    CHECK(changes[0].problem == "worse");
    CHECK(changes[0].allowed == Approx(380.0));
    CHECK_THAT(format_changes(changes), Contains("correct_matches") && Contains("380.0000") && Contains("worse"));
  }
  SECTION("the tolerance is the caller's") {
    BaselineTolerances loose;
    loose.count_rel = 0.2;
    CHECK(compare_to_baseline(run_with(850, 900, 420, 330), baseline, loose).empty());
  }
  SECTION("a count the baseline has must be in the run") {
    Json run = run_with(1000, 800, 500, 400);
    run["results"][0]["metrics"].erase("matches");
    const auto changes = compare_to_baseline(run, baseline, {});
    REQUIRE(changes.size() == 1);
    CHECK(changes[0].metric == "matches");
    CHECK(changes[0].problem == "missing from the run");
  }
}

TEST_CASE("runner: bad datasets give clear errors and keep the header", "[bench]") {
  const auto pipelines = load_pipelines(small_config(), "small");
  BenchOptions options;
  options.progress = 0;
  Json run;
  options.datasets = {"/nonexistent/sequence"};
  CHECK_THROWS_WITH(run_benchmark(options, pipelines, run), Contains("/nonexistent/sequence"));
  CHECK(run["completed"] == false);
  CHECK(run["error"].is_string());
  options.datasets = {tiny_sequence()};
  options.selection.first = 1000;  // beyond the sequence
  CHECK_THROWS_WITH(run_benchmark(options, pipelines, run), Contains("beyond the end") && Contains("tiny12"));
}
