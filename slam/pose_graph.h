#pragma once
// SE3 pose-graph optimisation for loop closing. The stereo camera measures
// metric scale, so a loop's correction is a rigid motion (no Sim3 scale).
//
// A graph holds camera poses T_cw and edges carrying a measured relative pose
// T_to_from = T_cw[to] * T_cw[from]^-1. Each edge's residual is the 6-vector
// of its error E = T_to_from^-1 * T_cw[to] * T_cw[from]^-1, [translation of E,
// rotation vector of E], times sqrt(weight). Poses live on slam/optimizer.h's
// manifold (left increments); Ceres stays inside pose_graph.cpp.
//
// The essential graph of a Map (ORB-SLAM's choice of edges) is what loop
// closing optimises: a spanning tree over the keyframes, the strong
// covisibility edges and the loop edges, all except the loop edges measured
// from the current estimate, so only the loop edges pull the map.

#include <string>
#include <vector>

#include "core/error.h"
#include "slam/map.h"
#include "slam/stereo_camera.h"

namespace firebot::slam {

// An inconsistent pose graph or essential-graph request (an edge naming a
// pose that does not exist, a graph with nothing fixed, ...).
class PoseGraphError : public Error {
 public:
  using Error::Error;
};

struct PoseGraphEdge {
  int from = 0, to = 0;               // indices into PoseGraph::poses
  Pose T_to_from = Pose::Identity();  // measured T_cw[to] * T_cw[from]^-1
  double weight = 1;                  // information of every residual component (> 0)
};

struct PoseGraph {
  std::vector<Pose> poses;  // T_cw
  std::vector<bool> fixed;  // one per pose; each connected part needs one
  std::vector<PoseGraphEdge> edges;
};

struct PoseGraphResult {
  int iterations = 0;                       // Levenberg-Marquardt steps, accepted or not
  double initial_cost = 0, final_cost = 0;  // Ceres's cost: half the sum of squared residuals
  bool converged = false;                   // Ceres stopped on a tolerance, not on the iteration limit
};

// Throws PoseGraphError when the graph cannot be optimised: sizes that
// differ, an edge index out of range or from == to, a weight that is not
// positive and finite, a non-finite pose, or a connected set of poses none
// of which is fixed (its placement in the world would be arbitrary).
void validate_pose_graph(const PoseGraph& graph);

// Optimises the free poses in place (after validate_pose_graph). Poses with
// no edge are left as they are.
PoseGraphResult optimise_pose_graph(PoseGraph& graph, int iterations = 20);

// ---- the essential graph of a map ------------------------------------------

// A relative pose measured between two keyframes (a loop closure's
// T_cw[to] * T_cw[from]^-1 from matching, not the current estimate).
struct KeyFrameEdge {
  Id from = 0, to = 0;
  Pose T_to_from = Pose::Identity();
  double weight = 1;
};

struct EssentialGraphOptions {
  int min_shared = 100;  // shared map points for a covisibility edge
  // Keyframes held where they are; empty: the oldest keyframe (the gauge).
  std::vector<Id> fixed;
};

struct EssentialGraph {
  PoseGraph graph;
  std::vector<Id> keyframe_ids;  // the keyframe of each graph pose
};

// The graph over the map's good keyframes: each keyframe (but the oldest)
// linked to the earlier keyframe it shares most points with (the previous
// keyframe when it shares none), every pair sharing >= min_shared points, and
// the loop edges. Throws PoseGraphError when a loop edge or a fixed keyframe
// is not a good keyframe of the map.
EssentialGraph essential_graph(const Map& map, const std::vector<KeyFrameEdge>& loop_edges,
                               const EssentialGraphOptions& options = {});

// Writes an optimised essential graph back: each keyframe gets its pose, and
// each good map point moves rigidly with the correction of its reference
// keyframe (of its first observing keyframe in the graph when the reference
// is not there): p_new = T_wc_new * T_cw_old * p_old. Points with neither
// stay. Call with the map's mutex held. Throws PoseGraphError when the
// graph's sizes differ from its keyframe ids.
void apply_essential_graph(Map& map, const EssentialGraph& essential);

}  // namespace firebot::slam
