#include "slam/local_mapping.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <set>

#include "slam/optimizer.h"
#include "slam/window_bundle_adjustment.h"

namespace firebot::slam {

LocalMapper::LocalMapper(const SlamConfig& config, const StereoCamera& camera, const ScaleLevels& levels, Atlas& atlas)
    : config_(config), camera_(camera), levels_(levels), atlas_(atlas) {}

namespace {

std::vector<Id> neighbour_ids(const Map& map, Id keyframe, int count) {
  std::vector<Id> out;
  for (const auto& [kf, shared] : map.covisible(keyframe)) {
    if (static_cast<int>(out.size()) >= count) break;
    out.push_back(kf);
  }
  return out;
}

Eigen::Matrix<double, 3, 4> projection(const StereoCamera& c, const Pose& T_cw) {
  Eigen::Matrix3d K;
  K << c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1;
  Eigen::Matrix<double, 3, 4> Rt;
  Rt.leftCols<3>() = T_cw.rotation();
  Rt.col(3) = T_cw.translation();
  return K * Rt;
}

// Linear (DLT) triangulation of one point seen in two views.
Eigen::Vector3d triangulate_dlt(const Eigen::Matrix<double, 3, 4>& P1, const Eigen::Matrix<double, 3, 4>& P2,
                                const cv::Point2f& a, const cv::Point2f& b) {
  Eigen::Matrix4d A;
  A.row(0) = a.x * P1.row(2) - P1.row(0);
  A.row(1) = a.y * P1.row(2) - P1.row(1);
  A.row(2) = b.x * P2.row(2) - P2.row(0);
  A.row(3) = b.y * P2.row(2) - P2.row(1);
  const Eigen::JacobiSVD<Eigen::Matrix4d> svd(A, Eigen::ComputeFullV);
  const Eigen::Vector4d X = svd.matrixV().col(3);
  return X.head<3>() / X[3];
}

}  // namespace

void LocalMapper::process(Map& map, Id keyframe_id) {
  const auto start = std::chrono::steady_clock::now();
  struct AddTime {
    std::chrono::steady_clock::time_point start;
    double& total;
    ~AddTime() { total += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count(); }
  } add_time{start, stats_.total_ms};
  std::unique_lock<std::mutex> lock(map.mutex());
  KeyFrame* kf = map.keyframe(keyframe_id);
  if (!kf) return;
  ++stats_.keyframes;
  ++keyframe_seq_;
  if (max_distance_ == 0 && !kf->features.descriptors.empty())
    max_distance_ = max_match_distance(config_.frontend, kf->features.descriptors, kf->features.norm);
  for (std::size_t i = 0; i < kf->points.size(); ++i) {
    const Id p = kf->points[i];
    if (!p) continue;
    MapPoint* mp = map.point(p);
    if (!mp) continue;
    if (mp->first_keyframe == keyframe_id) recent_.push_back({p, keyframe_seq_});
    else map.update_descriptor(p);
  }
  cull_recent_points(map, keyframe_id);
  const std::vector<Id> neighbours = neighbour_ids(map, keyframe_id, config_.mapping.covisible_keyframes);
  if (config_.mapping.triangulate_from_neighbours) {
    // The pairwise search runs without the lock, so tracking goes on.
    // It reads only what no other thread writes: keyframes' features are
    // fixed once made, their point lists change only in this thread, and
    // std::map nodes stay where they are while tracking inserts keyframes.
    std::vector<const KeyFrame*> others;
    for (std::size_t n = 0; n < std::min<std::size_t>(neighbours.size(), 5); ++n)
      if (const KeyFrame* other = map.keyframe(neighbours[n])) others.push_back(other);
    lock.unlock();
    const std::vector<NewPoint> found = triangulate(*kf, others);
    lock.lock();
    add_triangulated(map, *kf, found);
  }
  fuse(map, *kf, neighbours);
  lock.unlock();
  bundle_adjust(map, keyframe_id);
  lock.lock();
  cull_keyframes(map, keyframe_id);
}

void LocalMapper::cull_recent_points(Map& map, Id keyframe) {
  (void)keyframe;
  std::deque<Recent> kept;
  for (const Recent& r : recent_) {
    MapPoint* p = map.point(r.point);
    if (!p || p->bad) continue;
    const int age = keyframe_seq_ - r.keyframe_seq;
    const double ratio = p->visible > 0 ? static_cast<double>(p->found) / p->visible : 0.0;
    if (ratio < config_.mapping.cull_found_ratio ||
        (age >= 2 && static_cast<int>(p->observations.size()) < config_.mapping.cull_min_observations)) {
      map.erase_point(r.point);
      ++stats_.points_culled;
      continue;
    }
    if (age < 3) kept.push_back(r);
  }
  recent_ = std::move(kept);
}

std::vector<LocalMapper::NewPoint> LocalMapper::triangulate(const KeyFrame& kf, const std::vector<const KeyFrame*>& others) const {
  std::vector<NewPoint> found;
  std::vector<char> done(kf.features.size(), 0);
  const FrameFeatures& f1 = kf.features;
  const Pose T1 = kf.T_cw;
  const Eigen::Vector3d C1 = T1.inverse().translation();
  const auto P1 = projection(camera_, T1);
  const double max_stereo_depth = config_.frontend.max_depth_baselines * camera_.baseline;
  for (const KeyFrame* other : others) {
    const FrameFeatures& f2 = other->features;
    const Pose T2 = other->T_cw;
    const Eigen::Vector3d C2 = T2.inverse().translation();
    if ((C1 - C2).norm() < camera_.baseline) continue;  // stereo already sees more than this pair
    const auto P2 = projection(camera_, T2);
    // Fundamental matrix of the pair, for the epipolar check.
    const Pose T21 = T2 * T1.inverse();
    const Eigen::Vector3d t = T21.translation();
    Eigen::Matrix3d tx;
    tx << 0, -t.z(), t.y(), t.z(), 0, -t.x(), -t.y(), t.x(), 0;
    Eigen::Matrix3d K;
    K << camera_.fx, 0, camera_.cx, 0, camera_.fy, camera_.cy, 0, 0, 1;
    const Eigen::Matrix3d F = K.inverse().transpose() * tx * T21.rotation() * K.inverse();
    std::vector<char> taken(f2.size(), 0);
    for (std::size_t i = 0; i < f1.size(); ++i) {
      if (kf.points[i] || f1.depth[i] > 0 || done[i]) continue;  // mapped, a stereo point, or found already
      const Eigen::Vector3d x1(f1.keypoints[i].pt.x, f1.keypoints[i].pt.y, 1.0);
      const Eigen::Vector3d line = F * x1;
      const double line_norm = std::hypot(line.x(), line.y());
      if (line_norm <= 0) continue;
      double best = std::numeric_limits<double>::infinity(), second = best;
      int best_j = -1;
      for (std::size_t j = 0; j < f2.size(); ++j) {
        if (taken[j] || other->points[j]) continue;
        if (!ScaleLevels::neighbours(f1.levels[i], f2.levels[j])) continue;
        const Eigen::Vector3d x2(f2.keypoints[j].pt.x, f2.keypoints[j].pt.y, 1.0);
        if (std::abs(line.dot(x2)) / line_norm > 2.0 * levels_.scale(f2.levels[j])) continue;
        const double d = descriptor_distance(f1.descriptors.row(static_cast<int>(i)), f2.descriptors.row(static_cast<int>(j)), f1.norm);
        if (d < best) {
          second = best;
          best = d;
          best_j = static_cast<int>(j);
        } else if (d < second) {
          second = d;
        }
      }
      // A wrong partner on the epipolar line triangulates with no
      // reprojection error at all, so only unambiguous matches are used.
      if (best_j < 0 || !(best <= 0.7 * max_distance_) || !(best < 0.7 * second)) continue;
      const auto& kp2 = f2.keypoints[static_cast<std::size_t>(best_j)];
      const Eigen::Vector3d X = triangulate_dlt(P1, P2, f1.keypoints[i].pt, kp2.pt);
      if (!X.allFinite()) continue;
      const Eigen::Vector3d p1 = T1 * X, p2 = T2 * X;
      if (p1.z() <= 0.05 || p2.z() <= 0.05) continue;
      const double cos_parallax = (X - C1).normalized().dot((X - C2).normalized());
      if (cos_parallax > 0.9998) continue;  // too little parallax for a depth
      // Closer than the stereo range, the stereo search would have found
      // the point; a two-view point there is most likely a wrong match.
      if (p1.z() < 0.5 * max_stereo_depth || p1.z() > 4.0 * max_stereo_depth) continue;
      const StereoObservation r1 = camera_.project(p1), r2 = camera_.project(p2);
      const double e1 = std::hypot(r1.u - f1.keypoints[i].pt.x, r1.v - f1.keypoints[i].pt.y);
      const double e2 = std::hypot(r2.u - kp2.pt.x, r2.v - kp2.pt.y);
      if (e1 > 2.0 * levels_.scale(f1.levels[i]) || e2 > 2.0 * levels_.scale(f2.levels[static_cast<std::size_t>(best_j)])) continue;
      found.push_back({static_cast<int>(i), other->id, best_j, X});
      done[i] = 1;
      taken[static_cast<std::size_t>(best_j)] = 1;
    }
  }
  return found;
}

void LocalMapper::add_triangulated(Map& map, KeyFrame& kf, const std::vector<NewPoint>& found) {
  const Eigen::Vector3d C1 = kf.T_cw.inverse().translation();
  const FrameFeatures& f1 = kf.features;
  for (const NewPoint& n : found) {
    KeyFrame* other = map.keyframe(n.other);
    const std::size_t i = static_cast<std::size_t>(n.keypoint);
    // Fusing or an earlier candidate may have mapped either keypoint.
    if (!other || kf.points[i] || other->points[static_cast<std::size_t>(n.other_keypoint)]) continue;
    MapPoint p;
    p.id = atlas_.next_id();
    p.position = n.position;
    p.descriptor = f1.descriptors.row(n.keypoint);
    p.reference_keyframe = kf.id;
    p.first_keyframe = kf.id;
    p.reference_level = f1.levels[i];
    p.reference_depth = (n.position - C1).norm();
    p.intensity = f1.intensity[i];
    const Id pid = p.id;
    map.points().emplace(pid, std::move(p));
    map.add_observation(pid, kf.id, n.keypoint);
    map.add_observation(pid, other->id, n.other_keypoint);
    recent_.push_back({pid, keyframe_seq_});
    ++stats_.points_triangulated;
  }
}

void LocalMapper::fuse(Map& map, KeyFrame& kf, const std::vector<Id>& neighbours) {
  std::set<Id> candidates;
  for (Id n : neighbours)
    if (const KeyFrame* other = map.keyframe(n))
      for (Id p : other->points)
        if (p) candidates.insert(p);
  const FrameFeatures& f = kf.features;
  const KeypointGrid grid(f.keypoints, camera_.size);
  std::vector<int> near;
  for (Id id : candidates) {
    MapPoint* p = map.point(id);
    if (!p || p->bad || p->observations.count(kf.id)) continue;
    const Eigen::Vector3d pc = kf.T_cw * p->position;
    if (pc.z() <= 0.05) continue;
    const StereoObservation proj = camera_.project(pc);
    if (!camera_.inside(proj.u, proj.v)) continue;
    const double r = 3.0 * levels_.scale(p->reference_level);
    grid.within(proj.u, proj.v, r, near);
    double best = std::numeric_limits<double>::infinity();
    int best_k = -1;
    for (int k : near) {
      if (kf.points[static_cast<std::size_t>(k)]) continue;
      if (!ScaleLevels::neighbours(f.levels[static_cast<std::size_t>(k)], p->reference_level)) continue;
      const double d = descriptor_distance(p->descriptor, f.descriptors.row(k), f.norm);
      if (d < best) {
        best = d;
        best_k = k;
      }
    }
    if (best_k < 0 || !(best <= max_distance_)) continue;
    map.add_observation(id, kf.id, best_k);
    ++stats_.points_fused;
  }
}

void LocalMapper::bundle_adjust(Map& map, Id keyframe_id) {
  std::vector<Id> free = {keyframe_id};
  {
    std::lock_guard<std::mutex> lock(map.mutex());
    for (Id n : neighbour_ids(map, keyframe_id, config_.mapping.covisible_keyframes)) free.push_back(n);
  }
  const std::optional<InertialContext> inertial = inertial_ ? inertial_() : std::nullopt;
  const WindowBaOutcome outcome = bundle_adjust_window(map, free, camera_, levels_, config_.mapping.ba_iterations,
                                                       8.0 * config_.frontend.max_depth_baselines * camera_.baseline,
                                                       inertial ? &*inertial : nullptr);
  if (!outcome.ran) return;
  stats_.ba_ms += outcome.solve_ms;
  ++stats_.ba_runs;
  stats_.ba_iterations += outcome.iterations;
  stats_.points_culled += outcome.points_culled;
  stats_.ba_outliers += outcome.outliers;
}

void LocalMapper::cull_keyframes(Map& map, Id keyframe_id) {
  const Id first = map.keyframes().begin()->first;
  for (Id k : neighbour_ids(map, keyframe_id, config_.mapping.covisible_keyframes)) {
    if (k == first || k == keyframe_id) continue;
    const KeyFrame* kf = map.keyframe(k);
    if (!kf) continue;
    int total = 0, redundant = 0;
    for (std::size_t i = 0; i < kf->points.size(); ++i) {
      const MapPoint* p = kf->points[i] ? map.point(kf->points[i]) : nullptr;
      if (!p) continue;
      ++total;
      int observers = 0;
      for (const auto& [other, idx] : p->observations) {
        if (other == k) continue;
        const KeyFrame* o = map.keyframe(other);
        if (o && o->features.levels[static_cast<std::size_t>(idx)] <= kf->features.levels[i] + 1) ++observers;
      }
      if (observers >= config_.mapping.redundant_min_observers) ++redundant;
    }
    if (total > 0 && redundant > config_.mapping.redundant_ratio * total) {
      map.erase_keyframe(k);
      ++stats_.keyframes_culled;
    }
  }
}

}  // namespace firebot::slam
