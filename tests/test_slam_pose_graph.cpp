// SE3 pose-graph optimisation (slam/pose_graph.h): the relative-pose factor's
// Jacobians against numeric ones on the pose manifold, a hand-solvable
// graph, a drifted square loop closed by one loop edge, bad input, and the
// essential graph of a small map written back onto it.

// slam/pose_graph_factor.h includes Ceres, and with it glog, whose
// CHECK(condition) aborts instead of reporting to Catch: it comes first and
// its CHECK is dropped before Catch defines its own.
#include "slam/pose_graph_factor.h"  // first: glog's CHECK, then Catch's
#undef CHECK
#include "slam/ceres_factors.h"
#include "slam/optimizer.h"
#include "slam/pose_graph.h"

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <random>
#include <vector>

#include "tests/slam_fixtures.h"

namespace firebot::slam {
namespace {

using testing::uniform;

constexpr double kDeg = M_PI / 180.0;

Pose make_pose(const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  Pose T = Pose::Identity();
  T.linear() = R;
  T.translation() = t;
  return T;
}

Pose random_pose(std::mt19937_64& rng, double max_angle_rad, double max_translation) {
  const Eigen::Vector3d axis(uniform(rng, -1, 1), uniform(rng, -1, 1), uniform(rng, -1, 1));
  const Eigen::Vector3d t(uniform(rng, -1, 1), uniform(rng, -1, 1), uniform(rng, -1, 1));
  return make_pose(exp_so3(axis.normalized() * uniform(rng, 0, max_angle_rad)), t * max_translation);
}

double rotation_error_deg(const Pose& a, const Pose& b) {
  return log_so3(a.rotation() * b.rotation().transpose()).norm() / kDeg;
}

// Camera centres (T_wc's translation): T_cw's translation mixes the rotation in.
double centre_error(const Pose& a, const Pose& b) {
  return (a.inverse().translation() - b.inverse().translation()).norm();
}

// ---- the factor ------------------------------------------------------------------------

TEST_CASE("relative-pose factor: Jet Jacobians agree with numeric ones on the manifold", "[slam][pose_graph]") {
  const PoseManifold manifold;
  std::mt19937_64 rng(3);
  double worst = 0;
  for (int trial = 0; trial < 20; ++trial) {
    const Pose T_from = random_pose(rng, 3.0, 5.0), T_to = random_pose(rng, 3.0, 5.0);
    // A measurement off the estimate, so the residual is not zero.
    const Pose measured = random_pose(rng, 0.3, 0.5) * T_to * T_from.inverse();
    const RelativePoseFactor factor(measured, uniform(rng, 0.5, 4.0));
    REQUIRE(factor.num_residuals() == 6);
    REQUIRE(factor.parameter_block_sizes() == std::vector<int>{7, 7});
    double x[2][7];
    pose_to_array(T_from, x[0]);
    pose_to_array(T_to, x[1]);
    const double* params[2] = {x[0], x[1]};
    double r[6], r_plain[6], j[2][6 * 7];
    double* jacobians[2] = {j[0], j[1]};
    REQUIRE(factor.Evaluate(params, r, jacobians));
    REQUIRE(factor.Evaluate(params, r_plain, nullptr));
    for (int i = 0; i < 6; ++i) CHECK(r_plain[i] == Approx(r[i]).margin(1e-12));

    const double h = 1e-6;
    for (int block = 0; block < 2; ++block) {
      for (int i = 0; i < 6; ++i) CHECK(j[block][i * 7 + 6] == 0.0);  // the ambient 7th column
      Eigen::Matrix<double, 6, 6> numeric, analytic;
      for (int k = 0; k < 6; ++k) {
        double delta[6] = {0, 0, 0, 0, 0, 0}, xp[7], xm[7], rp[6], rm[6];
        delta[k] = h;
        manifold.Plus(x[block], delta, xp);
        delta[k] = -h;
        manifold.Plus(x[block], delta, xm);
        const double* pp[2] = {block == 0 ? xp : x[0], block == 1 ? xp : x[1]};
        const double* pm[2] = {block == 0 ? xm : x[0], block == 1 ? xm : x[1]};
        factor.Evaluate(pp, rp, nullptr);
        factor.Evaluate(pm, rm, nullptr);
        for (int i = 0; i < 6; ++i) numeric(i, k) = (rp[i] - rm[i]) / (2 * h);
      }
      for (int i = 0; i < 6; ++i)
        for (int c = 0; c < 6; ++c) analytic(i, c) = j[block][i * 7 + c];
      const double e = (analytic - numeric).norm() / analytic.norm();
      INFO("trial " << trial << " block " << block << "\nJet\n" << analytic << "\nnumeric\n" << numeric);
      CHECK(e < 1e-6);
      worst = std::max(worst, e);
    }
  }
  INFO("worst relative Jacobian error " << worst);
  CHECK(worst < 1e-6);
}

TEST_CASE("relative-pose factor: zero residual and Jacobians at identity error", "[slam][pose_graph]") {
  std::mt19937_64 rng(5);
  const Pose T_from = random_pose(rng, 2.0, 3.0), T_to = random_pose(rng, 2.0, 3.0);
  // Exactly the estimate: the residual is zero, where the rotation's log is
  // at its singular-looking branch; the Jacobian must still be finite.
  const RelativePoseFactor factor(T_to * T_from.inverse(), 1.0);
  double x[2][7];
  pose_to_array(T_from, x[0]);
  pose_to_array(T_to, x[1]);
  const double* params[2] = {x[0], x[1]};
  double r[6], j[2][42];
  double* jacobians[2] = {j[0], j[1]};
  REQUIRE(factor.Evaluate(params, r, jacobians));
  for (double v : r) CHECK(std::abs(v) < 1e-9);
  CHECK(std::all_of(j[0], j[0] + 42, [](double v) { return std::isfinite(v); }));
  CHECK(std::all_of(j[1], j[1] + 42, [](double v) { return std::isfinite(v); }));
}

// ---- optimisation ----------------------------------------------------------------------

TEST_CASE("pose graph: one fixed pose and one edge give the free pose the measurement", "[slam][pose_graph]") {
  PoseGraph graph;
  const Pose fixed = make_pose(exp_so3(Eigen::Vector3d(0.1, -0.2, 0.3)), Eigen::Vector3d(1, 2, 3));
  const Pose T_to_from = make_pose(exp_so3(Eigen::Vector3d(0.0, 0.4, -0.1)), Eigen::Vector3d(-0.5, 0.2, 2.0));
  graph.poses = {fixed, Pose::Identity()};  // the free pose starts far off
  graph.fixed = {true, false};
  graph.edges = {{0, 1, T_to_from, 1.0}};
  const PoseGraphResult result = optimise_pose_graph(graph);
  const Pose expected = T_to_from * fixed;  // T_cw[1] = T_to_from * T_cw[0]
  INFO("cost " << result.initial_cost << " -> " << result.final_cost << " in " << result.iterations << " steps");
  CHECK(result.converged);
  CHECK(result.initial_cost > 0.1);
  CHECK(result.final_cost < 1e-15);  // measured 3.6e-20: rounding
  CHECK((graph.poses[1].matrix() - expected.matrix()).norm() < 1e-9);
  CHECK((graph.poses[0].matrix() - fixed.matrix()).norm() == 0.0);  // the fixed pose stays, bit for bit
}

// A square of 10 m sides driven in 1 m steps (40 poses, turning 90 degrees
// at each corner), the camera looking along the direction of travel.
std::vector<Pose> square_loop_T_wc() {
  Eigen::Matrix3d camera_in_body;  // camera z forward = body x, camera x = -body y, camera y = -body z
  camera_in_body << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  const Eigen::Vector2d corners[4] = {{0, 0}, {10, 0}, {10, 10}, {0, 10}};
  std::vector<Pose> T_wc;
  for (int i = 0; i < 40; ++i) {
    const int side = i / 10, step = i % 10;
    const double yaw = side * 90 * kDeg;
    const Eigen::Vector2d p = corners[side] + step * Eigen::Vector2d(std::cos(yaw), std::sin(yaw));
    const Eigen::Matrix3d R = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() * camera_in_body;
    T_wc.push_back(make_pose(R, Eigen::Vector3d(p.x(), p.y(), 1.5)));
  }
  return T_wc;
}

double max_centre_error(const std::vector<Pose>& T_cw, const std::vector<Pose>& truth_T_cw) {
  double worst = 0;
  for (std::size_t i = 0; i < T_cw.size(); ++i) worst = std::max(worst, centre_error(T_cw[i], truth_T_cw[i]));
  return worst;
}

double max_rotation_error_deg(const std::vector<Pose>& T_cw, const std::vector<Pose>& truth_T_cw) {
  double worst = 0;
  for (std::size_t i = 0; i < T_cw.size(); ++i) worst = std::max(worst, rotation_error_deg(T_cw[i], truth_T_cw[i]));
  return worst;
}

TEST_CASE("pose graph: one loop edge removes the drift of a square loop's odometry", "[slam][pose_graph]") {
  const std::vector<Pose> truth_wc = square_loop_T_wc();
  const std::size_t n = truth_wc.size();
  std::vector<Pose> truth(n);
  for (std::size_t i = 0; i < n; ++i) truth[i] = truth_wc[i].inverse();

  // Odometry that turns 1 degree too far left and overestimates distances by 1 %
  // at every step (camera -y is up), chained from the true first pose.
  const Eigen::Matrix3d yaw_drift = exp_so3(Eigen::Vector3d(0, -1 * kDeg, 0));
  PoseGraph graph;
  graph.poses = {truth[0]};
  for (std::size_t i = 0; i + 1 < n; ++i) {
    const Pose motion = truth_wc[i].inverse() * truth_wc[i + 1];  // in camera i
    const Pose drifted = make_pose(motion.rotation() * yaw_drift, 1.01 * motion.translation());
    const Pose T_to_from = drifted.inverse();
    graph.edges.push_back({static_cast<int>(i), static_cast<int>(i + 1), T_to_from, 1.0});
    graph.poses.push_back(T_to_from * graph.poses.back());
  }
  // The loop closure: the last pose seen again from the first, with the true relative pose.
  graph.edges.push_back({static_cast<int>(n - 1), 0, truth[0] * truth[n - 1].inverse(), 1.0});
  graph.fixed.assign(n, false);
  graph.fixed[0] = true;

  const double before = max_centre_error(graph.poses, truth);
  const double rotation_before = max_rotation_error_deg(graph.poses, truth);
  const PoseGraphResult result = optimise_pose_graph(graph, 50);
  const double after = max_centre_error(graph.poses, truth);
  const double rotation_after = max_rotation_error_deg(graph.poses, truth);
  INFO("max camera-centre error " << before << " m -> " << after << " m, max rotation error " << rotation_before
                                  << " -> " << rotation_after << " deg; cost " << result.initial_cost << " -> "
                                  << result.final_cost << " in " << result.iterations << " steps");
  // Measured: 4.05 m and 39 degrees before, 0.154 m (3.8 % of it) and
  // 0.92 degrees after; cost 8.43 -> 0.0058 in 6 steps. What is left is the
  // loop's 39 degrees shared out over 41 equally weighted edges, each
  // rotation residual trading against the translations (0.115 m of it with
  // exact odometry scale), and the 1 % scale error, which a closed loop
  // barely sees (a 1 % larger square closes too, but for the loop edge's 1 cm).
  CHECK(before > 3.5);
  CHECK(rotation_before > 35.0);
  CHECK(after < 0.1 * before);
  CHECK(after < 0.2);
  CHECK(rotation_after < 1.5);
  CHECK(result.converged);
  CHECK(result.final_cost < 0.01 * result.initial_cost);
}

// ---- bad input ---------------------------------------------------------------------------

PoseGraph two_pose_graph() {
  PoseGraph graph;
  graph.poses = {Pose::Identity(), Pose::Identity()};
  graph.fixed = {true, false};
  graph.edges = {{0, 1, Pose::Identity(), 1.0}};
  return graph;
}

TEST_CASE("pose graph: bad input throws PoseGraphError naming the problem", "[slam][pose_graph]") {
  using Catch::Matchers::Contains;
  SECTION("edge index out of range") {
    PoseGraph graph = two_pose_graph();
    graph.edges.push_back({1, 2, Pose::Identity(), 1.0});
    CHECK_THROWS_AS(optimise_pose_graph(graph), PoseGraphError);
    CHECK_THROWS_WITH(optimise_pose_graph(graph),
                      "pose graph: edge 1 (1 -> 2) names a pose that does not exist (the graph has 2 poses)");
    graph.edges.back() = {-1, 0, Pose::Identity(), 1.0};
    CHECK_THROWS_AS(optimise_pose_graph(graph), PoseGraphError);
  }
  SECTION("fixed flags of another size") {
    PoseGraph graph = two_pose_graph();
    graph.fixed = {true};
    CHECK_THROWS_WITH(optimise_pose_graph(graph), Contains("1 fixed flags for 2 poses"));
  }
  SECTION("nothing fixed") {
    PoseGraph graph = two_pose_graph();
    graph.fixed = {false, false};
    CHECK_THROWS_WITH(optimise_pose_graph(graph), Contains("include no fixed pose"));
    // A second part without a fixed pose is as bad as a whole graph without one.
    graph.fixed = {true, false};
    graph.poses.resize(4, Pose::Identity());
    graph.fixed.resize(4, false);
    graph.edges.push_back({2, 3, Pose::Identity(), 1.0});
    CHECK_THROWS_WITH(optimise_pose_graph(graph), Contains("pose 2 include no fixed pose"));
  }
  SECTION("a weight that is not positive, a self edge, a pose that is not rigid") {
    PoseGraph graph = two_pose_graph();
    graph.edges[0].weight = 0;
    CHECK_THROWS_WITH(optimise_pose_graph(graph), Contains("weight 0"));
    graph.edges[0].weight = std::nan("");
    CHECK_THROWS_AS(optimise_pose_graph(graph), PoseGraphError);
    graph = two_pose_graph();
    graph.edges[0].to = 0;
    CHECK_THROWS_WITH(optimise_pose_graph(graph), Contains("joins a pose to itself"));
    graph = two_pose_graph();
    graph.poses[1].linear() *= 2.0;
    CHECK_THROWS_WITH(optimise_pose_graph(graph), Contains("pose 1 is not a finite rigid motion"));
  }
  SECTION("the graph is left untouched") {
    PoseGraph graph = two_pose_graph();
    graph.poses[1].translation() = Eigen::Vector3d(1, 2, 3);
    graph.edges.push_back({0, 5, Pose::Identity(), 1.0});
    CHECK_THROWS_AS(optimise_pose_graph(graph), PoseGraphError);
    CHECK(graph.poses[1].translation() == Eigen::Vector3d(1, 2, 3));
  }
}

// ---- the essential graph of a map ----------------------------------------------------------

// Four keyframes a metre apart along x, each with ten free keypoint slots.
void add_four_keyframes(Map& map) {
  for (Id id = 1; id <= 4; ++id) {
    KeyFrame& k = map.keyframes()[id];
    k.id = id;
    k.T_cw = make_pose(exp_so3(Eigen::Vector3d(0, 0.05 * static_cast<double>(id), 0)),
                       Eigen::Vector3d(-static_cast<double>(id), 0, 0));
    k.points.assign(10, 0);
  }
}

void add_point(Map& map, Id id, const Eigen::Vector3d& position, Id reference, const std::vector<Id>& keyframes) {
  MapPoint& p = map.points()[id];
  p.id = id;
  p.position = position;
  p.reference_keyframe = reference;
  for (Id k : keyframes) {
    const std::vector<Id>& slots = map.keyframe(k)->points;
    const int free_slot = static_cast<int>(std::find(slots.begin(), slots.end(), Id{0}) - slots.begin());
    map.add_observation(id, k, free_slot);
  }
}

// The keyframes and these points (a Map is neither copied nor moved: it
// holds its mutex). Shared points: 1-2: A B C (3), 2-3: A D E (3), 1-3: A F
// (2), keyframe 4 none.
void build_covisible_map(Map& map) {
  add_four_keyframes(map);
  add_point(map, 11, {0.5, 0.2, 5}, 1, {1, 2, 3});  // A
  add_point(map, 12, {1.0, -0.3, 6}, 1, {1, 2});    // B
  add_point(map, 13, {1.5, 0.4, 4}, 2, {1, 2});     // C
  add_point(map, 14, {2.5, 0.1, 7}, 2, {2, 3});     // D
  add_point(map, 15, {3.0, -0.2, 5}, 3, {2, 3});    // E
  add_point(map, 16, {2.0, 0.3, 8}, 99, {3, 1});    // F: its reference keyframe is gone
  add_point(map, 17, {4.5, 0.0, 6}, 4, {4});        // G: keyframe 4 alone
  add_point(map, 18, {4.0, 1.0, 6}, 4, {4});        // bad: must not move
  map.point(18)->bad = true;
}

std::vector<std::pair<int, int>> edge_pairs(const PoseGraph& graph) {
  std::vector<std::pair<int, int>> pairs;
  for (const auto& e : graph.edges) pairs.emplace_back(e.from, e.to);
  return pairs;
}

TEST_CASE("essential graph: spanning tree, strong covisibility and loop edges", "[slam][pose_graph]") {
  Map map(0);
  build_covisible_map(map);
  const Pose loop = make_pose(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.5, 0, 0));
  EssentialGraphOptions options;
  options.min_shared = 2;
  const EssentialGraph essential = essential_graph(map, {{4, 1, loop, 2.0}}, options);
  CHECK(essential.keyframe_ids == std::vector<Id>{1, 2, 3, 4});
  CHECK(essential.graph.fixed == std::vector<bool>{true, false, false, false});  // the oldest: the gauge
  // Tree 0->1 (3 shared), 1->2 (3 shared beats 0's 2), covisibility 0->2 (2 >= 2),
  // tree 2->3 (keyframe 4 shares nothing: the previous one), then the loop.
  CHECK(edge_pairs(essential.graph) == std::vector<std::pair<int, int>>{{0, 1}, {1, 2}, {0, 2}, {2, 3}, {3, 0}});
  // Map edges hold the current estimate, the loop edge its measurement.
  const PoseGraphEdge& tree = essential.graph.edges[1];
  const Pose estimate = map.keyframes().at(3).T_cw * map.keyframes().at(2).T_cw.inverse();
  CHECK((tree.T_to_from.matrix() - estimate.matrix()).norm() < 1e-12);
  CHECK((essential.graph.edges.back().T_to_from.matrix() - loop.matrix()).norm() == 0.0);
  CHECK(essential.graph.edges.back().weight == 2.0);
  // With the default 100 shared points, only the tree and the loop remain.
  CHECK(edge_pairs(essential_graph(map, {{4, 1, loop, 1.0}}).graph) ==
        std::vector<std::pair<int, int>>{{0, 1}, {1, 2}, {2, 3}, {3, 0}});
}

TEST_CASE("essential graph: unknown or bad keyframes are refused", "[slam][pose_graph]") {
  using Catch::Matchers::Contains;
  Map map(0);
  build_covisible_map(map);
  CHECK_THROWS_WITH(essential_graph(map, {{4, 7, Pose::Identity(), 1.0}}),
                    Contains("loop edge's keyframe 7 is not a good keyframe of map 0"));
  map.keyframe(2)->bad = true;
  EssentialGraphOptions options;
  options.fixed = {2};
  CHECK_THROWS_WITH(essential_graph(map, {}, options), Contains("fixed keyframe 2"));
  // A bad keyframe is left out of the graph.
  CHECK(essential_graph(map, {}).keyframe_ids == std::vector<Id>{1, 3, 4});
}

TEST_CASE("essential graph: optimised poses go back to the map, points move with their keyframe",
          "[slam][pose_graph]") {
  Map map(0), before(0);
  build_covisible_map(map);
  build_covisible_map(before);
  // The loop says keyframe 4 sits 0.5 m further along x (in its own frame)
  // than the map has it, relative to keyframe 1.
  const Pose estimate = map.keyframes().at(4).T_cw * map.keyframes().at(1).T_cw.inverse();
  const Pose loop = make_pose(Eigen::Matrix3d::Identity(), Eigen::Vector3d(-0.5, 0, 0)) * estimate;
  EssentialGraphOptions options;
  options.min_shared = 2;
  EssentialGraph essential = essential_graph(map, {{1, 4, loop, 1.0}}, options);
  const PoseGraphResult result = optimise_pose_graph(essential.graph);
  REQUIRE(result.final_cost < result.initial_cost);
  apply_essential_graph(map, essential);

  for (std::size_t i = 0; i < essential.keyframe_ids.size(); ++i)
    CHECK((map.keyframe(essential.keyframe_ids[i])->T_cw.matrix() - essential.graph.poses[i].matrix()).norm() < 1e-12);
  CHECK(centre_error(map.keyframes().at(1).T_cw, before.keyframes().at(1).T_cw) == 0.0);  // fixed
  CHECK(centre_error(map.keyframes().at(4).T_cw, before.keyframes().at(4).T_cw) > 0.1);   // pulled by the loop

  // Each point keeps its place in its reference keyframe's camera: F (16)
  // in keyframe 1's, its first observer, since its reference 99 is gone.
  const std::vector<std::pair<Id, Id>> point_keyframe = {{11, 1}, {12, 1}, {13, 2}, {14, 2}, {15, 3}, {16, 1}, {17, 4}};
  for (const auto& [point, keyframe] : point_keyframe) {
    const Eigen::Vector3d old_in_camera = before.keyframes().at(keyframe).T_cw * before.points().at(point).position;
    const Eigen::Vector3d new_in_camera = map.keyframes().at(keyframe).T_cw * map.points().at(point).position;
    INFO("point " << point << " with keyframe " << keyframe);
    CHECK((new_in_camera - old_in_camera).norm() < 1e-12);
  }
  CHECK((map.points().at(17).position - before.points().at(17).position).norm() > 0.1);  // it did move
  CHECK(map.points().at(18).position == before.points().at(18).position);                // bad: untouched
}

TEST_CASE("essential graph: apply refuses a graph whose sizes differ from its keyframe ids", "[slam][pose_graph]") {
  Map map(0);
  build_covisible_map(map);
  EssentialGraph essential = essential_graph(map, {});
  essential.keyframe_ids.pop_back();
  CHECK_THROWS_AS(apply_essential_graph(map, essential), PoseGraphError);
}

}  // namespace
}  // namespace firebot::slam
