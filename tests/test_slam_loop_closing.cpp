// Loop closing and map merging in the whole SLAM (slam/loop_closing.h):
// the garage-hot drive at 5 frames per second up to just past its return to
// the entry (the loop is closed, truly, and the trajectory gets better); a
// "there and back" drive (the first frames of garage-hot, then the same
// frames in reverse, as the thesis's robot backed out along its path) with
// a blackout at the turn: tracking is lost, a second map starts, and on the
// way back the place recognised in the first map merges the two; a saved map
// loaded, relocalised in and extended; the refusal of a vocabulary of
// another descriptor and of a map of another pipeline.
//
// Half resolution (320 x 256), as tests/test_slam_system.cpp. The
// vocabulary is trained here on garage-warm (another drive, another heat
// level), so the test also says a vocabulary carries over between drives.

#include <catch2/catch.hpp>
#include <fstream>
#include <sstream>

#include "core/error.h"
#include "datasets/asl_dataset.h"
#include "datasets/sim/simulator.h"
#include "features/frame_preparation.h"
#include "features/pipeline.h"
#include "places/vocabulary.h"
#include "slam/evaluation.h"
#include "slam/slam_system.h"
#include "slam/trajectory.h"
#include "tests/sim_fixtures.h"
#include "tests/tests_support.h"

namespace firebot::slam {
namespace {
namespace fs = std::filesystem;
using testing::TempDir;

TempDir& work_dir() {
  static TempDir dir("firebot-slam-loops");
  return dir;
}

fs::path simulated(const std::string& preset, int frames) {
  const fs::path p = work_dir().path() / (preset + "-" + std::to_string(frames));
  if (!fs::exists(p)) sim::Simulator(sim::resolve_options(preset, testing::half_resolution(frames))).write(p);
  return p;
}

// Frames 0 .. n-1 of `from`, then n-2 .. 0 again, 50 ms apart; the ground
// truth follows the source frames.
fs::path there_and_back(const fs::path& from, std::size_t n) {
  const fs::path to = work_dir().path() / "there-and-back";
  if (fs::exists(to)) return to;
  const AslDataset source(from);
  REQUIRE(source.pairs().size() >= n);
  const auto& gt = source.camera_groundtruth();
  AslWriter writer(to);
  writer.write_calibration(*source.calibration());
  std::vector<PoseStamped> truth;
  for (std::size_t i = 0; i + 1 < 2 * n; ++i) {
    const std::size_t s = i < n ? i : 2 * n - 2 - i;
    const StereoEntry& pair = source.pairs()[s];
    const TimestampNs t = static_cast<TimestampNs>(1000000000LL + static_cast<long long>(i) * 50000000LL);
    writer.add_image(0, t, load_thermal_png(pair.left.file, pair.left.t_ns).raw16);
    writer.add_image(1, t, load_thermal_png(pair.right.file, pair.right.t_ns).raw16);
    auto nearest = std::min_element(gt.begin(), gt.end(), [&](const PoseStamped& a, const PoseStamped& b) {
      return std::llabs(a.t_ns - pair.t_ns) < std::llabs(b.t_ns - pair.t_ns);
    });
    PoseStamped p = *nearest;
    p.t_ns = t;
    truth.push_back(p);
  }
  writer.write_camera_groundtruth(truth);
  return to;
}

// A small SURF-BRIEF vocabulary (k = 10, L = 4) on garage-warm.
fs::path trained_vocabulary(const SlamConfig& config) {
  const fs::path file = work_dir().path() / "surf-brief-warm.voc";
  if (fs::exists(file)) return file;
  const AslDataset warm(simulated("garage-warm", 120));
  const Pipeline pipeline(config.pipeline, "test");
  FramePreparation preparation(config.thermal, build_rectification(*warm.calibration(), 0.0));
  std::vector<cv::Mat> images;
  DetectOptions options;
  options.max_keypoints = config.frontend.max_keypoints;
  options.grid = cv::Size(config.frontend.grid_columns, config.frontend.grid_rows);
  for (std::size_t i = 0; i < warm.pairs().size(); i += 2) {
    StereoFrame pair = preparation.load(warm, i);
    images.push_back(pipeline.features(pair.left, options).descriptors);
  }
  places::VocabularyInfo info;
  info.descriptor_type = pipeline.descriptor_type();
  info.descriptor_cols = pipeline.descriptor()->info().length;
  info.descriptor_cv_type = CV_8U;
  info.norm = DescriptorNorm::Hamming;
  info.pipeline_name = pipeline.name();
  info.pipeline_hash = places::pipeline_hash(config.pipeline);
  places::VocabularyParams params;
  params.levels = 4;
  places::Vocabulary::train(images, info, params).save(file);
  return file;
}

Json read_json(const fs::path& file) {
  std::ifstream in(file);
  std::stringstream s;
  s << in.rdbuf();
  return Json::parse(s.str());
}

TEST_CASE("slam: there and back with a blackout at the turn ends with one merged map", "[slam][loops]") {
  constexpr std::size_t kOut = 100;  // frames out; the same number back: 10 s in all
  const fs::path dataset = there_and_back(simulated("garage-hot", static_cast<int>(kOut)), kOut);
  const SlamConfig defaults = slam_config_from_json(Json::object(), "built-in");
  const fs::path vocabulary = trained_vocabulary(defaults);
  TempDir out("firebot-slam-merge");
  SlamRunOptions options;
  options.dataset = dataset;
  options.out_dir = out.path();
  options.deterministic = true;
  options.progress = 0;
  // The blackout covers the turn (t = 4.95 s): lost for 1.5 s, a new map after 1 s.
  options.blackouts = {{4.2, 5.7}};
  options.config = slam_config_from_json(
      {{"atlas", {{"lost_time_s", 1.0}}},
       {"loop_closing", {{"vocabulary", vocabulary.string()}, {"min_gap_s", 1.0}, {"detection_period_s", 0.5}}}},
      "merge.json");
  const SlamRunSummary s = run_slam(options);
  REQUIRE(s.completed);
  const Json run = read_json(out.path() / "slam.json");
  const Json& lc = run["loop_closing"];
  INFO("totals " << run["totals"].dump() << "\nloop closing " << lc.dump());
  CHECK(lc["enabled"] == true);
  CHECK(lc["merges"].get<int>() >= 1);
  CHECK(run["totals"]["maps"] == 1);
  CHECK(run["totals"]["lost"].get<int>() >= 20);
  // Every loop or merge joins the first map (frames before the blackout)
  // with the second.
  bool merged = false;
  for (const Json& e : lc["events"]) {
    merged = merged || e["kind"] == "merge";
    CHECK(e["inliers"].get<int>() >= 40);
  }
  CHECK(merged);
  // The merged trajectory is one consistent frame: ATE small against truth.
  const TrajectoryEvaluation eval = evaluate_trajectories(read_trajectory(out.path() / "trajectory.tum"),
                                                          read_trajectory(find_groundtruth(dataset)), EvalSettings{});
  INFO("ATE rmse " << eval.ate.rmse);
  CHECK(eval.ate.rmse < 0.15);
}

// The garage-hot drive to 80 s at 5 frames per second: the robot circles
// the garage and comes back to where it entered at about 70 s.
fs::path revisit_drive() {
  const fs::path p = work_dir().path() / "garage-hot-5fps";
  if (!fs::exists(p)) {
    Json options = testing::half_resolution(400);
    options["fps"] = 5;
    sim::Simulator(sim::resolve_options("garage-hot", options)).write(p);
  }
  return p;
}

TEST_CASE("slam: a drive that comes back to its start closes the loop, and is more accurate for it", "[slam][loops]") {
  const fs::path dataset = revisit_drive();
  const SlamConfig defaults = slam_config_from_json(Json::object(), "built-in");
  TempDir out("firebot-slam-loop");
  SlamRunOptions options;
  options.dataset = dataset;
  options.deterministic = true;
  options.progress = 0;
  options.out_dir = out.path() / "stereo";
  options.config = defaults;
  REQUIRE(run_slam(options).completed);
  options.out_dir = out.path() / "loops";
  options.config = slam_config_from_json({{"loop_closing", {{"vocabulary", trained_vocabulary(defaults).string()}}}},
                                         "loops.json");
  REQUIRE(run_slam(options).completed);

  const Json run = read_json(out.path() / "loops" / "slam.json");
  const Json& lc = run["loop_closing"];
  INFO("loop closing " << lc.dump());
  CHECK(lc["loops"].get<int>() >= 1);
  CHECK(run["totals"]["maps"] == 1);
  // Every loop joins two keyframes that are really at one place (ground
  // truth within 1 m), the later one at least 10 s after the first.
  const auto truth = read_trajectory(find_groundtruth(dataset));
  auto position_at = [&](double t) {
    const auto it = std::min_element(truth.begin(), truth.end(), [&](const StampedPose& a, const StampedPose& b) {
      return std::abs(ns_to_seconds(a.t_ns) - t) < std::abs(ns_to_seconds(b.t_ns) - t);
    });
    return it->position;
  };
  for (const Json& e : lc["events"]) {
    CHECK(e["kind"] == "loop");
    CHECK(e["t_query"].get<double>() - e["t_match"].get<double>() >= 10.0);
    CHECK((position_at(e["t_query"].get<double>()) - position_at(e["t_match"].get<double>())).norm() < 1.0);
  }
  // Measured: ATE 0.51 m stereo only, 0.25 m with the loop closed.
  const auto ate = [&](const char* run_name) {
    return evaluate_trajectories(read_trajectory(out.path() / run_name / "trajectory.tum"), truth, EvalSettings{}).ate.rmse;
  };
  const double stereo = ate("stereo"), loops = ate("loops");
  INFO("ATE stereo " << stereo << " m, with loops " << loops << " m");
  CHECK(loops < 0.8 * stereo);
}

TEST_CASE("slam: a saved map is loaded, relocalised in and extended, and a map of another pipeline is refused", "[slam][loops]") {
  const fs::path dataset = simulated("garage-hot", 100);
  const SlamConfig defaults = slam_config_from_json(Json::object(), "built-in");
  const SlamConfig config = slam_config_from_json(
      {{"loop_closing", {{"vocabulary", trained_vocabulary(defaults).string()}}}}, "map.json");
  TempDir out("firebot-slam-mapfile");
  SlamRunOptions first;
  first.dataset = dataset;
  first.out_dir = out.path() / "first";
  first.config = config;
  first.deterministic = true;
  first.progress = 0;
  first.count = 60;
  first.save_map = out.path() / "garage.fbmap";
  REQUIRE(run_slam(first).completed);
  const int saved_keyframes = read_json(out.path() / "first" / "slam.json")["totals"]["keyframes"];

  // The second run starts in the middle of the mapped stretch, with no
  // motion to go on: only relocalisation can place it in the loaded map.
  SlamRunOptions second = first;
  second.out_dir = out.path() / "second";
  second.first = 30;
  second.count = 70;
  second.save_map.clear();
  second.load_map = out.path() / "garage.fbmap";
  REQUIRE(run_slam(second).completed);
  const Json run = read_json(out.path() / "second" / "slam.json");
  INFO("totals " << run["totals"].dump());
  CHECK(run["frames"][0]["state"] == "relocalised");
  CHECK(run["totals"]["maps"] == 1);
  CHECK(run["totals"]["keyframes"].get<int>() > saved_keyframes);
  CHECK(run["totals"]["lost"] == 0);
  const TrajectoryEvaluation eval = evaluate_trajectories(read_trajectory(out.path() / "second" / "trajectory.tum"),
                                                          read_trajectory(find_groundtruth(dataset)), EvalSettings{});
  CHECK(eval.ate.rmse < 0.08);

  SlamRunOptions other = second;
  other.out_dir = out.path() / "other";
  other.config = slam_config_from_json({{"pipeline_config", "configs/thesis.json"}, {"pipeline_name", "ORB"}}, "orb.json");
  CHECK_THROWS_WITH(run_slam(other), Catch::Contains("SURF-BRIEF") && Catch::Contains("\"ORB\"") &&
                                         Catch::Contains("garage.fbmap"));
}

TEST_CASE("slam: a vocabulary of another descriptor is refused, naming both", "[slam][loops]") {
  const SlamConfig defaults = slam_config_from_json(Json::object(), "built-in");
  const fs::path vocabulary = trained_vocabulary(defaults);
  const SlamConfig orb = slam_config_from_json(
      {{"pipeline_config", "configs/thesis.json"}, {"pipeline_name", "ORB"},
       {"loop_closing", {{"vocabulary", vocabulary.string()}}}},
      "orb.json");
  StereoCamera camera;
  camera.fx = camera.fy = 200;
  camera.cx = 160;
  camera.cy = 128;
  camera.baseline = 0.1;
  camera.size = cv::Size(320, 256);
  CHECK_THROWS_WITH(SlamSystem(orb, camera, true),
                    Catch::Contains("'brief'") && Catch::Contains("'orb'") && Catch::Contains("orb.json"));
}

}  // namespace
}  // namespace firebot::slam
