#include "slam/tracking.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

#include "features/hamming.h"
#include "features/l2_match.h"
#include "slam/optimizer.h"
#include "slam/pnp_ransac.h"

namespace firebot::slam {

const char* to_string(FrameState state) {
  switch (state) {
    case FrameState::NotInitialised: return "not_initialised";
    case FrameState::Tracking: return "tracking";
    case FrameState::Relocalised: return "relocalised";
    case FrameState::Lost: return "lost";
    case FrameState::Frozen: return "frozen";
    case FrameState::NewMap: return "new_map";
    case FrameState::Bridged: return "bridged";
  }
  return "unknown";
}

Tracker::Tracker(const SlamConfig& config, const StereoCamera& camera, const ScaleLevels& levels, Atlas& atlas)
    : config_(config), camera_(camera), levels_(levels), atlas_(atlas) {}

void Tracker::follow_corrections(const Map& map) {
  if (map.id() != followed_map_) {
    followed_map_ = map.id();
    followed_corrections_ = map.corrections();
    return;
  }
  if (map.corrections() == followed_corrections_) return;
  followed_corrections_ = map.corrections();
  if (!anchor_kf_) return;
  if (const auto T_ref = map.keyframe_pose(anchor_kf_)) last_T_ = T_last_anchor_ * *T_ref;
}

Pose Tracker::predicted(TimestampNs t_ns, bool* from_prior) const {
  if (from_prior) *from_prior = false;
  if (prior_)
    if (const auto T = prior_(t_ns)) {
      if (from_prior) *from_prior = true;
      return *T;
    }
  return have_velocity_ ? Pose(velocity_ * last_T_) : last_T_;
}

// ---- projection search ----------------------------------------------------------------

int Tracker::search_by_projection(const FrameFeatures& frame, const KeypointGrid& grid, const Pose& T,
                                  const std::vector<Id>& points, double radius, std::vector<Match>& matches,
                                  std::vector<char>& used) const {
  Map& map = atlas_.current();
  std::set<Id> already;
  for (const auto& m : matches) already.insert(m.point);
  std::vector<int> candidates;
  int found = 0;
  const double log_factor = std::log(levels_.factor());
  for (Id id : points) {
    if (already.count(id)) continue;
    MapPoint* p = map.point(id);
    if (!p || p->bad) continue;
    const Eigen::Vector3d pc = T * p->position;
    if (pc.z() <= 0.05) continue;
    const StereoObservation proj = camera_.project(pc);
    if (!camera_.inside(proj.u, proj.v)) continue;
    const double distance = pc.norm();
    int predicted_level = p->reference_level;
    if (p->reference_depth > 0 && distance > 0)
      predicted_level += static_cast<int>(std::lround(std::log(p->reference_depth / distance) / log_factor));
    predicted_level = std::max(0, predicted_level);
    ++p->visible;
    const double r = radius * levels_.scale(predicted_level);
    grid.within(proj.u, proj.v, r, candidates);
    double best = std::numeric_limits<double>::infinity(), second = best;
    int best_k = -1;
    for (int k : candidates) {
      if (used[static_cast<std::size_t>(k)]) continue;
      if (std::abs(frame.levels[static_cast<std::size_t>(k)] - predicted_level) > 1) continue;
      const float ru = frame.right_u[static_cast<std::size_t>(k)];
      if (ru >= 0 && std::abs(ru - proj.right_u) > r) continue;
      const double d = descriptor_distance(p->descriptor, frame.descriptors.row(k), frame.norm);
      if (d < best) {
        second = best;
        best = d;
        best_k = k;
      } else if (d < second) {
        second = d;
      }
    }
    if (best_k < 0 || !(best <= max_distance_)) continue;
    if (std::isfinite(second) && !(best < config_.tracking.match_ratio * second)) continue;
    used[static_cast<std::size_t>(best_k)] = 1;
    matches.push_back({best_k, id});
    already.insert(id);
    ++found;
  }
  return found;
}

int Tracker::optimise(const FrameFeatures& frame, Pose& T, std::vector<Match>& matches) const {
  Map& map = atlas_.current();
  std::vector<PoseObservation> obs;
  std::vector<Match> kept;
  for (const auto& m : matches) {
    const MapPoint* p = map.point(m.point);
    if (!p || p->bad) continue;
    const auto& kp = frame.keypoints[static_cast<std::size_t>(m.keypoint)];
    PoseObservation o;
    o.obs = {kp.pt.x, kp.pt.y, frame.depth[static_cast<std::size_t>(m.keypoint)] > 0
                                   ? static_cast<double>(frame.right_u[static_cast<std::size_t>(m.keypoint)])
                                   : -1.0};
    o.point = p->position;
    o.information = levels_.information(frame.levels[static_cast<std::size_t>(m.keypoint)]);
    obs.push_back(o);
    kept.push_back(m);
  }
  const int inliers = optimise_pose(camera_, T, obs, config_.tracking.optimisation_rounds);
  matches.clear();
  for (std::size_t i = 0; i < obs.size(); ++i)
    if (!obs[i].outlier) matches.push_back(kept[i]);
  return inliers;
}

bool Tracker::track_with_motion(const FrameFeatures& frame, Pose& T, std::vector<Match>& matches) {
  const KeypointGrid grid(frame.keypoints, camera_.size);
  for (int attempt = 0; attempt < 2; ++attempt) {
    matches.clear();
    std::vector<char> used(frame.size(), 0);
    T = predicted(frame.t_ns);
    const double radius = config_.tracking.motion_search_radius_px * (attempt == 0 ? 1.0 : config_.tracking.wide_search_factor);
    search_by_projection(frame, grid, T, last_points_, radius, matches, used);
    if (static_cast<int>(matches.size()) < 20) continue;
    if (optimise(frame, T, matches) >= 10) return true;
  }
  return false;
}

std::vector<Id> Tracker::local_keyframes(const std::vector<Match>& matches) const {
  Map& map = atlas_.current();
  std::map<Id, int> votes;
  for (const auto& m : matches)
    if (const MapPoint* p = map.point(m.point))
      for (const auto& [kf, idx] : p->observations) ++votes[kf];
  std::vector<std::pair<Id, int>> ranked(votes.begin(), votes.end());
  std::stable_sort(ranked.begin(), ranked.end(), [](const auto& a, const auto& b) { return a.second > b.second; });
  std::vector<Id> out;
  std::set<Id> seen;
  const std::size_t limit = static_cast<std::size_t>(config_.tracking.local_keyframes);
  for (const auto& [kf, n] : ranked) {
    if (out.size() >= limit) break;
    if (seen.insert(kf).second) out.push_back(kf);
  }
  // Neighbours of the best ones widen the local map a little.
  const std::size_t first = out.size();
  for (std::size_t i = 0; i < std::min<std::size_t>(first, 3) && out.size() < limit; ++i)
    for (const auto& [kf, n] : map.covisible(out[i])) {
      if (out.size() >= limit) break;
      if (seen.insert(kf).second) out.push_back(kf);
    }
  if (out.empty() && map.keyframe(last_kf_)) out.push_back(last_kf_);
  return out;
}

int Tracker::track_local_map(const FrameFeatures& frame, Pose& T, std::vector<Match>& matches, std::vector<Id>& local) {
  Map& map = atlas_.current();
  std::vector<Id> points;
  std::set<Id> seen;
  local = local_keyframes(matches);
  for (Id kf_id : local) {
    const KeyFrame* kf = map.keyframe(kf_id);
    if (!kf) continue;
    for (Id p : kf->points)
      if (p && seen.insert(p).second) points.push_back(p);
  }
  std::sort(points.begin(), points.end());
  std::vector<char> used(frame.size(), 0);
  for (const auto& m : matches) used[static_cast<std::size_t>(m.keypoint)] = 1;
  const KeypointGrid grid(frame.keypoints, camera_.size);
  search_by_projection(frame, grid, T, points, config_.tracking.local_search_radius_px, matches, used);
  return optimise(frame, T, matches);
}

bool Tracker::relocalise(const FrameFeatures& frame, Pose& T, std::vector<Match>& matches) {
  Map& map = atlas_.current();
  // Points of the latest keyframes and of the keyframes that look most
  // like the frame (with their neighbours), matched by descriptor alone.
  std::vector<Id> keyframes;
  int taken = 0;
  for (auto it = map.keyframes().rbegin(); it != map.keyframes().rend() && taken < config_.tracking.relocalisation_keyframes; ++it, ++taken)
    keyframes.push_back(it->first);
  if (similar_)
    for (Id k : similar_(frame, map)) {
      keyframes.push_back(k);
      int neighbours = 0;
      for (const auto& [n, shared] : map.covisible(k))
        if (neighbours++ < 5) keyframes.push_back(n);
    }
  std::vector<Id> ids;
  std::set<Id> seen;
  for (Id k : keyframes)
    if (const KeyFrame* kf = map.keyframe(k))
      for (Id p : kf->points)
        if (p && seen.insert(p).second) ids.push_back(p);
  std::sort(ids.begin(), ids.end());
  std::vector<Id> usable;
  cv::Mat train;
  for (Id id : ids) {
    const MapPoint* p = map.point(id);
    if (!p || p->bad || p->descriptor.empty()) continue;
    train.push_back(p->descriptor);
    usable.push_back(id);
  }
  if (usable.size() < 10 || frame.descriptors.empty()) return false;
  const auto knn = frame.norm == DescriptorNorm::Hamming ? binary::knn_hamming(frame.descriptors, train, 2)
                                                         : l2::knn_l2(frame.descriptors, train, 2);
  std::vector<Eigen::Vector2d> pixels;
  std::vector<Eigen::Vector3d> points;
  std::vector<Match> candidates;
  std::set<Id> taken_points;
  for (std::size_t q = 0; q < knn.size(); ++q) {
    if (knn[q].empty() || !(knn[q][0].distance <= max_distance_)) continue;
    if (knn[q].size() > 1 && !(knn[q][0].distance < 0.8 * knn[q][1].distance)) continue;
    const Id id = usable[static_cast<std::size_t>(knn[q][0].trainIdx)];
    if (!taken_points.insert(id).second) continue;
    pixels.emplace_back(frame.keypoints[q].pt.x, frame.keypoints[q].pt.y);
    points.push_back(map.point(id)->position);
    candidates.push_back({static_cast<int>(q), id});
  }
  PnpOptions options;
  options.reprojection_px = config_.tracking.pnp_reprojection_px;
  options.iterations = config_.tracking.pnp_iterations;
  options.min_inliers = config_.tracking.min_inliers / 2 + 5;
  options.seed = config_.seed + frame.index;
  const PnpResult pnp = pnp_ransac(camera_, pixels, points, options);
  if (!pnp.ok) return false;
  T = pnp.T_cw;
  matches.clear();
  for (int i : pnp.inliers) matches.push_back(candidates[static_cast<std::size_t>(i)]);
  return optimise(frame, T, matches) >= options.min_inliers;
}

// ---- keyframes -------------------------------------------------------------------------

bool Tracker::need_keyframe(const FrameFeatures& frame, const std::vector<Match>& matches, bool mapping_idle) const {
  const auto& kp = config_.keyframes;
  const std::size_t since = frame.index - last_kf_index_;
  if (static_cast<int>(since) < kp.min_frames) return false;
  std::vector<char> tracked(frame.size(), 0);
  for (const auto& m : matches) tracked[static_cast<std::size_t>(m.keypoint)] = 1;
  int tracked_close = 0, untracked_close = 0;
  for (std::size_t i = 0; i < frame.size(); ++i)
    if (frame.depth[i] > 0) (tracked[i] ? tracked_close : untracked_close)++;
  const bool need_close = tracked_close < kp.close_points_min && untracked_close > 70;
  const int n = static_cast<int>(matches.size());
  const bool c1 = static_cast<int>(since) >= kp.max_frames || mapping_idle ||
                  n < 0.25 * reference_tracked_ || need_close;
  const bool c2 = (n < kp.tracked_ratio * reference_tracked_ || need_close) && n > 15;
  return c1 && c2;
}

void Tracker::create_stereo_points(KeyFrame& kf, Map& map) {
  const Pose T_wc = kf.T_cw.inverse();
  const FrameFeatures& f = kf.features;
  for (std::size_t i = 0; i < f.size(); ++i) {
    if (kf.points[i] || !(f.depth[i] > 0)) continue;
    MapPoint p;
    p.id = atlas_.next_id();
    p.position = T_wc * camera_.unproject(f.keypoints[i].pt.x, f.keypoints[i].pt.y, f.depth[i]);
    p.descriptor = f.descriptors.row(static_cast<int>(i));
    p.reference_keyframe = kf.id;
    p.first_keyframe = kf.id;
    p.reference_level = f.levels[i];
    p.reference_depth = (p.position - T_wc.translation()).norm();
    p.intensity = f.intensity[i];
    const Id pid = p.id;
    map.points().emplace(pid, std::move(p));
    map.add_observation(pid, kf.id, static_cast<int>(i));
  }
}

Id Tracker::create_keyframe(FrameFeatures&& frame, const Pose& T, const std::vector<Match>& matches) {
  Map& map = atlas_.current();
  KeyFrame kf;
  kf.id = atlas_.next_id();
  kf.T_cw = T;
  kf.points.assign(frame.size(), 0);
  kf.features = std::move(frame);
  const Id id = kf.id;
  map.keyframes().emplace(id, std::move(kf));
  KeyFrame& stored = *map.keyframe(id);
  for (const auto& m : matches) map.add_observation(m.point, id, m.keypoint);
  create_stereo_points(stored, map);
  last_kf_ = id;
  last_kf_index_ = stored.features.index;
  reference_kf_ = id;
  reference_tracked_ = 0;
  for (Id p : stored.points) reference_tracked_ += p ? 1 : 0;
  last_points_.clear();
  for (Id p : stored.points)
    if (p) last_points_.push_back(p);
  return id;
}

bool Tracker::initialise(FrameFeatures& frame, FrameResult& result) {
  if (frame.stereo_count() < config_.keyframes.min_stereo_points_new_map) return false;
  Map& map = atlas_.current();
  std::lock_guard<std::mutex> lock(map.mutex());
  const Pose T = have_last_ ? predicted(frame.t_ns) : Pose::Identity();
  result.new_keyframe = create_keyframe(std::move(frame), T, {});
  result.state = FrameState::NewMap;
  result.has_pose = true;
  result.T_cw = T;
  result.reference_keyframe = result.new_keyframe;
  anchor_kf_ = result.new_keyframe;
  T_last_anchor_ = Pose::Identity();
  followed_map_ = map.id();
  followed_corrections_ = map.corrections();
  result.tracked = reference_tracked_;
  result.map_id = map.id();
  have_velocity_ = have_last_ && have_velocity_;
  last_T_ = T;
  have_last_ = true;
  lost_since_s_.reset();
  return true;
}

void Tracker::lost(FrameResult& result, double t_s) {
  result.state = FrameState::Lost;
  if (!lost_since_s_) lost_since_s_ = t_s;
  // The motion model keeps running so that a new map starts where the
  // robot probably is. With a motion prior (the IMU) the pose is known well
  // enough to keep the map for a while: the frame is bridged.
  bool from_prior = false;
  last_T_ = predicted(result.t_ns, &from_prior);
  const double limit = from_prior ? std::max(config_.atlas.lost_time_s, bridge_s_) : config_.atlas.lost_time_s;
  if (from_prior && t_s - *lost_since_s_ <= limit) {
    result.state = FrameState::Bridged;
    result.has_pose = true;
    result.T_cw = last_T_;
  }
  if (t_s - *lost_since_s_ > limit) start_new_map_ = true;
}

FrameResult Tracker::track(FrameFeatures&& frame, bool mapping_idle) {
  FrameResult result;
  result.index = frame.index;
  result.t_ns = frame.t_ns;
  result.keypoints = static_cast<int>(frame.size());
  result.stereo = frame.stereo_count();
  tracked_uv_.clear();
  if (max_distance_ == 0 && !frame.descriptors.empty())
    max_distance_ = max_match_distance(config_.frontend, frame.descriptors, frame.norm);
  const double t_s = ns_to_seconds(frame.t_ns);

  if (atlas_.empty()) atlas_.start_map();
  if (start_new_map_ && !atlas_.current().keyframes().empty()) {
    atlas_.start_map();
    start_new_map_ = false;
    last_points_.clear();
  }
  Map& map = atlas_.current();
  result.map_id = map.id();
  if (map.keyframes().empty()) {
    if (!initialise(frame, result)) {
      result.state = have_last_ ? FrameState::Lost : FrameState::NotInitialised;
      if (have_last_) last_T_ = predicted(frame.t_ns);
    }
    last_index_ = result.index;
    return result;
  }

  std::lock_guard<std::mutex> lock(map.mutex());
  follow_corrections(map);
  Pose T;
  std::vector<Match> matches;
  bool ok = track_with_motion(frame, T, matches);
  bool relocalised = false;
  if (!ok) ok = relocalised = relocalise(frame, T, matches);
  std::vector<Id> local;  // the local map's keyframes, the first sharing the most points
  int inliers = ok ? track_local_map(frame, T, matches, local) : 0;
  ok = ok && inliers >= config_.tracking.min_inliers;
  if (!ok) {
    lost(result, t_s);
    last_index_ = result.index;
    return result;
  }
  lost_since_s_.reset();
  for (const auto& m : matches)
    if (MapPoint* p = map.point(m.point)) ++p->found;
  for (const auto& m : matches) tracked_uv_.push_back(frame.keypoints[static_cast<std::size_t>(m.keypoint)].pt);
  result.state = relocalised ? FrameState::Relocalised : FrameState::Tracking;
  result.has_pose = true;
  result.T_cw = T;
  result.tracked = inliers;
  velocity_ = T * last_T_.inverse();
  have_velocity_ = true;
  last_T_ = T;
  have_last_ = true;
  last_index_ = result.index;
  // The keyframe sharing the most points is the reference of this pose.
  if (!local.empty()) reference_kf_ = local.front();
  if (reference_tracked_ == 0)
    // Relocalised into a loaded map: no keyframe of this run yet to compare with.
    if (const KeyFrame* ref = map.keyframe(reference_kf_))
      for (Id p : ref->points) reference_tracked_ += p ? 1 : 0;
  if (need_keyframe(frame, matches, mapping_idle)) {
    result.new_keyframe = create_keyframe(std::move(frame), T, matches);
    reference_kf_ = result.new_keyframe;
  } else {
    last_points_.clear();
    for (const auto& m : matches) last_points_.push_back(m.point);
  }
  result.reference_keyframe = reference_kf_;
  if (const KeyFrame* ref = map.keyframe(reference_kf_)) {
    result.T_c_ref = T * ref->T_cw.inverse();
    anchor_kf_ = reference_kf_;
    T_last_anchor_ = result.T_c_ref;
  }
  return result;
}

FrameResult Tracker::propagate_frozen(std::size_t index, TimestampNs t_ns) {
  FrameResult result;
  result.index = index;
  result.t_ns = t_ns;
  result.state = FrameState::Frozen;
  tracked_uv_.clear();
  result.map_id = atlas_.empty() ? -1 : atlas_.current().id();
  if (!have_last_) return result;
  last_T_ = predicted(t_ns);
  result.has_pose = true;
  result.T_cw = last_T_;
  last_index_ = index;
  return result;
}

}  // namespace firebot::slam
