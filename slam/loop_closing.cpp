#include "slam/loop_closing.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>

#include "slam/optimizer.h"
#include "slam/pnp_ransac.h"
#include "slam/pose_graph.h"
#include "slam/window_bundle_adjustment.h"

namespace firebot::slam {

namespace {
constexpr int kNeighbourhood = 10;       // covisible keyframes around the query and the candidate
constexpr double kBowRatio = 0.75;       // ratio test of the matches within one vocabulary node
constexpr double kSearchRadiusPx = 8.0;  // projection search of the candidate's neighbourhood
constexpr double kFuseRadiusPx = 4.0;

double angle_deg(const Eigen::Matrix3d& R) { return log_so3(R).norm() * 180.0 / M_PI; }
}  // namespace

LoopCloser::LoopCloser(const SlamConfig& config, const StereoCamera& camera, const ScaleLevels& levels, Atlas& atlas,
                       const places::Vocabulary& vocabulary)
    : config_(config), camera_(camera), levels_(levels), atlas_(atlas), vocabulary_(vocabulary), database_(vocabulary) {}

Map* LoopCloser::map_of(Id keyframe) const { return atlas_.map_of(keyframe); }

std::vector<Id> LoopCloser::neighbourhood(const Map& map, Id keyframe, int count) const {
  std::vector<Id> out{keyframe};
  for (const auto& [kf, shared] : map.covisible(keyframe)) {
    if (static_cast<int>(out.size()) > count) break;
    out.push_back(kf);
  }
  return out;
}

// ---- detection ---------------------------------------------------------------------

std::vector<LoopCloser::Candidate> LoopCloser::detect(Map& map, const KeyFrame& query) {
  const auto& lc = config_.loop_closing;
  const double t_query = ns_to_seconds(query.features.t_ns);
  // The query's own neighbours set the bar (ORB-SLAM's relative threshold):
  // a place elsewhere must look at least as similar as the views next to it.
  std::set<Id> connected{query.id};
  double threshold = 1.0;
  for (const auto& [kf, shared] : map.covisible(query.id)) {
    connected.insert(kf);
    if (connected.size() <= static_cast<std::size_t>(kNeighbourhood) + 1)
      if (const KeyFrame* k = map.keyframe(kf)) threshold = std::min(threshold, vocabulary_.score(query.bow, k->bow));
  }
  if (connected.size() == 1) threshold = 0;
  threshold = std::max(threshold, lc.min_score);
  std::lock_guard<std::mutex> db_lock(database_mutex_);
  const auto results = database_.query(query.bow, 0, threshold, [&](places::EntryId e) {
    const Id id = entry_keyframe_[e];
    if (connected.count(id)) return false;
    const Map* m = map_of(id);
    if (!m || (m != &map && !lc.merge_maps)) return false;
    const KeyFrame* k = m->keyframe(id);
    return k && !k->bad && t_query - ns_to_seconds(k->features.t_ns) >= lc.min_gap_s;
  });
  std::vector<Candidate> out;
  for (const auto& r : results) {
    if (static_cast<int>(out.size()) >= lc.candidates) break;
    const Id id = entry_keyframe_[r.entry];
    out.push_back({id, map_of(id), r.score});
  }
  return out;
}

std::vector<LoopCloser::Candidate> LoopCloser::consistent(const std::vector<Candidate>& candidates) {
  std::vector<std::pair<std::set<Id>, int>> groups;
  std::vector<Candidate> out;
  for (const Candidate& c : candidates) {
    const std::vector<Id> around = neighbourhood(*c.map, c.keyframe, kNeighbourhood);
    std::set<Id> group(around.begin(), around.end());
    int agreeing = 0;
    for (const auto& [previous, count] : groups_) {
      const bool shares = std::any_of(group.begin(), group.end(), [&](Id k) { return previous.count(k) > 0; });
      if (shares) agreeing = std::max(agreeing, count);
    }
    groups.emplace_back(std::move(group), agreeing + 1);
    if (agreeing + 1 >= config_.loop_closing.consistency) out.push_back(c);
  }
  groups_ = std::move(groups);
  return out;
}

// ---- geometric verification --------------------------------------------------------

int LoopCloser::projected_match(const FrameFeatures& f, const KeypointGrid& grid, const Pose& T_cw, const MapPoint& p,
                                double radius_px, const std::vector<char>* used) const {
  const Eigen::Vector3d pc = T_cw * p.position;
  if (pc.z() <= 0.05) return -1;
  const StereoObservation proj = camera_.project(pc);
  if (!camera_.inside(proj.u, proj.v)) return -1;
  std::vector<int> near;
  grid.within(proj.u, proj.v, radius_px * levels_.scale(p.reference_level), near);
  double best = std::numeric_limits<double>::infinity();
  int best_k = -1;
  for (const int k : near) {
    if (used && (*used)[static_cast<std::size_t>(k)]) continue;
    const double d = descriptor_distance(p.descriptor, f.descriptors.row(k), f.norm);
    if (d < best) best = d, best_k = k;
  }
  return best_k >= 0 && best <= max_distance_ ? best_k : -1;
}

bool LoopCloser::verify(const KeyFrame& query, const Map& other, const KeyFrame& candidate, Verified& out) const {
  const auto& lc = config_.loop_closing;
  const FrameFeatures& f = query.features;
  // Matches only within one vocabulary node (sec. 4.5), each map point once.
  std::map<Id, std::pair<int, double>> best_for_point;
  for (const auto& [node, query_rows] : query.bow_nodes) {
    const auto it = candidate.bow_nodes.find(node);
    if (it == candidate.bow_nodes.end()) continue;
    for (const int q : query_rows) {
      double best = std::numeric_limits<double>::infinity(), second = best;
      Id best_point = 0;
      for (const int c : it->second) {
        const Id pid = candidate.points[static_cast<std::size_t>(c)];
        const MapPoint* p = pid ? other.point(pid) : nullptr;
        if (!p || p->bad) continue;
        const double d = descriptor_distance(f.descriptors.row(q), candidate.features.descriptors.row(c), f.norm);
        if (d < best) second = best, best = d, best_point = pid;
        else if (d < second) second = d;
      }
      if (!best_point || !(best <= max_distance_) || !(best < kBowRatio * second)) continue;
      const auto [slot, inserted] = best_for_point.emplace(best_point, std::make_pair(q, best));
      if (!inserted && best < slot->second.second) slot->second = {q, best};
    }
  }
  out.bow_matches = static_cast<int>(best_for_point.size());
  if (out.bow_matches < lc.min_matches) return false;

  std::vector<Eigen::Vector2d> pixels;
  std::vector<Eigen::Vector3d> points;
  std::vector<std::pair<int, Id>> matches;
  for (const auto& [pid, m] : best_for_point) {
    const auto& kp = f.keypoints[static_cast<std::size_t>(m.first)];
    pixels.emplace_back(kp.pt.x, kp.pt.y);
    points.push_back(other.point(pid)->position);
    matches.emplace_back(m.first, pid);
  }
  PnpOptions options;
  options.reprojection_px = config_.tracking.pnp_reprojection_px;
  options.iterations = std::max(300, config_.tracking.pnp_iterations);
  options.min_inliers = std::max(10, lc.min_matches / 2);
  options.seed = config_.seed + query.id;
  const PnpResult pnp = pnp_ransac(camera_, pixels, points, options);
  if (!pnp.ok) return false;
  Pose T = pnp.T_cw;
  std::vector<std::pair<int, Id>> kept;
  for (const int i : pnp.inliers) kept.push_back(matches[static_cast<std::size_t>(i)]);

  auto refine = [&](std::vector<std::pair<int, Id>>& m) {
    std::vector<PoseObservation> obs;
    for (const auto& [k, pid] : m) {
      const auto ks = static_cast<std::size_t>(k);
      PoseObservation o;
      o.obs = {f.keypoints[ks].pt.x, f.keypoints[ks].pt.y, f.depth[ks] > 0 ? static_cast<double>(f.right_u[ks]) : -1.0};
      o.point = other.point(pid)->position;
      o.information = levels_.information(f.levels[ks]);
      obs.push_back(o);
    }
    const int inliers = optimise_pose(camera_, T, obs, config_.tracking.optimisation_rounds);
    std::vector<std::pair<int, Id>> good;
    for (std::size_t i = 0; i < obs.size(); ++i)
      if (!obs[i].outlier) good.push_back(m[i]);
    m = std::move(good);
    return inliers;
  };
  if (refine(kept) < options.min_inliers) return false;

  // More matches from the candidate's neighbourhood, projected with the pose.
  std::set<Id> matched_points;
  std::vector<char> used(f.size(), 0);
  for (const auto& [k, pid] : kept) used[static_cast<std::size_t>(k)] = 1, matched_points.insert(pid);
  std::set<Id> nearby;
  for (const Id kf : neighbourhood(other, candidate.id, kNeighbourhood))
    if (const KeyFrame* k = other.keyframe(kf))
      for (const Id p : k->points)
        if (p && !matched_points.count(p)) nearby.insert(p);
  const KeypointGrid grid(f.keypoints, camera_.size);
  for (const Id pid : nearby) {
    const MapPoint* p = other.point(pid);
    if (!p || p->bad) continue;
    const int best_k = projected_match(f, grid, T, *p, kSearchRadiusPx, &used);
    if (best_k < 0) continue;
    used[static_cast<std::size_t>(best_k)] = 1;
    kept.emplace_back(best_k, pid);
  }
  out.inliers = refine(kept);
  out.T_cw = T;
  out.matches = std::move(kept);
  return out.inliers >= lc.min_inliers;
}

// ---- corrections --------------------------------------------------------------------

// Projects the points of `source_keyframes` into each target keyframe; a
// keypoint that matches takes the point (a duplicate it had is replaced).
int LoopCloser::fuse(Map& map, const std::vector<Id>& source_keyframes, const std::vector<Id>& target_keyframes) {
  std::set<Id> sources;
  for (const Id k : source_keyframes)
    if (const KeyFrame* kf = map.keyframe(k))
      for (const Id p : kf->points)
        if (p) sources.insert(p);
  int fused = 0;
  for (const Id t : target_keyframes) {
    KeyFrame* kf = map.keyframe(t);
    if (!kf) continue;
    const FrameFeatures& f = kf->features;
    const KeypointGrid grid(f.keypoints, camera_.size);
    for (const Id pid : sources) {
      MapPoint* p = map.point(pid);
      if (!p || p->bad || p->observations.count(t)) continue;
      const int best_k = projected_match(f, grid, kf->T_cw, *p, kFuseRadiusPx, nullptr);
      if (best_k < 0) continue;
      const Id existing = kf->points[static_cast<std::size_t>(best_k)];
      if (existing == pid) continue;
      if (existing) {
        // The duplicate's other observations move to the loop's point.
        const MapPoint* old = map.point(existing);
        const auto observations = old ? old->observations : std::map<Id, int>{};
        map.erase_point(existing);
        for (const auto& [k, idx] : observations) map.add_observation(pid, k, idx);
      } else {
        map.add_observation(pid, t, best_k);
      }
      ++fused;
    }
  }
  return fused;
}

void LoopCloser::close_loop(Map& map, KeyFrame& query, const Candidate& c, const Verified& v, LoopEvent& event) {
  const KeyFrame& candidate = *map.keyframe(c.keyframe);
  const Pose T_q_old = query.T_cw;
  EssentialGraph essential =
      essential_graph(map, {{candidate.id, query.id, v.T_cw * candidate.T_cw.inverse(), 1.0}});
  // The query's neighbourhood starts at its corrected place, so the solver
  // begins near the answer.
  std::map<Id, int> index;
  for (std::size_t i = 0; i < essential.keyframe_ids.size(); ++i) index[essential.keyframe_ids[i]] = static_cast<int>(i);
  for (const Id k : neighbourhood(map, query.id, kNeighbourhood))
    if (index.count(k) && !essential.graph.fixed[static_cast<std::size_t>(index[k])])
      essential.graph.poses[static_cast<std::size_t>(index[k])] = map.keyframe(k)->T_cw * T_q_old.inverse() * v.T_cw;
  const PoseGraphResult result = optimise_pose_graph(essential.graph, 20);
  apply_essential_graph(map, essential);
  event.pose_graph_cost_before = result.initial_cost;
  event.pose_graph_cost_after = result.final_cost;
  event.keyframes_moved = static_cast<int>(essential.keyframe_ids.size());
  event.points_fused = fuse(map, neighbourhood(map, c.keyframe, kNeighbourhood), neighbourhood(map, query.id, kNeighbourhood));
}

void LoopCloser::merge(Map& map, KeyFrame& query, const Candidate& c, const Verified& v, LoopEvent& event) {
  Map& other = *c.map;
  // S takes the other map's world into this one's: the query is at T_q_old
  // here and at v.T_cw there.
  const Pose S = query.T_cw.inverse() * v.T_cw;
  const Pose S_inv = S.inverse();
  for (auto& [id, kf] : other.keyframes()) kf.T_cw = normalised(kf.T_cw * S_inv);
  for (auto& [id, p] : other.points()) p.position = S * p.position;
  event.keyframes_moved = static_cast<int>(other.keyframes().size());
  atlas_.absorb(map, other.id());
  event.points_fused = fuse(map, neighbourhood(map, c.keyframe, kNeighbourhood), neighbourhood(map, query.id, kNeighbourhood));
}

void LoopCloser::global_bundle_adjustment(Map& map) {
  const int iterations = config_.loop_closing.global_ba_iterations;
  if (iterations <= 0) return;
  std::vector<Id> all;
  {
    std::lock_guard<std::mutex> lock(map.mutex());
    for (const auto& [id, kf] : map.keyframes()) all.push_back(id);
  }
  const WindowBaOutcome outcome = bundle_adjust_window(map, all, camera_, levels_, iterations,
                                                       8.0 * config_.frontend.max_depth_baselines * camera_.baseline);
  if (outcome.ran) ++stats_.global_ba_runs, stats_.global_ba_ms += outcome.solve_ms;
}

// ---- relocalisation and loaded maps ---------------------------------------------------

void LoopCloser::index_atlas() {
  for (const auto& m : atlas_.maps()) {
    std::lock_guard<std::mutex> lock(m->mutex());
    for (auto& [id, kf] : m->keyframes()) {
      if (kf.features.descriptors.empty()) continue;
      if (max_distance_ == 0)
        max_distance_ = max_match_distance(config_.frontend, kf.features.descriptors, kf.features.norm);
      kf.bow = vocabulary_.transform(kf.features.descriptors, kf.bow_nodes, config_.loop_closing.levels_up);
      std::lock_guard<std::mutex> db_lock(database_mutex_);
      entry_keyframe_.push_back(id);
      database_.add(kf.bow);
    }
  }
}

std::vector<Id> LoopCloser::similar_keyframes(const FrameFeatures& frame, const Map& map, std::size_t count) const {
  if (frame.descriptors.empty()) return {};
  const places::BowVector bow = vocabulary_.transform(frame.descriptors);
  std::lock_guard<std::mutex> db_lock(database_mutex_);
  const auto results = database_.query(bow, count, 0, [&](places::EntryId e) {
    const KeyFrame* k = map.keyframe(entry_keyframe_[e]);
    return k && !k->bad;
  });
  std::vector<Id> out;
  for (const auto& r : results) out.push_back(entry_keyframe_[r.entry]);
  return out;
}

// ---- the step -----------------------------------------------------------------------

bool LoopCloser::process(Map& map, Id keyframe) {
  const auto& lc = config_.loop_closing;
  const auto start = std::chrono::steady_clock::now();
  std::vector<Id> seam;
  bool corrected = false;
  {
    std::unique_lock<std::mutex> lock(map.mutex());
    KeyFrame* query = map.keyframe(keyframe);
    if (!query || query->features.descriptors.empty()) return false;
    if (max_distance_ == 0)
      max_distance_ = max_match_distance(config_.frontend, query->features.descriptors, query->features.norm);
    query->bow = vocabulary_.transform(query->features.descriptors, query->bow_nodes, lc.levels_up);
    ++stats_.keyframes;
    const double t = ns_to_seconds(query->features.t_ns);
    std::vector<Candidate> candidates;
    // Only the current map's keyframes query: a map tracking has left is
    // never corrected or merged under it (the current map could be absorbed).
    const bool current = &map == &atlas_.current();
    if (current && t - last_query_s_ >= lc.detection_period_s && t - last_loop_s_ >= lc.suppress_after_s) {
      last_query_s_ = t;
      ++stats_.queries;
      candidates = detect(map, *query);
      stats_.candidates += static_cast<int>(candidates.size());
      candidates = consistent(candidates);
      stats_.consistent += static_cast<int>(candidates.size());
    }
    for (const Candidate& c : candidates) {
      std::unique_lock<std::mutex> other_lock;
      if (c.map != &map) other_lock = std::unique_lock<std::mutex>(c.map->mutex());
      const KeyFrame* candidate = c.map->keyframe(c.keyframe);
      Verified v;
      if (!candidate || !verify(*query, *c.map, *candidate, v)) {
        ++stats_.rejected;
        continue;
      }
      LoopEvent event;
      event.kind = c.map == &map ? "loop" : "merge";
      event.query_keyframe = query->id;
      event.match_keyframe = c.keyframe;
      event.query_map = map.id();
      event.match_map = c.map->id();
      event.t_query_s = t;
      event.t_match_s = ns_to_seconds(candidate->features.t_ns);
      event.score = c.score;
      event.bow_matches = v.bow_matches;
      event.inliers = v.inliers;
      const Pose change = v.T_cw * query->T_cw.inverse();
      if (c.map == &map) {
        try {
          close_loop(map, *query, c, v, event);
        } catch (const PoseGraphError&) {
          ++stats_.rejected;  // a graph that cannot be solved leaves the map as it was
          continue;
        }
        ++stats_.loops;
        // A loop's correction of the query itself (in a merge the other map moves).
        event.correction_m = change.translation().norm();
        event.correction_deg = angle_deg(change.linear());
      } else {
        seam = neighbourhood(*c.map, c.keyframe, kNeighbourhood);
        merge(map, *query, c, v, event);
        ++stats_.merges;
        const Pose S = query->T_cw.inverse() * v.T_cw;
        event.correction_m = S.translation().norm();
        event.correction_deg = angle_deg(S.linear());
      }
      for (const Id k : neighbourhood(map, query->id, kNeighbourhood)) seam.push_back(k);
      events_.push_back(event);
      last_loop_s_ = t;
      groups_.clear();
      corrected = true;
      map.mark_corrected();
      break;
    }
  }
  if (corrected) {
    // Welding BA around the seam, then the whole map (outside the lock).
    bundle_adjust_window(map, seam, camera_, levels_, config_.mapping.ba_iterations,
                         8.0 * config_.frontend.max_depth_baselines * camera_.baseline);
    global_bundle_adjustment(map);
    std::lock_guard<std::mutex> lock(map.mutex());
    map.mark_corrected();
  }
  {
    std::lock_guard<std::mutex> lock(map.mutex());
    if (const KeyFrame* kf = map.keyframe(keyframe)) {
      std::lock_guard<std::mutex> db_lock(database_mutex_);
      entry_keyframe_.push_back(kf->id);
      database_.add(kf->bow);
    }
  }
  stats_.total_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return corrected;
}

}  // namespace firebot::slam
