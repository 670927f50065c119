// The whole SLAM through slam::run_slam (slam/slam_system.h) on simulated
// garage sequences: accuracy against the ground truth, byte-identical
// deterministic runs, a new map after a blackout, the outputs of a stopped
// run, and every bad input refused with the right error and message.
//
// The garage-hot sequence at half resolution (320 x 256): its first 160
// frames (8 s) for the runs, its first 30 for the failures, each simulated
// once per process (ctest runs every test case in a process of its own, so
// the runs on 160 frames are sections of one test case); the other
// sequences are derived from them.

#include <algorithm>
#include <atomic>
#include <catch2/catch.hpp>
#include <cmath>
#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <sstream>

#include "core/error.h"
#include "datasets/asl_dataset.h"
#include "datasets/sim/simulator.h"
#include "slam/evaluation.h"
#include "slam/point_cloud.h"
#include "slam/slam_system.h"
#include "slam/trajectory.h"
#include "tests/sim_fixtures.h"
#include "tests/tests_support.h"

namespace firebot::slam {
namespace {
namespace fs = std::filesystem;
using testing::TempDir;

constexpr int kFrames = 160;

TempDir& work_dir() {
  static TempDir dir("firebot-slam-system");
  return dir;
}

// The first `frames` frames of the garage-hot sequence, simulated on first use.
fs::path garage(int frames = kFrames) {
  static std::map<int, fs::path> simulated;
  auto it = simulated.find(frames);
  if (it == simulated.end()) {
    const fs::path p = work_dir().path() / ("garage-hot-" + std::to_string(frames));
    sim::Simulator(sim::resolve_options("garage-hot", testing::half_resolution(frames))).write(p);
    it = simulated.emplace(frames, p).first;
  }
  return it->second;
}
constexpr int kShort = 30;

std::string read_bytes(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

Json read_json(const fs::path& file) { return Json::parse(read_bytes(file)); }

SlamConfig default_config() { return slam_config_from_json(Json::object(), "built-in"); }

SlamRunOptions options_for(const fs::path& dataset, const fs::path& out, bool deterministic) {
  SlamRunOptions o;
  o.dataset = dataset;
  o.out_dir = out;
  o.config = default_config();
  o.deterministic = deterministic;
  o.progress = 0;
  return o;
}

// A sequence derived from `from`: its first `count` pairs, each image
// passed through `edit(index, camera, image)` first; optionally without the
// calibration or without the right camera.
struct DeriveOptions {
  std::size_t count = 0;
  std::function<void(std::size_t, int, cv::Mat&)> edit;
  bool calibration = true;
  bool right_camera = true;
};

void derive(const fs::path& from, const fs::path& to, const DeriveOptions& options) {
  const AslDataset source(from);
  {
    AslWriter writer(to);
    if (options.calibration) writer.write_calibration(*source.calibration());
    const std::size_t n = std::min(options.count, source.pairs().size());
    for (std::size_t i = 0; i < n; ++i) {
      const StereoEntry& pair = source.pairs()[i];
      for (int camera = 0; camera < (options.right_camera ? 2 : 1); ++camera) {
        const ImageEntry& entry = camera == 0 ? pair.left : pair.right;
        cv::Mat image = load_thermal_png(entry.file, entry.t_ns).raw16.clone();
        if (options.edit) options.edit(i, camera, image);
        writer.add_image(camera, entry.t_ns, image);
      }
    }
    writer.write_camera_groundtruth(source.camera_groundtruth());
  }
  if (!options.right_camera) fs::remove_all(to / "mav0" / "cam1");
}

TrajectoryEvaluation evaluate_run(const fs::path& out, const fs::path& dataset) {
  return evaluate_trajectories(read_trajectory(out / "trajectory.tum"), read_trajectory(find_groundtruth(dataset)),
                               EvalSettings{});
}

// ---- runs on 160 frames ----------------------------------------------------------------

TEST_CASE("slam: 160 frames of garage-hot: end to end, determinism, threads, a blackout", "[slam][system]") {
  garage();  // simulated once for the sections

  SECTION("end to end, deterministic: every frame tracked, ATE; a second run writes the same bytes") {
    TempDir out("firebot-slam-e2e");
    const SlamRunSummary a = run_slam(options_for(garage(), out.path() / "a", true));
    CHECK(a.completed);
    CHECK(a.signal == 0);
    for (const char* file : {"trajectory.tum", "trajectory_body.tum", "keyframes.tum", "map.ply", "map_filtered.ply",
                             "slam.json", "timing.json"})
      CHECK(fs::is_regular_file(out.path() / "a" / file));
    const Json run = read_json(out.path() / "a" / "slam.json");
    const Json& totals = run["totals"];
    INFO("totals " << totals.dump());
    CHECK(run["completed"] == true);
    CHECK(run["interrupted_by_signal"] == 0);
    CHECK(run["error"].is_null());
    CHECK(totals["frames"] == kFrames);
    // Every frame has a pose. Measured: 160 tracked, 1 map, 9 keyframes, 338 points.
    CHECK(totals["tracked"].get<int>() + totals["frozen"].get<int>() == kFrames);
    CHECK(totals["lost"] == 0);
    CHECK(totals["maps"] == 1);
    CHECK(totals["keyframes"].get<int>() >= 6);
    CHECK(totals["keyframes"].get<int>() <= 10);
    CHECK(totals["map_points"].get<int>() >= 310);
    CHECK(totals["map_points"].get<int>() <= 485);
    CHECK(run["frames"].size() == static_cast<std::size_t>(kFrames));
    CHECK(run["frames"][0]["state"] == "new_map");

    const std::vector<StampedPose> trajectory = read_trajectory(out.path() / "a" / "trajectory.tum");
    CHECK(trajectory.size() == static_cast<std::size_t>(kFrames));
    CHECK(read_trajectory(out.path() / "a" / "trajectory_body.tum").size() == trajectory.size());
    CHECK(read_trajectory(out.path() / "a" / "keyframes.tum").size() == totals["keyframes"].get<std::size_t>());
    CHECK(read_ply(out.path() / "a" / "map.ply").size() == totals["map_points"].get<std::size_t>());
    // (map_filtered.ply is empty on this short drive: the only clusters of 8
    // neighbours within 25 cm lie on the floor, which the filter removes.)
    CHECK(read_ply(out.path() / "a" / "map_filtered.ply").size() == totals["map_points_filtered"].get<std::size_t>());
    // The world frame is the first left camera's.
    CHECK(trajectory[0].position.norm() < 1e-9);

    const TrajectoryEvaluation eval = evaluate_run(out.path() / "a", garage());
    INFO("ATE rmse " << eval.ate.rmse << " m, max " << eval.ate.max << " m over " << eval.path_length_m << " m");
    CHECK(eval.pairs.size() == static_cast<std::size_t>(kFrames));
    // Measured: ATE rmse 0.0392 m (max 0.112 m) over a path of 0.92 m on the
    // fractal-textured garage (issue 14; 0.0244 m, max 0.059 m, on the block
    // walls with the sensor effects, 0.0214 m before them): at half
    // resolution the finer, lower-contrast texture leaves fewer strong
    // features than the block lattice's corners. Bounds 1.25x.
    CHECK(eval.path_length_m > 0.7);
    CHECK(eval.ate.rmse < 0.049);
    CHECK(eval.ate.max < 0.14);

    SECTION("a second deterministic run writes the same bytes") {
      const SlamRunSummary b = run_slam(options_for(garage(), out.path() / "b", true));
      CHECK(b.completed);
      for (const char* file :
           {"trajectory.tum", "trajectory_body.tum", "keyframes.tum", "map.ply", "map_filtered.ply", "slam.json"}) {
        INFO(file);
        const std::string bytes_a = read_bytes(out.path() / "a" / file), bytes_b = read_bytes(out.path() / "b" / file);
        CHECK(!bytes_a.empty());
        CHECK(bytes_a == bytes_b);
      }
    }
  }

  SECTION("threaded mode tracks the sequence as accurately") {
    TempDir out("firebot-slam-threads");
    const SlamRunSummary s = run_slam(options_for(garage(), out.path(), false));
    CHECK(s.completed);
    const Json run = read_json(out.path() / "slam.json");
    INFO("totals " << run["totals"].dump());
    CHECK(run["mode"]["deterministic"] == false);
    CHECK(run["totals"]["frames"] == kFrames);
    CHECK(run["totals"]["tracked"] == kFrames);
    CHECK(run["totals"]["maps"] == 1);
    CHECK(run["timing"]["median_ms_per_frame"].get<double>() > 0);
    CHECK(run["frames"][1].contains("ms"));
    const TrajectoryEvaluation eval = evaluate_run(out.path(), garage());
    INFO("ATE rmse " << eval.ate.rmse << " m over " << eval.path_length_m << " m");
    // Measured: ATE rmse 0.0398 m, about as the deterministic run; the
    // mapping thread's timing decides which frames become keyframes, so the
    // bound is a little wider (1.4x).
    CHECK(eval.ate.rmse < 0.056);
  }

  SECTION("a 2 s blackout (flat images) loses tracking and starts a second map") {
    TempDir dir("firebot-slam-blackout");
    const fs::path dataset = dir.path() / "blackout";
    constexpr std::size_t kFirst = 50, kEnd = 90, kCount = 140;  // frames 50..89 flat: 2 s at 20 fps
    DeriveOptions derive_options;
    derive_options.count = kCount;
    derive_options.edit = [](std::size_t i, int camera, cv::Mat& image) {
      // A flat level that moves a little each frame, as a camera in dense smoke
      // (a constant image would be flagged frozen and propagated instead).
      if (i >= kFirst && i < kEnd) image.setTo(cv::Scalar(20000 + 8 * static_cast<double>(i) + 4 * camera));
    };
    derive(garage(), dataset, derive_options);

    SlamRunOptions options = options_for(dataset, dir.path() / "out", true);
    options.config = slam_config_from_json({{"atlas", {{"lost_time_s", 1.0}}}}, "blackout.json");
    const SlamRunSummary s = run_slam(options);
    CHECK(s.completed);
    const Json run = read_json(dir.path() / "out" / "slam.json");
    const Json& totals = run["totals"];
    INFO("totals " << totals.dump());
    CHECK(run["completed"] == true);
    CHECK(totals["frames"] == kCount);
    // Measured: 2 maps; the 40 flat frames lost, the other 100 tracked.
    CHECK(totals["maps"].get<int>() >= 2);
    CHECK(totals["frozen"] == 0);  // flat, not frozen
    CHECK(totals["lost"].get<int>() >= 36);
    CHECK(totals["lost"].get<int>() <= 40);
    CHECK(totals["tracked"].get<int>() >= 95);
    int lost_in_blackout = 0;
    for (const Json& f : run["frames"]) {
      const std::size_t i = f["index"];
      if (i >= kFirst && i < kEnd) lost_in_blackout += f["state"] == "lost";
    }
    CHECK(lost_in_blackout == totals["lost"].get<int>());
    // Tracking resumes in the second map and keeps it to the end.
    const Json& last = run["frames"].back();
    CHECK(last["state"] == "tracking");
    CHECK(last["map"].get<int>() == run["maps"].back()["id"].get<int>());
    CHECK(run["frames"][kEnd - 1]["map"] != run["frames"][0]["map"]);
    CHECK(run["maps"].size() == totals["maps"].get<std::size_t>());

    const std::vector<StampedPose> trajectory = read_trajectory(dir.path() / "out" / "trajectory.tum");
    CHECK(trajectory.size() == static_cast<std::size_t>(totals["tracked"].get<int>()));
    const std::vector<CloudPoint> cloud = read_ply(dir.path() / "out" / "map.ply");
    std::set<std::uint32_t> map_ids;
    for (const CloudPoint& p : cloud) map_ids.insert(p.map_id);
    CHECK(map_ids.size() >= 2);
    read_ply(dir.path() / "out" / "map_filtered.ply");
    read_trajectory(dir.path() / "out" / "keyframes.tum");
  }
}

// ---- stopped and failed runs ------------------------------------------------------------

TEST_CASE("slam: a stop signal before the first frame writes valid empty outputs", "[slam][system]") {
  TempDir out("firebot-slam-stop");
  std::atomic<int> stop{2};  // SIGINT
  SlamRunOptions options = options_for(garage(kShort), out.path(), true);
  options.stop_signal = &stop;
  const SlamRunSummary s = run_slam(options);
  CHECK_FALSE(s.completed);
  CHECK(s.signal == 2);
  const Json run = read_json(out.path() / "slam.json");
  CHECK(run["completed"] == false);
  CHECK(run["interrupted_by_signal"] == 2);
  CHECK(run["totals"]["frames"] == 0);
  CHECK(run["frames"].empty());
  CHECK(read_ply(out.path() / "map.ply").empty());
  CHECK(read_ply(out.path() / "map_filtered.ply").empty());
  // No pose: the trajectory is the header line alone (read_trajectory refuses
  // a file without poses, naming it).
  for (const char* file : {"trajectory.tum", "trajectory_body.tum", "keyframes.tum"}) {
    INFO(file);
    const std::string text = read_bytes(out.path() / file);
    CHECK(text.rfind("#", 0) == 0);
    CHECK(std::count(text.begin(), text.end(), '\n') == 1);
    CHECK_THROWS_WITH(read_trajectory(out.path() / file), Catch::Contains(file));
  }
}

TEST_CASE("slam: a corrupt PNG in the middle throws DataError and leaves the partial outputs", "[slam][system]") {
  TempDir dir("firebot-slam-corrupt");
  const fs::path dataset = dir.path() / "corrupt";
  DeriveOptions derive_options;
  derive_options.count = kShort;
  derive(garage(kShort), dataset, derive_options);
  const AslDataset copy(dataset);
  const fs::path victim = copy.pairs()[15].left.file;
  fs::resize_file(victim, 120);  // the PNG signature and header, then nothing

  const fs::path out = dir.path() / "out";
  try {
    run_slam(options_for(dataset, out, true));
    FAIL("run_slam did not throw");
  } catch (const DataError& e) {
    INFO(e.what());
    CHECK(std::string(e.what()).find(victim.filename().string()) != std::string::npos);
  }
  const Json run = read_json(out / "slam.json");
  INFO("totals " << run["totals"].dump());
  CHECK(run["completed"] == false);
  CHECK(run["interrupted_by_signal"] == 0);
  REQUIRE(run["error"].is_string());
  CHECK(run["error"].get<std::string>().find(victim.filename().string()) != std::string::npos);
  CHECK(run["totals"]["frames"] == 15);
  const std::vector<StampedPose> trajectory = read_trajectory(out / "trajectory.tum");
  REQUIRE(trajectory.size() == 15);  // measured: every frame before the corrupt one tracked
  CHECK(trajectory.front().t_ns == copy.pairs()[0].t_ns);
  CHECK(trajectory.back().t_ns == copy.pairs()[14].t_ns);
  CHECK_FALSE(read_ply(out / "map.ply").empty());
}

// ---- bad inputs ------------------------------------------------------------------------

TEST_CASE("slam config: bad pipelines, keys and values are ConfigErrors naming the file and key", "[slam][system]") {
  using Catch::Contains;
  CHECK_THROWS_AS(slam_config_from_json({{"pipeline_config", "configs/thesis.json"}, {"pipeline_name", "NOPE"}}, "my.json"),
                  ConfigError);
  CHECK_THROWS_WITH(slam_config_from_json({{"pipeline_config", "configs/thesis.json"}, {"pipeline_name", "NOPE"}}, "my.json"),
                    Contains("thesis.json") && Contains("no pipeline named \"NOPE\"") && Contains("ORB-BRIEF"));
  // The gradient method tracks patches, it has no descriptor for map points.
  CHECK_THROWS_AS(slam_config_from_json(
                      {{"pipeline_config", "configs/thesis.json"}, {"pipeline_name", "Gradient-based (8-bit)"}}, "my.json"),
                  ConfigError);
  CHECK_THROWS_WITH(
      slam_config_from_json({{"pipeline_config", "configs/thesis.json"}, {"pipeline_name", "Gradient-based (8-bit)"}}, "my.json"),
      Contains("Gradient-based (8-bit)") && Contains("no descriptor") && Contains("SLAM needs descriptors"));
  // A row that works.
  CHECK(slam_config_from_json({{"pipeline_config", "configs/thesis.json"}, {"pipeline_name", "ORB-BRIEF"}}, "my.json")
            .pipeline["name"] == "ORB-BRIEF");

  CHECK_THROWS_AS(slam_config_from_json({{"trackng", Json::object()}}, "my.json"), ConfigError);
  CHECK_THROWS_WITH(slam_config_from_json({{"trackng", Json::object()}}, "my.json"),
                    Contains("my.json") && Contains("unknown key \"trackng\"") && Contains("tracking"));
  CHECK_THROWS_AS(slam_config_from_json({{"tracking", {{"min_inlier", 20}}}}, "my.json"), ConfigError);
  CHECK_THROWS_WITH(slam_config_from_json({{"tracking", {{"min_inlier", 20}}}}, "my.json"),
                    Contains("my.json") && Contains("min_inlier") && Contains("min_inliers"));
  CHECK_THROWS_AS(slam_config_from_json({{"frontend", {{"max_keypoints", "many"}}}}, "my.json"), ConfigError);
  CHECK_THROWS_WITH(slam_config_from_json({{"frontend", {{"max_keypoints", "many"}}}}, "my.json"),
                    Contains("my.json") && Contains("frontend") && Contains("max_keypoints"));
  CHECK_THROWS_WITH(slam_config_from_json({{"atlas", {{"lost_time_s", -1.0}}}}, "my.json"),
                    Contains("my.json") && Contains("lost_time_s"));
  CHECK_THROWS_AS(slam_config_from_json({{"pipeline_config", "configs/thesis.json"}}, "my.json"), ConfigError);
  CHECK_THROWS_AS(slam_config_from_json({{"rectification_alpha", 2.0}}, "my.json"), ConfigError);

  TempDir dir("firebot-slam-config");
  testing::write_text(dir.path() / "broken.json", "{\"tracking\": {");
  CHECK_THROWS_WITH(load_slam_config(dir.path() / "broken.json"), Contains("broken.json"));
  // The shipped default loads and is the built-in one.
  const SlamConfig shipped = load_slam_config(fs::path(FIREBOT_SOURCE_DIR) / "configs/slam/default.json");
  CHECK(shipped.pipeline["name"] == "SURF-BRIEF");
  CHECK(shipped.effective["tracking"] == default_config().effective["tracking"]);
}

TEST_CASE("slam: datasets it cannot run on are DataErrors or CalibrationErrors naming the file", "[slam][system]") {
  using Catch::Contains;
  TempDir dir("firebot-slam-bad-data");
  const fs::path out = dir.path() / "out";

  SECTION("no such folder") {
    CHECK_THROWS_AS(run_slam(options_for(dir.path() / "nothere", out, true)), DataError);
    CHECK_THROWS_WITH(run_slam(options_for(dir.path() / "nothere", out, true)), Contains("nothere"));
  }
  SECTION("no calibration") {
    DeriveOptions d;
    d.count = 3;
    d.calibration = false;
    derive(garage(kShort), dir.path() / "nocal", d);
    CHECK_THROWS_AS(run_slam(options_for(dir.path() / "nocal", out, true)), DataError);
    CHECK_THROWS_WITH(run_slam(options_for(dir.path() / "nocal", out, true)),
                      Contains("nocal/mav0/cam0/sensor.yaml") && Contains("calibration"));
  }
  SECTION("mono: no cam1") {
    DeriveOptions d;
    d.count = 3;
    d.right_camera = false;
    derive(garage(kShort), dir.path() / "mono", d);
    CHECK_THROWS_AS(run_slam(options_for(dir.path() / "mono", out, true)), DataError);
    CHECK_THROWS_WITH(run_slam(options_for(dir.path() / "mono", out, true)), Contains("mono/mav0/cam1"));
  }
  SECTION("a calibration that cannot be a camera") {
    DeriveOptions d;
    d.count = 3;
    derive(garage(kShort), dir.path() / "badcal", d);
    const fs::path yaml = dir.path() / "badcal" / "mav0" / "cam1" / "sensor.yaml";
    std::string text = read_bytes(yaml);
    const std::size_t at = text.find("intrinsics: [");
    REQUIRE(at != std::string::npos);
    text.replace(at, std::string("intrinsics: [").size(), "intrinsics: [-");  // negative focal length
    testing::write_text(yaml, text);
    CHECK_THROWS_AS(run_slam(options_for(dir.path() / "badcal", out, true)), CalibrationError);
    CHECK_THROWS_WITH(run_slam(options_for(dir.path() / "badcal", out, true)),
                      Contains("cam1/sensor.yaml") && Contains("focal length"));
  }
  SECTION("a calibration but no pairs") {
    DeriveOptions d;
    d.count = 0;
    derive(garage(kShort), dir.path() / "empty", d);
    CHECK_THROWS_AS(run_slam(options_for(dir.path() / "empty", out, true)), DataError);
    CHECK_THROWS_WITH(run_slam(options_for(dir.path() / "empty", out, true)),
                      Contains("empty") && Contains("no stereo pairs"));
  }
}

}  // namespace
}  // namespace firebot::slam
