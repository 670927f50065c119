#include "slam/window_bundle_adjustment.h"

#include <algorithm>
#include <chrono>
#include <set>

#include "slam/optimizer.h"

namespace firebot::slam {

namespace {

// The inertial states and edges of the problem's keyframes (map locked).
void add_inertial(const Map& map, const std::vector<Id>& pose_ids, const InertialContext& context, BaProblem& problem) {
  std::vector<std::pair<TimestampNs, int>> by_time;
  problem.has_inertial.assign(pose_ids.size(), false);
  problem.velocities.assign(pose_ids.size(), Eigen::Vector3d::Zero());
  problem.biases.assign(pose_ids.size(), ImuBias{});
  for (std::size_t i = 0; i < pose_ids.size(); ++i) {
    const KeyFrame* kf = map.keyframe(pose_ids[i]);
    if (!kf || !kf->has_inertial) continue;
    problem.has_inertial[i] = true;
    problem.velocities[i] = kf->velocity;
    problem.biases[i] = kf->bias;
    by_time.emplace_back(kf->features.t_ns, static_cast<int>(i));
  }
  std::sort(by_time.begin(), by_time.end());
  for (std::size_t k = 1; k < by_time.size(); ++k) {
    const auto [t0, i] = by_time[k - 1];
    const auto [t1, j] = by_time[k];
    if (t1 <= t0 || ns_to_seconds(t1 - t0) > context.max_edge_s) continue;
    if (problem.pose_fixed[static_cast<std::size_t>(i)] && problem.pose_fixed[static_cast<std::size_t>(j)]) continue;
    if (auto pim = context.preintegrate(t0, t1, problem.biases[static_cast<std::size_t>(i)]))
      problem.inertial_edges.push_back({i, j, std::move(*pim)});
  }
  problem.T_cb = context.T_cb;
  problem.gravity_w = context.gravity_w;
  problem.inertial_sigma_scale = context.sigma_scale;
}

}  // namespace

WindowBaOutcome bundle_adjust_window(Map& map, const std::vector<Id>& free_keyframes, const StereoCamera& camera,
                                     const ScaleLevels& levels, int iterations, double far_m,
                                     const InertialContext* inertial) {
  WindowBaOutcome outcome;
  BaProblem problem;
  std::vector<Id> pose_ids, point_ids;
  {
    std::lock_guard<std::mutex> lock(map.mutex());
    std::vector<Id> free;
    std::set<Id> free_set;
    for (Id k : free_keyframes)
      if (map.keyframe(k) && free_set.insert(k).second) free.push_back(k);
    if (free.empty()) return outcome;
    std::set<Id> points;
    for (Id k : free)
      if (const KeyFrame* kf = map.keyframe(k))
        for (Id p : kf->points)
          if (p) points.insert(p);
    std::set<Id> fixed;
    for (Id p : points)
      for (const auto& [kf, idx] : map.point(p)->observations)
        if (!free_set.count(kf)) fixed.insert(kf);
    // The map's first keyframe anchors the gauge when it is in the window;
    // otherwise the keyframes that only see the window hold it.
    const Id first = map.keyframes().begin()->first;
    std::map<Id, int> index;
    auto add_pose = [&](Id k, bool is_fixed) {
      index[k] = static_cast<int>(problem.poses.size());
      problem.poses.push_back(map.keyframe(k)->T_cw);
      problem.pose_fixed.push_back(is_fixed);
      pose_ids.push_back(k);
    };
    for (Id k : free)
      if (map.keyframe(k)) add_pose(k, k == first);
    for (Id k : fixed) add_pose(k, true);
    if (std::none_of(problem.pose_fixed.begin(), problem.pose_fixed.end(), [](bool b) { return b; })) {
      // No anchor at all (the map's first two keyframes): fix the oldest.
      std::size_t oldest = 0;
      for (std::size_t i = 1; i < pose_ids.size(); ++i)
        if (pose_ids[i] < pose_ids[oldest]) oldest = i;
      problem.pose_fixed[oldest] = true;
    }
    for (Id p : points) {
      const MapPoint* mp = map.point(p);
      const int pi = static_cast<int>(problem.points.size());
      problem.points.push_back(mp->position);
      point_ids.push_back(p);
      for (const auto& [k, idx] : mp->observations) {
        const KeyFrame* kf = map.keyframe(k);
        if (!kf || !index.count(k)) continue;
        const auto& kp = kf->features.keypoints[static_cast<std::size_t>(idx)];
        BaObservation o;
        o.pose = index[k];
        o.point = pi;
        o.obs = {kp.pt.x, kp.pt.y, kf->features.depth[static_cast<std::size_t>(idx)] > 0
                                       ? static_cast<double>(kf->features.right_u[static_cast<std::size_t>(idx)])
                                       : -1.0};
        o.information = levels.information(kf->features.levels[static_cast<std::size_t>(idx)]);
        problem.observations.push_back(o);
      }
    }
    if (inertial) add_inertial(map, pose_ids, *inertial, problem);
  }
  if (problem.observations.empty()) return outcome;
  const auto ba_start = std::chrono::steady_clock::now();
  const BaResult result = local_bundle_adjustment(camera, problem, iterations);
  outcome.solve_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - ba_start).count();
  outcome.ran = true;
  outcome.iterations = result.iterations;
  std::lock_guard<std::mutex> lock(map.mutex());
  for (std::size_t i = 0; i < pose_ids.size(); ++i)
    if (!problem.pose_fixed[i])
      if (KeyFrame* kf = map.keyframe(pose_ids[i])) {
        kf->T_cw = normalised(problem.poses[i]);
        if (!problem.inertial_edges.empty() && problem.has_inertial[i]) {
          kf->velocity = problem.velocities[i];
          kf->bias = problem.biases[i];
        }
      }
  for (std::size_t i = 0; i < point_ids.size(); ++i)
    if (MapPoint* p = map.point(point_ids[i])) p->position = problem.points[i];
  // A point the solver pushed far beyond anything the rig can measure had
  // no real constraint (its observations were outliers): drop it.
  for (std::size_t i = 0; i < point_ids.size(); ++i) {
    const MapPoint* p = map.point(point_ids[i]);
    const KeyFrame* ref = p ? map.keyframe(p->reference_keyframe) : nullptr;
    if (p && ref && (ref->T_cw * p->position).norm() > far_m) {
      map.erase_point(point_ids[i]);
      ++outcome.points_culled;
    }
  }
  for (const auto& o : problem.observations)
    if (o.outlier) {
      map.erase_observation(point_ids[static_cast<std::size_t>(o.point)], pose_ids[static_cast<std::size_t>(o.pose)]);
      const MapPoint* p = map.point(point_ids[static_cast<std::size_t>(o.point)]);
      if (p && p->observations.empty()) map.erase_point(p->id);
      ++outcome.outliers;
    }
  return outcome;
}

}  // namespace firebot::slam
