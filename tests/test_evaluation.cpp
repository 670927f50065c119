// Tests of trajectory and map evaluation (slam/trajectory.h,
// slam/evaluation.h, slam/map_evaluation.h) on hand-made data whose answers
// are known exactly: recovered alignments, ATE and RPE computed by hand,
// association with tolerances and gaps, TUM/ASL reading with every error a
// user can run into, and point-to-surface distances of synthetic map points.

#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>

#include "core/error.h"
#include "datasets/sim/sim_options.h"
#include "slam/evaluation.h"
#include "slam/map_evaluation.h"
#include "slam/trajectory.h"
#include "tests/tests_support.h"

namespace fs = std::filesystem;
using namespace firebot;
using namespace firebot::slam;
using firebot::testing::TempDir;
using firebot::testing::write_text;

namespace {

constexpr TimestampNs kStart = 1'403'636'579'763'555'584;  // EuRoC-like: needs all 64 bits and every ns digit

Eigen::Quaterniond rot(double roll, double pitch, double yaw) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                            Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                            Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()));
}

// A helix with turning orientation: not planar, so alignments are unique.
std::vector<StampedPose> helix(int n) {
  std::vector<StampedPose> poses;
  for (int k = 0; k < n; ++k) {
    const double a = 0.2 * k;
    poses.push_back({kStart + k * 50'000'000LL, {3 * std::cos(a), 2 * std::sin(a), 0.05 * k}, rot(0.1 * std::sin(a), 0.02 * k, a)});
  }
  return poses;
}

// gt = s R est + t, i.e. est = R^-1 (gt - t) / s.
std::vector<StampedPose> transformed(const std::vector<StampedPose>& gt, const Eigen::Matrix3d& R, const Eigen::Vector3d& t,
                                     double s) {
  std::vector<StampedPose> est = gt;
  for (StampedPose& p : est) {
    p.position = R.transpose() * (p.position - t) / s;
    p.orientation = Eigen::Quaterniond(R.transpose() * p.orientation.toRotationMatrix());
  }
  return est;
}

// A straight drive along x at 1 m/s: poses every 0.125 s and 0.125 m (exact in binary).
std::vector<StampedPose> straight(int n) {
  std::vector<StampedPose> poses;
  for (int k = 0; k < n; ++k) poses.push_back({kStart + k * 125'000'000LL, {0.125 * k, 0, 0}, Eigen::Quaterniond::Identity()});
  return poses;
}

// A pose at time t at the origin (Eigen's {} would leave it uninitialised).
StampedPose at(TimestampNs t) {
  StampedPose p;
  p.t_ns = t;
  return p;
}

EvalSettings settings_with(Alignment a) {
  EvalSettings s;
  s.alignment = a;
  return s;
}

std::string message_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const DataError& e) {
    return e.what();
  }
  return "(no DataError)";
}

}  // namespace

// ---- trajectories on disk ---------------------------------------------------------

TEST_CASE("TUM round trip keeps every nanosecond and the exact doubles", "[evaluation]") {
  TempDir dir("firebot-eval");
  std::vector<StampedPose> poses = helix(5);
  poses[1].t_ns = kStart + 236'444'415;  // ...579.999999999
  poses[2].t_ns = kStart + 236'444'417;  // ...580.000000001: carries into the seconds
  poses[3].t_ns = kStart + 300'000'000;
  poses[4].t_ns = kStart + 400'000'000;
  const fs::path file = dir.path() / "traj.tum";
  write_tum(file, poses);
  std::ifstream in(file);
  std::string header;
  std::getline(in, header);
  CHECK(header == "# timestamp[s] tx ty tz qx qy qz qw");
  std::string first;
  in >> first;
  CHECK(first == "1403636579.763555584");
  const auto back = read_trajectory(file);
  REQUIRE(back.size() == poses.size());
  for (std::size_t k = 0; k < poses.size(); ++k) {
    CHECK(back[k].t_ns == poses[k].t_ns);
    CHECK(back[k].position == poses[k].position);
    CHECK(back[k].orientation.angularDistance(poses[k].orientation) < 1e-12);
  }
}

TEST_CASE("read_trajectory tells seconds from nanoseconds and TUM from ASL", "[evaluation]") {
  TempDir dir("firebot-eval");
  write_text(dir.path() / "s.tum", "# comment\n\n1.5 1 2 3 0 0 0 1\n2.000000001 1 2 3 0 0 0 2\n");
  auto s = read_trajectory(dir.path() / "s.tum");
  REQUIRE(s.size() == 2);
  CHECK(s[0].t_ns == 1'500'000'000);
  CHECK(s[1].t_ns == 2'000'000'001);
  CHECK(s[1].orientation.w() == Approx(1.0));  // normalised from w = 2
  CHECK(s[0].position == Eigen::Vector3d(1, 2, 3));

  write_text(dir.path() / "ns.tum", "1403636579763555584 1 2 3 0 0 0 1\n1403636579813555584 1 2 3 0 0 0 1\n");
  auto ns = read_trajectory(dir.path() / "ns.tum");
  CHECK(ns[0].t_ns == kStart);
  CHECK(ns[1].t_ns == kStart + 50'000'000);

  // ASL: w x y z order, EuRoC's extra columns ignored, CRLF tolerated.
  write_text(dir.path() / "gt.csv",
             "#timestamp, p_x, p_y, p_z, q_w, q_x, q_y, q_z\r\n"
             "1403636579763555584, 1, 2, 3, 0, 1, 0, 0, 9, 9, 9, 9, 9, 9, 9, 9, 9\r\n"
             "1403636579813555584,4,5,6,1,0,0,0\r\n");
  auto asl = read_trajectory(dir.path() / "gt.csv");
  REQUIRE(asl.size() == 2);
  CHECK(asl[0].t_ns == kStart);
  CHECK(asl[0].orientation.x() == Approx(1.0));
  CHECK(asl[0].orientation.w() == Approx(0.0).margin(1e-15));
  CHECK(asl[1].position == Eigen::Vector3d(4, 5, 6));
}

TEST_CASE("malformed trajectories are DataErrors naming the file and line", "[evaluation]") {
  TempDir dir("firebot-eval");
  const std::string good = "1.0 0 0 0 0 0 0 1\n";
  struct Case {
    const char* name;
    std::string text;
    const char* expect;
  };
  const Case cases[] = {
      {"seven.tum", good + "2.0 0 0 0 0 0 1\n", ":2: expected 8"},
      {"nan.tum", good + "2.0 nan 0 0 0 0 0 1\n", ":2: expected 8"},
      {"inf.csv", "1,0,0,0,1,0,0,0\n2,0,inf,0,1,0,0,0\n", ":2: expected at least 8"},
      {"word.tum", "# header\n" + good + "2.0 0 0 x 0 0 0 1\n", ":3:"},
      {"back.tum", good + "0.5 0 0 0 0 0 0 1\n", ":2: timestamp"},
      {"same.tum", good + good, ":2: timestamp"},
      {"zero_q.tum", "1.0 0 0 0 0 0 0 0\n", ":1: quaternion of norm ~0"},
      {"empty.tum", "# only a comment\n\n", "no pose"},
      {"time.csv", "1.5,0,0,0,1,0,0,0\n", ":1:"},
  };
  for (const Case& c : cases) {
    write_text(dir.path() / c.name, c.text);
    const std::string m = message_of([&] { read_trajectory(dir.path() / c.name); });
    INFO(c.name << ": " << m);
    CHECK(m.find(c.name) != std::string::npos);
    CHECK(m.find(c.expect) != std::string::npos);
  }
  CHECK(message_of([&] { read_trajectory(dir.path() / "missing.tum"); }).find("missing.tum: cannot open") != std::string::npos);
  CHECK(message_of([&] { read_trajectory(dir.path()); }).find("is a folder") != std::string::npos);
  CHECK_THROWS_AS(write_tum(dir.path() / "no" / "such" / "folder.tum", helix(2)), DataError);
}

// ---- association --------------------------------------------------------------

TEST_CASE("association: nearest in time within the tolerance, one-to-one, monotonic", "[evaluation]") {
  std::vector<StampedPose> gt, est;
  for (int k = 0; k < 8; ++k)
    if (k != 4) gt.push_back(at(k * 50'000'000LL));  // gt at 0, 50, ..., 350 ms without 200 ms
  // est [ms]: -40 (before all gt), 3 (3 ms late), 80 (20 ms before 100), 100
  // (exact: takes 100 from 80), 200 (at the missing pose, 50 ms from 150 and
  // 250), 250 (exact), 262 (shares 250 and loses it), 349.
  for (TimestampNs t : {-40'000'000LL, 3'000'000LL, 80'000'000LL, 100'000'000LL, 200'000'000LL, 250'000'000LL, 262'000'000LL,
                        349'000'000LL})
    est.push_back(at(t));
  const IndexPairs pairs = associate(est, gt, 20'000'000);
  // gt indices: 0->0 ms, 1->50, 2->100, 3->150, 4->250, 5->300, 6->350.
  const IndexPairs expected = {{1, 0}, {3, 2}, {5, 4}, {7, 6}};
  CHECK(pairs == expected);
  // A wider tolerance reaches the missing pose's neighbours (the tie goes
  // to the earlier, 150 ms); -40 ms now reaches 0 ms but 3 ms is nearer.
  const IndexPairs wide = associate(est, gt, 60'000'000);
  const IndexPairs expected_wide = {{1, 0}, {3, 2}, {4, 3}, {5, 4}, {7, 6}};
  CHECK(wide == expected_wide);
  // Ties go to the earlier gt pose.
  const IndexPairs tie = associate({at(25'000'000LL)}, gt, 30'000'000);
  CHECK(tie == IndexPairs{{0, 0}});
  CHECK(associate({}, gt).empty());
  CHECK(associate(est, {}).empty());
}

// ---- alignment and ATE --------------------------------------------------------------

TEST_CASE("SE3 alignment recovers a known rotation and offset: ATE ~ 0", "[evaluation]") {
  const auto gt = helix(40);
  const Eigen::Matrix3d R = rot(0.3, -0.2, 1.1).toRotationMatrix();
  const Eigen::Vector3d t(5, -3, 2);
  const auto est = transformed(gt, R, t, 1.0);
  const TrajectoryEvaluation ev = evaluate_trajectories(est, gt, settings_with(Alignment::SE3));
  CHECK(ev.pairs.size() == 40);
  CHECK((ev.alignment.rotation - R).norm() < 1e-9);
  CHECK((ev.alignment.translation - t).norm() < 1e-9);
  CHECK(ev.alignment.scale == 1.0);
  CHECK(ev.lateral_spread_m > 1.0);  // the helix spans metres both ways
  CHECK(ev.ate.rmse < 1e-9);
  for (const RpeResult& r : ev.rpe) {
    CHECK(r.pairs > 0);
    CHECK(r.translation_m.max < 1e-9);
    CHECK(r.rotation_deg.max < 1e-5);
  }
  // Unaligned, the same estimate is metres off.
  CHECK(evaluate_trajectories(est, gt, settings_with(Alignment::None)).ate.rmse > 3.0);
}

TEST_CASE("Sim3 alignment recovers a known scale, SE3 cannot", "[evaluation]") {
  const auto gt = helix(40);
  const Eigen::Matrix3d R = rot(-0.4, 0.1, 2.5).toRotationMatrix();
  const Eigen::Vector3d t(-1, 7, 0.5);
  const auto est = transformed(gt, R, t, 2.5);  // the estimate is 2.5 times too small
  const TrajectoryEvaluation sim3 = evaluate_trajectories(est, gt, settings_with(Alignment::Sim3));
  CHECK(sim3.alignment.scale == Approx(2.5).epsilon(1e-10));
  CHECK((sim3.alignment.rotation - R).norm() < 1e-9);
  CHECK(sim3.ate.rmse < 1e-9);
  CHECK(sim3.rpe[0].translation_m.max < 1e-9);  // RPE on the scaled estimate
  CHECK(evaluate_trajectories(est, gt, settings_with(Alignment::SE3)).ate.rmse > 0.5);

  // An estimate that does not move has no scale.
  auto still = gt;
  for (StampedPose& p : still) p.position = Eigen::Vector3d(1, 1, 1);
  CHECK_THROWS_AS(evaluate_trajectories(still, gt, settings_with(Alignment::Sim3)), DataError);
}

TEST_CASE("a straight drive: positions leave the roll free, orientations fix it", "[evaluation]") {
  auto gt = straight(20);
  for (std::size_t k = 0; k < gt.size(); ++k) gt[k].orientation = rot(0.01 * k, 0, 0.02 * k);
  const Eigen::Matrix3d R = rot(0.5, 0.2, -1.0).toRotationMatrix();
  const Eigen::Vector3d t(1, 2, 3);
  const auto est = transformed(gt, R, t, 1.0);
  std::vector<Eigen::Vector3d> positions;
  for (const StampedPose& p : gt) positions.push_back(p.position);
  CHECK(lateral_spread(positions) < 1e-9);
  const AlignmentResult a = align_by_orientations(est, gt);
  CHECK((a.rotation - R).norm() < 1e-9);
  CHECK((a.translation - t).norm() < 1e-9);
  positions.push_back({0, 0.5, 0});
  CHECK(lateral_spread(positions) > 0.05);
}

TEST_CASE("ATE of hand-computed errors", "[evaluation]") {
  SECTION("errors 0.1, 0.2, 0.2, 0.5 without alignment") {
    auto gt = straight(4);
    auto est = gt;
    const double e[4] = {0.1, 0.2, 0.2, 0.5};
    for (int k = 0; k < 4; ++k) est[static_cast<std::size_t>(k)].position.y() += e[k];
    const TrajectoryEvaluation ev = evaluate_trajectories(est, gt, settings_with(Alignment::None));
    CHECK(ev.ate.rmse == Approx(std::sqrt(0.085)));  // (0.01 + 0.04 + 0.04 + 0.25) / 4
    CHECK(ev.ate.mean == Approx(0.25));
    CHECK(ev.ate.median == Approx(0.2));
    CHECK(ev.ate.max == Approx(0.5));
    CHECK(ev.ate.std == Approx(0.15));  // sqrt((0.0225 + 0.0025 + 0.0025 + 0.0625) / 4)
    CHECK(ev.path_length_m == Approx(0.375));
    CHECK(ev.duration_s == Approx(0.375));
  }
  SECTION("alternating +-d that no SE3 alignment can absorb: rmse exactly d") {
    // Poses in pairs at the same place, one d above and one d below: the
    // offsets are uncorrelated with the positions, so the best SE3 is the identity.
    const double d = 0.07;
    std::vector<StampedPose> gt, est;
    for (int k = 0; k < 20; ++k) {
      const double a = 0.3 * (k / 2);
      const Eigen::Vector3d p(4 * std::cos(a), 3 * std::sin(a), 0.1 * (k / 2));
      gt.push_back({kStart + k * 50'000'000LL, p, Eigen::Quaterniond::Identity()});
      est.push_back({kStart + k * 50'000'000LL, p + Eigen::Vector3d(0, 0, k % 2 ? -d : d), Eigen::Quaterniond::Identity()});
    }
    const TrajectoryEvaluation ev = evaluate_trajectories(est, gt, settings_with(Alignment::SE3));
    CHECK(ev.ate.rmse == Approx(d).epsilon(1e-9));
    CHECK(ev.ate.std == Approx(0).margin(1e-9));
    CHECK((ev.alignment.rotation - Eigen::Matrix3d::Identity()).norm() < 1e-9);
  }
}

TEST_CASE("error_stats: median of odd and even counts, empty", "[evaluation]") {
  CHECK(error_stats({3, 1, 2}).median == 2);
  CHECK(error_stats({4, 1, 3, 2}).median == 2.5);
  CHECK(error_stats({}).count == 0);
  const ErrorStats s = error_stats({3, 4});
  CHECK(s.rmse == Approx(std::sqrt(12.5)));
  CHECK(s.std == Approx(0.5));
}

TEST_CASE("too few associated poses is a DataError naming both files", "[evaluation]") {
  const auto gt = straight(10);
  auto est = gt;
  for (StampedPose& p : est) p.t_ns += 1'000'000'000'000LL;  // another clock
  const std::string m = message_of([&] { evaluate_trajectories(est, gt, {}, "my_est.tum", "their_gt.csv"); });
  CHECK(m.find("my_est.tum: only 0 of its 10 poses") != std::string::npos);
  CHECK(m.find("their_gt.csv") != std::string::npos);
  est.resize(2);
  for (StampedPose& p : est) p.t_ns -= 1'000'000'000'000LL;
  CHECK_THROWS_AS(evaluate_trajectories(est, gt, {}), DataError);
}

// ---- RPE --------------------------------------------------------------------------

TEST_CASE("RPE of a hand-computed scale error: 10 % per metre and per second", "[evaluation]") {
  const auto gt = straight(25);  // 3 m in 3 s
  auto est = gt;
  for (StampedPose& p : est) p.position *= 1.1;
  const TrajectoryEvaluation ev = evaluate_trajectories(est, gt, settings_with(Alignment::None));
  REQUIRE(ev.rpe.size() == 2);
  for (const RpeResult& r : ev.rpe) {
    INFO(r.delta.name());
    CHECK(r.pairs == 17);  // starts 0..16: pose i + 8 is 1 m and 1 s further
    CHECK(r.mean_spacing == Approx(1.0));
    CHECK(r.mean_path_m == Approx(1.0));
    CHECK(r.translation_m.rmse == Approx(0.1));
    CHECK(r.translation_m.max == Approx(0.1));
    CHECK(r.rotation_deg.rmse == Approx(0).margin(1e-9));
    REQUIRE(r.translation_rmse_per_m);
    CHECK(*r.translation_rmse_per_m == Approx(0.1));
  }
  // Sim3 removes a pure scale error.
  CHECK(evaluate_trajectories(est, gt, settings_with(Alignment::Sim3)).rpe[0].translation_m.max < 1e-9);
}

TEST_CASE("RPE rotation: a yaw drift of 2 deg/s is 2 deg per second", "[evaluation]") {
  const auto gt = straight(25);
  auto est = gt;
  for (std::size_t k = 0; k < est.size(); ++k) est[k].orientation = rot(0, 0, 2.0 * M_PI / 180 * 0.125 * k);
  const RpeResult r = relative_pose_error(gt, est, parse_delta("1s"));
  CHECK(r.pairs == 17);
  CHECK(r.rotation_deg.mean == Approx(2.0));
  CHECK(r.rotation_deg.max == Approx(2.0));
  // 0.5 s pairs: 1 deg.
  CHECK(relative_pose_error(gt, est, parse_delta("0.5s")).rotation_deg.rmse == Approx(1.0));
}

TEST_CASE("RPE drops pairs across a gap and splits around FFC windows", "[evaluation]") {
  auto gt = straight(49);  // 6 m, 6 s
  gt.erase(gt.begin() + 16, gt.begin() + 32);  // 2 s without poses after t = 1.875 s
  auto est = gt;
  const RpeResult r = relative_pose_error(gt, est, parse_delta("1s"));
  // 16 poses before the gap (starts 0..7 reach inside it), 17 after (starts 0..8 of them).
  CHECK(r.pairs == 8 + 9);
  CHECK(r.mean_spacing == Approx(1.0));

  const auto line = straight(25);
  auto noisy = line;
  for (std::size_t k = 12; k < noisy.size(); ++k) noisy[k].position.y() += 0.3;  // a jump at 1.5 s
  const TimeWindow freeze{kStart + 1'400'000'000, kStart + 1'450'000'000};
  const RpeResult split = relative_pose_error(line, noisy, parse_delta("1s"), {freeze});
  REQUIRE(split.ffc_touching_clear_translation);
  const auto& [touching, clear] = *split.ffc_touching_clear_translation;
  // Pairs (i, i + 8) whose span [i, i + 8] * 0.125 s holds 1.4..1.45 s: i = 4..11.
  CHECK(touching.count == 8);
  CHECK(clear.count == 9);
  CHECK(touching.mean == Approx(0.3));
  CHECK(clear.max == Approx(0).margin(1e-12));
  CHECK_FALSE(relative_pose_error(line, noisy, parse_delta("1m"), {freeze}).ffc_touching_clear_translation);
}

TEST_CASE("delta and alignment names", "[evaluation]") {
  CHECK(parse_delta("1m").unit == RpeDelta::Unit::Metres);
  CHECK(parse_delta("0.5S").unit == RpeDelta::Unit::Seconds);
  CHECK(parse_delta("2.0m").name() == "2m");
  for (const char* bad : {"", "m", "1", "-1m", "0s", "1 km", "xm", "nanm"}) {
    INFO(bad);
    CHECK_THROWS_AS(parse_delta(bad), ConfigError);
  }
  CHECK(parse_alignment("SIM3") == Alignment::Sim3);
  CHECK(to_string(Alignment::SE3) == "se3");
  CHECK_THROWS_WITH(parse_alignment("se2"), Catch::Contains("se3, sim3, none"));
}

// ---- files and json --------------------------------------------------------------------

TEST_CASE("evaluate_files: a dataset folder as ground truth, scene next to it, eval.json and eval.svg", "[evaluation]") {
  TempDir dir("firebot-eval");
  const fs::path dataset = dir.path() / "seq";
  auto gt = straight(25);
  for (StampedPose& p : gt) p.position += Eigen::Vector3d(2, 3, 0.5);
  fs::create_directories(dataset / "mav0" / "state_groundtruth_estimate0");
  {
    std::ofstream csv(dataset / "mav0" / "state_groundtruth_estimate0" / "data.csv");
    csv << "#timestamp, p_x, p_y, p_z, q_w, q_x, q_y, q_z\n";
    for (const StampedPose& p : gt) csv << p.t_ns << ',' << p.position.x() << ',' << p.position.y() << ",0.5,1,0,0,0\n";
  }
  const Json scene = {
      {"room", {{"length_x_m", 20.0}, {"width_y_m", 15.0}, {"height_z_m", 3.0}}},
      {"objects",
       {{{"name", "crate"}, {"shape", "box"}, {"center", {4, 4, 0.5}}, {"half_extents", {1, 0.5, 0.5}}, {"yaw_rad", 0.3}},
        {{"name", "pillar"}, {"shape", "vertical_cylinder"}, {"center_xy", {6, 2}}, {"radius", 0.25}, {"z_range", {0, 3}}}}},
      {"ffc_events", {{{"camera", 0}, {"t_start_ns", kStart + 1'400'000'000}, {"duration_s", 0.05}}}}};
  write_text(dataset / "scene.json", scene.dump());
  fs::create_directories(dir.path() / "run");
  write_tum(dir.path() / "run" / "est.tum", transformed(gt, rot(0, 0, 0.5).toRotationMatrix(), {1, 1, 0}, 1.0));

  EvalOptions options;
  options.estimate = dir.path() / "run" / "est.tum";
  options.groundtruth = dataset;
  const Json j = evaluate_files(options);
  CHECK(j["schema"] == "firebot.eval/1");
  CHECK(j["associated"] == 25);
  CHECK(j["ate"]["rmse"].get<double>() < 1e-6);
  CHECK(j["alignment"]["type"] == "se3");
  CHECK(j["alignment"]["rotation"].size() == 3);
  CHECK(j["path_length_m"].get<double>() == Approx(3.0));
  CHECK(j["groundtruth_file"].get<std::string>().find("state_groundtruth_estimate0") != std::string::npos);
  CHECK(j["frame"] == "camera");
  CHECK(j["groundtruth_derived"] == true);  // no groundtruth.tum: the body's through T_BS (identity)
  CHECK(j["groundtruth_interpolated"] == false);
  CHECK(j["scene_file"] == (dataset / "scene.json").string());
  CHECK(j["ffc_windows"] == 1);
  CHECK(j["rpe"]["1s"]["ffc"]["touching"]["pairs"] == 8);
  CHECK(j["rpe"]["1m"]["translation_percent"].get<double>() < 1e-6);
  REQUIRE(fs::exists(dir.path() / "run" / "eval.json"));
  CHECK(read_json_file((dir.path() / "run" / "eval.json").string()) == j);
  std::ifstream svg_in(dir.path() / "run" / "eval.svg");
  const std::string svg((std::istreambuf_iterator<char>(svg_in)), std::istreambuf_iterator<char>());
  CHECK(svg.rfind("<svg", 0) == 0);
  CHECK(svg.find("</svg>") != std::string::npos);
  CHECK(svg.find("<title>crate</title>") != std::string::npos);
  CHECK(svg.find("<title>pillar</title>") != std::string::npos);
  CHECK(svg.find("x [m]") != std::string::npos);
  CHECK(svg.find("y [m]") != std::string::npos);
  CHECK(svg.find("ground truth") != std::string::npos);

  // Another output folder; a scene that is not one is named.
  options.out_dir = dir.path() / "out" / "nested";
  options.settings.deltas = {parse_delta("2m")};
  const Json k = evaluate_files(options);
  CHECK(k["rpe"].size() == 1);
  CHECK(fs::exists(options.out_dir / "eval.svg"));
  write_text(dir.path() / "bad_scene.json", R"({"ffc_events": 3, "objects": []})");
  options.scene = dir.path() / "bad_scene.json";
  CHECK(message_of([&] { evaluate_files(options); }).find("bad_scene.json: \"ffc_events\" is not an array") != std::string::npos);
}

TEST_CASE("find_groundtruth and find_scene know both dataset layouts", "[evaluation]") {
  TempDir dir("firebot-eval");
  write_text(dir.path() / "tum" / "groundtruth.tum", "1.0 0 0 0 0 0 0 1\n");
  write_text(dir.path() / "tum" / "scene.json", "{}");
  CHECK(find_groundtruth(dir.path() / "tum") == dir.path() / "tum" / "groundtruth.tum");
  CHECK(find_scene(dir.path() / "tum" / "groundtruth.tum") == dir.path() / "tum" / "scene.json");
  const fs::path asl = dir.path() / "asl" / "mav0" / "state_groundtruth_estimate0" / "data.csv";
  write_text(asl, "1,0,0,0,1,0,0,0\n");
  CHECK(find_groundtruth(dir.path() / "asl") == asl);
  CHECK(find_scene(asl).empty());
  // With both files each frame finds its own: the camera TUM, the body ASL.
  write_text(dir.path() / "asl" / "groundtruth.tum", "1.0 0 0 0 0 0 0 1\n");
  CHECK(find_groundtruth(dir.path() / "asl", TrajectoryFrame::Camera) == dir.path() / "asl" / "groundtruth.tum");
  CHECK(find_groundtruth(dir.path() / "asl", TrajectoryFrame::Body) == asl);
  CHECK(find_groundtruth(dir.path() / "tum", TrajectoryFrame::Body) == dir.path() / "tum" / "groundtruth.tum");
  write_text(dir.path() / "asl" / "scene.json", "{}");
  CHECK(find_scene(asl) == dir.path() / "asl" / "scene.json");
  fs::create_directories(dir.path() / "empty");
  CHECK(message_of([&] { find_groundtruth(dir.path() / "empty"); }).find("no ground truth") != std::string::npos);
  CHECK(message_of([&] { find_groundtruth(dir.path() / "nothing"); }).find("does not exist") != std::string::npos);
}

// ---- map evaluation ---------------------------------------------------------------------

TEST_CASE("point-to-surface distances of boxes and cylinders", "[evaluation]") {
  const SceneBox box{"b", {1, 2, 3}, {2, 1, 0.5}, M_PI / 6, false};
  const Eigen::Vector3d ax(std::cos(M_PI / 6), std::sin(M_PI / 6), 0);  // the box's own x axis
  const Eigen::Vector3d ay(-std::sin(M_PI / 6), std::cos(M_PI / 6), 0);
  CHECK(distance_to_surface(box, box.center) == Approx(0.5));                          // inside: to the top and bottom
  CHECK(distance_to_surface(box, box.center + 2.3 * ax) == Approx(0.3));               // outside, in front of a face
  CHECK(distance_to_surface(box, box.center + 1.9 * ax) == Approx(0.1));               // inside, near that face
  CHECK(distance_to_surface(box, box.center + 2.3 * ax + 1.4 * ay) == Approx(0.5));   // beyond an edge: (0.3, 0.4)
  CHECK(distance_to_surface(box, box.center + Eigen::Vector3d(0, 0, 0.5)) == Approx(0).margin(1e-12));

  const SceneCylinder c{"c", 5, 5, 0.5, 0, 2, false};
  CHECK(distance_to_surface(c, {5.8, 5, 1}) == Approx(0.3));       // beside
  CHECK(distance_to_surface(c, {5.2, 5, 1}) == Approx(0.3));       // inside, to the side
  CHECK(distance_to_surface(c, {5, 5, 0.1}) == Approx(0.1));       // inside, to the bottom cap
  CHECK(distance_to_surface(c, {5, 5.1, 2.4}) == Approx(0.4));     // above the top cap
  CHECK(distance_to_surface(c, {5.8, 5, 2.4}) == Approx(0.5));     // beyond the rim: (0.3, 0.4)

  SceneGeometry scene;  // the room 20 x 15 x 3 with the two
  scene.boxes.push_back(box);
  scene.cylinders.push_back(c);
  CHECK(distance_to_scene(scene, {10, 10, 1.2}) == Approx(1.2));   // floor
  CHECK(distance_to_scene(scene, {19.9, 10, 1.5}) == Approx(0.1)); // a wall
  CHECK(distance_to_scene(scene, {10, 10, 3.5}) == Approx(0.5));   // above the ceiling: outside the room box
  CHECK(distance_to_scene(scene, {5.8, 5, 1}) == Approx(0.3));     // the cylinder
}

TEST_CASE("map_error_stats: median, nearest-rank p90, shares", "[evaluation]") {
  std::vector<double> d;
  for (int k = 1; k <= 20; ++k) d.push_back(0.01 * k);  // 1..20 cm
  const MapErrorStats m = map_error_stats(d);
  CHECK(m.points == 20);
  CHECK(m.median == Approx(0.105));
  CHECK(m.p90 == Approx(0.18));  // the 18th of 20
  CHECK(m.within_5cm == Approx(0.25));
  CHECK(m.within_10cm == Approx(0.5));
  CHECK(m.within_25cm == Approx(1.0));
  CHECK(m.max == Approx(0.2));
  CHECK(map_error_stats({}).points == 0);
}

namespace {

// A PLY as the SLAM writes it: float x y z, float intensity, uint observations, uint map_id.
void write_slam_ply(const fs::path& file, const std::vector<Eigen::Vector3d>& points, std::size_t declared) {
  std::ofstream out(file, std::ios::binary);
  out << "ply\nformat binary_little_endian 1.0\ncomment firebot map\nelement vertex " << declared
      << "\nproperty float x\nproperty float y\nproperty float z\nproperty float intensity\n"
         "property uint observations\nproperty uint map_id\nend_header\n";
  for (const Eigen::Vector3d& p : points) {
    const float xyz[4] = {static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()), 0.5f};
    const std::uint32_t extra[2] = {3, 7};
    out.write(reinterpret_cast<const char*>(xyz), sizeof xyz);
    out.write(reinterpret_cast<const char*>(extra), sizeof extra);
  }
}

}  // namespace

TEST_CASE("PLY points: binary as the SLAM writes it, ASCII, and malformed files", "[evaluation]") {
  TempDir dir("firebot-eval");
  const std::vector<Eigen::Vector3d> points = {{1, 2, 3}, {-0.5, 0.25, 8}, {1e3, 0, -2}};
  write_slam_ply(dir.path() / "map.ply", points, points.size());
  const auto back = read_ply_points(dir.path() / "map.ply");
  REQUIRE(back.size() == 3);
  for (std::size_t k = 0; k < 3; ++k) CHECK(back[k] == points[k]);

  write_text(dir.path() / "ascii.ply",
             "ply\nformat ascii 1.0\nelement camera 1\nproperty uchar id\nelement vertex 2\nproperty uchar r\n"
             "property double x\nproperty double y\nproperty double z\nelement face 0\n"
             "property list uchar int vertex_indices\nend_header\n7\n255 1.5 2.5 3.5\n0 -1 -2 -3\n");
  const auto ascii = read_ply_points(dir.path() / "ascii.ply");
  REQUIRE(ascii.size() == 2);
  CHECK(ascii[0] == Eigen::Vector3d(1.5, 2.5, 3.5));
  CHECK(ascii[1] == Eigen::Vector3d(-1, -2, -3));

  write_slam_ply(dir.path() / "short.ply", points, 4);
  CHECK(message_of([&] { read_ply_points(dir.path() / "short.ply"); }).find("short.ply: PLY truncated") != std::string::npos);
  write_slam_ply(dir.path() / "nan.ply", {{NAN, 0, 0}}, 1);
  CHECK(message_of([&] { read_ply_points(dir.path() / "nan.ply"); }).find("non-finite") != std::string::npos);
  const std::pair<const char*, const char*> bad[] = {
      {"magic.ply", "plx\n"},
      {"noend.ply", "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\n"},
      {"type.ply", "ply\nformat ascii 1.0\nelement vertex 0\nproperty quad x\nend_header\n"},
      {"noz.ply", "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\nend_header\n"},
      {"novertex.ply", "ply\nformat ascii 1.0\nelement face 0\nend_header\n"},
      {"intx.ply", "ply\nformat ascii 1.0\nelement vertex 0\nproperty int x\nproperty float y\nproperty float z\nend_header\n"},
      {"word.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 a 3\n"},
      {"huge.ply", "ply\nformat ascii 1.0\nelement vertex 999999999999\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n"},
  };
  for (const auto& [name, text] : bad) {
    write_text(dir.path() / name, text);
    const std::string m = message_of([&] { read_ply_points(dir.path() / name); });
    INFO(m);
    CHECK(m.find(name) != std::string::npos);
  }
  CHECK(message_of([&] { read_ply_points(dir.path() / "absent.ply"); }).find("absent.ply: cannot open") != std::string::npos);
}

TEST_CASE("scene geometry from scene.json: every field checked, same as the live Scene", "[evaluation]") {
  const Json scene = {{"objects",
                       {{{"name", "a"}, {"shape", "box"}, {"center", {1, 2, 3}}, {"half_extents", {1, 1, 1}}, {"yaw_rad", 0.2}, {"fire", true}},
                        {{"shape", "vertical_cylinder"}, {"center_xy", {6, 2}}, {"radius", 0.25}, {"z_range", {0, 3}}}}}};
  const SceneGeometry g = scene_geometry_from_json(scene, "s.json");
  REQUIRE(g.boxes.size() == 1);
  CHECK(g.boxes[0].fire);
  CHECK(g.boxes[0].yaw == 0.2);
  REQUIRE(g.cylinders.size() == 1);
  CHECK(g.cylinders[0].z1 == 3);
  CHECK(g.room == Eigen::Vector3d(20, 15, 3));
  Json bad = scene;
  bad["objects"][0]["center"] = {1, 2};
  CHECK_THROWS_WITH(scene_geometry_from_json(bad, "s.json"), Catch::Contains("s.json: objects[0] (a): needs \"center\" as 3"));
  bad = scene;
  bad["objects"][1]["shape"] = "sphere";
  CHECK_THROWS_WITH(scene_geometry_from_json(bad, "s.json"), Catch::Contains("unknown \"shape\" \"sphere\""));
  CHECK_THROWS_AS(scene_geometry_from_json(Json::object(), "s.json"), DataError);
}

TEST_CASE("scene.json's objects give the live simulator Scene's geometry", "[evaluation]") {
  const sim::Scene scene(sim::preset_options("tiny"));
  const SceneGeometry live = scene_geometry(scene);
  const SceneGeometry recorded = scene_geometry_from_json(Json::parse(scene.to_json().dump()), "scene.json");
  CHECK(live.boxes.size() > 10);
  REQUIRE(recorded.boxes.size() == live.boxes.size());
  REQUIRE(recorded.cylinders.size() == live.cylinders.size());
  CHECK(recorded.room == live.room);
  for (std::size_t k = 0; k < live.boxes.size(); ++k) {
    INFO(live.boxes[k].name);
    CHECK(recorded.boxes[k].name == live.boxes[k].name);
    CHECK(recorded.boxes[k].center == live.boxes[k].center);
    CHECK(recorded.boxes[k].half == live.boxes[k].half);
    CHECK(recorded.boxes[k].yaw == live.boxes[k].yaw);
    CHECK(recorded.boxes[k].fire == live.boxes[k].fire);
  }
  for (std::size_t k = 0; k < live.cylinders.size(); ++k) {
    CHECK(recorded.cylinders[k].radius == live.cylinders[k].radius);
    CHECK(recorded.cylinders[k].z1 == live.cylinders[k].z1);
    CHECK(recorded.cylinders[k].fire == live.cylinders[k].fire);
  }
}

TEST_CASE("eval-map: synthetic map points at known distances, through a known SE3", "[evaluation]") {
  TempDir dir("firebot-eval");
  // The scene: one crate; the SLAM frame is the world turned by 0.7 rad and shifted.
  const SceneBox crate{"crate", {10, 7, 1}, {1, 1, 1}, 0.4, false};
  const Json scene = {{"objects",
                       {{{"name", "crate"}, {"shape", "box"}, {"center", {10, 7, 1}}, {"half_extents", {1, 1, 1}}, {"yaw_rad", 0.4}}}}};
  write_text(dir.path() / "scene.json", scene.dump());
  const Eigen::Matrix3d R = rot(0.1, -0.05, 0.7).toRotationMatrix();
  const Eigen::Vector3d t(3, 4, 0.5);
  std::vector<StampedPose> gt;
  for (int k = 0; k < 30; ++k)
    gt.push_back({kStart + k * 50'000'000LL, {5 + 0.3 * k, 3 + 0.1 * k * std::sin(0.3 * k), 0.5 + 0.01 * k}, rot(0, 0, 0.05 * k)});
  write_tum(dir.path() / "gt.tum", gt);
  write_tum(dir.path() / "traj.tum", transformed(gt, R, t, 1.0));
  // Points 1, 2, 4, 8, 16, 32 cm outside the crate's +x face (in the world),
  // and 3 cm inside its top: distances chosen so every statistic is known.
  const Eigen::Vector3d ax(std::cos(0.4), std::sin(0.4), 0);
  std::vector<Eigen::Vector3d> world;
  for (double d : {0.01, 0.02, 0.04, 0.08, 0.16, 0.32}) world.push_back(crate.center + (1 + d) * ax + Eigen::Vector3d(0, 0, 0.2));
  world.push_back(crate.center + Eigen::Vector3d(0.1, 0.1, 0.97));
  std::vector<Eigen::Vector3d> slam_points;
  for (const Eigen::Vector3d& p : world) slam_points.push_back(R.transpose() * (p - t));
  write_slam_ply(dir.path() / "map.ply", slam_points, slam_points.size());

  MapEvalOptions options;
  options.map = dir.path() / "map.ply";
  options.trajectory = dir.path() / "traj.tum";
  options.groundtruth = dir.path() / "gt.tum";  // scene.json found next to it
  const Json j = evaluate_map_files(options);
  CHECK(j["schema"] == "firebot.eval_map/1");
  CHECK(j["points"] == 7);
  CHECK(j["outside_room"] == 0);
  CHECK(j["trajectory_ate"]["rmse"].get<double>() < 1e-9);
  const double tol = 2e-6;  // float storage of the points
  CHECK(j["distance_m"]["median"].get<double>() == Approx(0.04).margin(tol));  // 1 2 3 4 8 16 32 cm
  CHECK(j["distance_m"]["p90"].get<double>() == Approx(0.32).margin(tol));     // rank ceil(6.3) = 7
  CHECK(j["distance_m"]["max"].get<double>() == Approx(0.32).margin(tol));
  CHECK(j["distance_m"]["mean"].get<double>() == Approx(0.66 / 7).margin(tol));
  CHECK(j["within_5cm"].get<double>() == Approx(4.0 / 7));
  CHECK(j["within_10cm"].get<double>() == Approx(5.0 / 7));
  CHECK(j["within_25cm"].get<double>() == Approx(6.0 / 7));
  CHECK(fs::exists(dir.path() / "eval_map.json"));

  CHECK(j["alignment"]["from"] == "positions");
  CHECK(j["alignment"]["rotation"][0][0].get<double>() == Approx(R(0, 0)));

  // A straight trajectory: the alignment comes from the orientations, and the
  // distances are the same.
  std::vector<StampedPose> line;
  for (int k = 0; k < 30; ++k) line.push_back({kStart + k * 50'000'000LL, {5 + 0.1 * k, 3, 0.5}, rot(0.01 * k, 0, 0.03 * k)});
  write_tum(dir.path() / "line_gt.tum", line);
  write_tum(dir.path() / "line.tum", transformed(line, R, t, 1.0));
  options.trajectory = dir.path() / "line.tum";
  options.groundtruth = dir.path() / "line_gt.tum";
  options.out_dir = dir.path() / "line";
  const Json l = evaluate_map_files(options);
  CHECK(l["alignment"]["from"] == "orientations");
  CHECK(l["distance_m"]["median"].get<double>() == Approx(0.04).margin(tol));
  CHECK(l["distance_m"]["max"].get<double>() == Approx(0.32).margin(tol));

  // Without the alignment the same points are far off.
  options.alignment = Alignment::None;
  options.out_dir = dir.path() / "none";
  CHECK(evaluate_map_files(options)["distance_m"]["median"].get<double>() > 0.3);
  // No scene anywhere: named.
  fs::remove(dir.path() / "scene.json");
  CHECK(message_of([&] { evaluate_map_files(options); }).find("--scene") != std::string::npos);
}
