#include "slam/pose_graph.h"

#include "slam/ceres_factors.h"
#include "slam/optimizer.h"
#include "slam/pose_graph_factor.h"

#include <cmath>
#include <map>
#include <numeric>

namespace firebot::slam {

// ---- the factor -------------------------------------------------------------------

RelativePoseFactor::RelativePoseFactor(const Pose& T_to_from, double weight)
    : measured_inverse_(T_to_from.inverse()), sqrt_weight_(std::sqrt(weight)) {
  set_num_residuals(6);
  mutable_parameter_block_sizes()->push_back(7);
  mutable_parameter_block_sizes()->push_back(7);
}

bool RelativePoseFactor::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  using namespace pose_graph_detail;
  const bool want_jacobians = jacobians && (jacobians[0] || jacobians[1]);
  if (!want_jacobians) {
    relative_pose_error(pose_from_block<double>(parameters[0]), pose_from_block<double>(parameters[1]),
                        pose_cast<double>(measured_inverse_), residuals);
    for (int i = 0; i < 6; ++i) residuals[i] *= sqrt_weight_;
    return true;
  }
  // Twelve derivative slots: the increments of `from` (0-5) and `to` (6-11).
  using Jet = ceres::Jet<double, 12>;
  Jet delta[12];
  for (int k = 0; k < 12; ++k) delta[k] = Jet(0.0, k);
  Jet r[6];
  relative_pose_error(left_increment(pose_from_block<Jet>(parameters[0]), delta),
                      left_increment(pose_from_block<Jet>(parameters[1]), delta + 6), pose_cast<Jet>(measured_inverse_),
                      r);
  for (int i = 0; i < 6; ++i) {
    residuals[i] = sqrt_weight_ * r[i].a;
    for (int block = 0; block < 2; ++block) {
      if (!jacobians[block]) continue;
      // The ambient layout of slam/optimizer.h: 6 tangent columns, then a zero one.
      for (int c = 0; c < 6; ++c) jacobians[block][i * 7 + c] = sqrt_weight_ * r[i].v[block * 6 + c];
      jacobians[block][i * 7 + 6] = 0.0;
    }
  }
  return true;
}

// ---- validation -------------------------------------------------------------------

namespace {

bool is_rigid_motion(const Pose& T) {
  if (!T.matrix().allFinite()) return false;
  const Eigen::Matrix3d R = T.linear();
  return (R.transpose() * R - Eigen::Matrix3d::Identity()).norm() < 1e-6 && R.determinant() > 0;
}

std::string edge_name(std::size_t k, const PoseGraphEdge& e) {
  return "edge " + std::to_string(k) + " (" + std::to_string(e.from) + " -> " + std::to_string(e.to) + ")";
}

void validate_edge(std::size_t k, const PoseGraphEdge& e, std::size_t poses) {
  const auto in_range = [poses](int i) { return i >= 0 && static_cast<std::size_t>(i) < poses; };
  if (!in_range(e.from) || !in_range(e.to))
    throw PoseGraphError("pose graph: " + edge_name(k, e) + " names a pose that does not exist (the graph has " +
                         std::to_string(poses) + " poses)");
  if (e.from == e.to) throw PoseGraphError("pose graph: " + edge_name(k, e) + " joins a pose to itself");
  if (!(std::isfinite(e.weight) && e.weight > 0))
    throw PoseGraphError("pose graph: " + edge_name(k, e) + " has weight " + std::to_string(e.weight) +
                         "; it must be positive and finite");
  if (!is_rigid_motion(e.T_to_from))
    throw PoseGraphError("pose graph: " + edge_name(k, e) + ": the measured pose is not a finite rigid motion");
}

// Smallest index of the connected part (of the edges) holding each pose.
std::vector<std::size_t> connected_parts(const PoseGraph& graph) {
  std::vector<std::size_t> root(graph.poses.size());
  std::iota(root.begin(), root.end(), std::size_t{0});
  const auto find = [&root](std::size_t i) {
    while (root[i] != i) i = root[i] = root[root[i]];
    return i;
  };
  for (const auto& e : graph.edges) {
    const std::size_t a = find(static_cast<std::size_t>(e.from)), b = find(static_cast<std::size_t>(e.to));
    root[std::max(a, b)] = std::min(a, b);
  }
  for (std::size_t i = 0; i < root.size(); ++i) root[i] = find(i);
  return root;
}

// Without a fixed pose a connected part can slide and turn freely: the
// solution is not unique, and the solver may drift it anywhere.
void validate_gauge(const PoseGraph& graph) {
  const std::vector<std::size_t> part = connected_parts(graph);
  std::vector<char> joined(graph.poses.size(), 0), anchored(graph.poses.size(), 0);
  for (const auto& e : graph.edges) joined[part[static_cast<std::size_t>(e.from)]] = 1;
  for (std::size_t i = 0; i < part.size(); ++i)
    if (graph.fixed[i]) anchored[part[i]] = 1;
  for (std::size_t i = 0; i < part.size(); ++i)
    if (joined[i] && !anchored[i])
      throw PoseGraphError("pose graph: the poses joined by edges to pose " + std::to_string(i) +
                           " include no fixed pose; fix one of them (the gauge: where the map sits in the world)");
}

}  // namespace

void validate_pose_graph(const PoseGraph& graph) {
  if (graph.fixed.size() != graph.poses.size())
    throw PoseGraphError("pose graph: " + std::to_string(graph.fixed.size()) + " fixed flags for " +
                         std::to_string(graph.poses.size()) + " poses; there must be one per pose");
  for (std::size_t i = 0; i < graph.poses.size(); ++i)
    if (!is_rigid_motion(graph.poses[i]))
      throw PoseGraphError("pose graph: pose " + std::to_string(i) + " is not a finite rigid motion");
  for (std::size_t k = 0; k < graph.edges.size(); ++k) validate_edge(k, graph.edges[k], graph.poses.size());
  validate_gauge(graph);
}

// ---- optimisation -----------------------------------------------------------------

PoseGraphResult optimise_pose_graph(PoseGraph& graph, int iterations) {
  validate_pose_graph(graph);
  PoseGraphResult result;
  if (graph.edges.empty()) {
    result.converged = true;
    return result;
  }
  std::vector<double> blocks(graph.poses.size() * 7);
  for (std::size_t i = 0; i < graph.poses.size(); ++i) pose_to_array(graph.poses[i], &blocks[i * 7]);

  ceres::Problem::Options problem_options;
  problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  PoseManifold manifold;
  std::vector<char> used(graph.poses.size(), 0);
  for (const auto& e : graph.edges) {
    for (const int i : {e.from, e.to}) {
      const std::size_t u = static_cast<std::size_t>(i);
      if (used[u]) continue;
      used[u] = 1;
      problem.AddParameterBlock(&blocks[u * 7], 7, &manifold);
      if (graph.fixed[u]) problem.SetParameterBlockConstant(&blocks[u * 7]);
    }
    // No robust loss: the loop edges reach the graph verified, and the
    // other edges agree with the estimate they were measured from.
    problem.AddResidualBlock(new RelativePoseFactor(e.T_to_from, e.weight), nullptr,
                             &blocks[static_cast<std::size_t>(e.from) * 7],
                             &blocks[static_cast<std::size_t>(e.to) * 7]);
  }

  ceres::Solver::Options options;
  // Each pose meets a few neighbours: the normal equations are sparse
  // (block-banded plus the loop's few long edges).
  options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  std::string why_not;
  if (!options.IsValid(&why_not)) options.linear_solver_type = ceres::DENSE_QR;  // Ceres built without sparse
  options.max_num_iterations = iterations;
  options.num_threads = 1;
  options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  result.iterations = summary.num_successful_steps + summary.num_unsuccessful_steps;
  result.initial_cost = summary.initial_cost;
  result.final_cost = summary.final_cost;
  result.converged = summary.termination_type == ceres::CONVERGENCE;

  for (std::size_t i = 0; i < graph.poses.size(); ++i)
    if (used[i] && !graph.fixed[i]) graph.poses[i] = pose_from_array(&blocks[i * 7]);
  return result;
}

// ---- the essential graph ----------------------------------------------------------

namespace {

// An edge measured from the current estimate: it holds the relative pose the
// map has now, and only yields where loop edges pull.
PoseGraphEdge estimated_edge(const PoseGraph& graph, int from, int to) {
  const Pose& T_from = graph.poses[static_cast<std::size_t>(from)];
  const Pose& T_to = graph.poses[static_cast<std::size_t>(to)];
  return {from, to, T_to * T_from.inverse(), 1.0};
}

int graph_index(const Map& map, const std::map<Id, int>& index, Id keyframe, const std::string& role) {
  const auto it = index.find(keyframe);
  if (it == index.end())
    throw PoseGraphError("essential graph: " + role + " keyframe " + std::to_string(keyframe) +
                         " is not a good keyframe of map " + std::to_string(map.id()) + " (missing or bad)");
  return it->second;
}

// The spanning tree and the strong covisibility edges, each pair once.
void add_map_edges(const Map& map, const std::map<Id, int>& index, const std::vector<Id>& ids, int min_shared,
                   PoseGraph& graph) {
  for (int i = 1; i < static_cast<int>(ids.size()); ++i) {
    const std::vector<std::pair<Id, int>> covisible = map.covisible(ids[static_cast<std::size_t>(i)]);
    // Most shared first, so the first earlier keyframe is the tree's parent;
    // with none shared, the previous keyframe (tracking made them in order).
    int parent = i - 1;
    for (const auto& [keyframe, shared] : covisible) {
      const auto it = index.find(keyframe);
      if (it != index.end() && it->second < i) {
        parent = it->second;
        break;
      }
    }
    graph.edges.push_back(estimated_edge(graph, parent, i));
    for (const auto& [keyframe, shared] : covisible) {
      if (shared < min_shared) break;
      const auto it = index.find(keyframe);
      if (it != index.end() && it->second < i && it->second != parent)
        graph.edges.push_back(estimated_edge(graph, it->second, i));
    }
  }
}

}  // namespace

EssentialGraph essential_graph(const Map& map, const std::vector<KeyFrameEdge>& loop_edges,
                               const EssentialGraphOptions& options) {
  EssentialGraph essential;
  PoseGraph& graph = essential.graph;
  std::map<Id, int> index;
  for (const auto& [id, keyframe] : map.keyframes()) {
    if (keyframe.bad) continue;
    index[id] = static_cast<int>(essential.keyframe_ids.size());
    essential.keyframe_ids.push_back(id);
    graph.poses.push_back(keyframe.T_cw);
  }
  graph.fixed.assign(graph.poses.size(), false);
  if (graph.poses.empty()) {
    if (!loop_edges.empty() || !options.fixed.empty())
      throw PoseGraphError("essential graph: map " + std::to_string(map.id()) + " has no good keyframe");
    return essential;
  }
  if (options.fixed.empty()) graph.fixed[0] = true;
  for (const Id id : options.fixed) graph.fixed[static_cast<std::size_t>(graph_index(map, index, id, "fixed"))] = true;

  add_map_edges(map, index, essential.keyframe_ids, options.min_shared, graph);
  for (const auto& loop : loop_edges)
    graph.edges.push_back({graph_index(map, index, loop.from, "loop edge's"),
                           graph_index(map, index, loop.to, "loop edge's"), loop.T_to_from, loop.weight});
  return essential;
}

void apply_essential_graph(Map& map, const EssentialGraph& essential) {
  const PoseGraph& graph = essential.graph;
  if (graph.poses.size() != essential.keyframe_ids.size())
    throw PoseGraphError("essential graph: " + std::to_string(graph.poses.size()) + " poses for " +
                         std::to_string(essential.keyframe_ids.size()) + " keyframe ids; there must be one per pose");
  // Each keyframe's correction maps the old world onto the new one:
  // T_wc_new * T_cw_old. A keyframe erased since the graph was built
  // (mapping culls while loop closing optimises) has nothing to correct.
  std::map<Id, Pose> correction;
  for (std::size_t i = 0; i < graph.poses.size(); ++i)
    if (const KeyFrame* keyframe = map.keyframe(essential.keyframe_ids[i]))
      correction[keyframe->id] = graph.poses[i].inverse() * keyframe->T_cw;

  for (auto& [id, point] : map.points()) {
    if (point.bad) continue;
    auto it = correction.find(point.reference_keyframe);
    for (auto obs = point.observations.begin(); it == correction.end() && obs != point.observations.end(); ++obs)
      it = correction.find(obs->first);
    if (it != correction.end()) point.position = it->second * point.position;
  }
  for (std::size_t i = 0; i < graph.poses.size(); ++i)
    if (KeyFrame* keyframe = map.keyframe(essential.keyframe_ids[i])) keyframe->T_cw = normalised(graph.poses[i]);
}

}  // namespace firebot::slam
