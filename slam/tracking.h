#pragma once
// Tracking: the pose of every frame against the current map of the atlas.
//
//   constant-velocity prediction -> projection search of the last frame's
//   points (widened once) -> pose-only optimisation -> projection search of
//   the local map (points of the keyframes that see the tracked points and
//   their covisible ones) -> pose-only optimisation -> keyframe decision
//
// When the prediction fails: PnP RANSAC against the map's latest keyframes.
// Frozen frames (FFC/NUC) are not tracked: their pose is propagated with the
// motion model and the frame is marked. Lost longer than atlas.lost_time_s:
// the map is kept and a new one starts, at the propagated pose so that the
// trajectory stays in one frame.
//
// track() is a step function: the caller decides the threads (slam_system).

#include <functional>
#include <optional>

#include "slam/frontend.h"
#include "slam/map.h"
#include "slam/slam_config.h"

namespace firebot::slam {

// Bridged: tracking is lost but the IMU propagates the pose (thermal-inertial
// mode), for up to imu.bridge_max_s without starting a new map.
enum class FrameState { NotInitialised, Tracking, Relocalised, Lost, Frozen, NewMap, Bridged };
const char* to_string(FrameState state);

struct FrameResult {
  std::size_t index = 0;
  TimestampNs t_ns = 0;
  FrameState state = FrameState::NotInitialised;
  bool has_pose = false;   // Tracking, Relocalised, NewMap, Frozen and Bridged (propagated)
  Pose T_cw = Pose::Identity();
  Id reference_keyframe = 0;           // the pose is kept relative to it
  Pose T_c_ref = Pose::Identity();     // so that bundle adjustment moves it along
  int map_id = -1;
  int tracked = 0;         // inlier map points
  int keypoints = 0, stereo = 0;
  Id new_keyframe = 0;     // 0 when none
  // Wall-clock time of the stages [ms] (not written in deterministic mode).
  double prepare_ms = 0, frontend_ms = 0, tracking_ms = 0;
};

class Tracker {
 public:
  // `mapping_idle` says whether local mapping could take a keyframe now
  // (always true in deterministic mode).
  Tracker(const SlamConfig& config, const StereoCamera& camera, const ScaleLevels& levels, Atlas& atlas);

  FrameResult track(FrameFeatures&& frame, bool mapping_idle);
  // Keyframes of a map that look like a frame (the vocabulary's database);
  // relocalisation then also tries them, not only the map's latest ones.
  using SimilarKeyframes = std::function<std::vector<Id>(const FrameFeatures&, const Map&)>;
  void set_similar_keyframes(SimilarKeyframes similar) { similar_ = std::move(similar); }
  FrameResult propagate_frozen(std::size_t index, TimestampNs t_ns);
  // A pose prediction for a frame time that replaces the constant-velocity
  // model when it has one (the IMU's, slam/imu_fusion.h). While it has one,
  // a lost tracking keeps its map for `bridge_s` seconds (at least
  // atlas.lost_time_s) and lost frames get its pose (FrameState::Bridged).
  using MotionPrior = std::function<std::optional<Pose>(TimestampNs)>;
  void set_motion_prior(MotionPrior prior, double bridge_s) {
    prior_ = std::move(prior);
    bridge_s_ = bridge_s;
  }
  int maps_started() const { return static_cast<int>(atlas_.maps().size()); }
  // The last frame's tracked keypoints (left image), empty when it was not tracked.
  const std::vector<cv::Point2f>& tracked_keypoints() const { return tracked_uv_; }

 private:
  struct Match {
    int keypoint;
    Id point;
  };
  bool initialise(FrameFeatures& frame, FrameResult& result);
  bool track_with_motion(const FrameFeatures& frame, Pose& T, std::vector<Match>& matches);
  bool relocalise(const FrameFeatures& frame, Pose& T, std::vector<Match>& matches);
  // `local` receives the local map's keyframes, most shared points first.
  int track_local_map(const FrameFeatures& frame, Pose& T, std::vector<Match>& matches, std::vector<Id>& local);
  int search_by_projection(const FrameFeatures& frame, const KeypointGrid& grid, const Pose& T,
                           const std::vector<Id>& points, double radius, std::vector<Match>& matches,
                           std::vector<char>& used) const;
  int optimise(const FrameFeatures& frame, Pose& T, std::vector<Match>& matches) const;
  bool need_keyframe(const FrameFeatures& frame, const std::vector<Match>& matches, bool mapping_idle) const;
  Id create_keyframe(FrameFeatures&& frame, const Pose& T, const std::vector<Match>& matches);
  void create_stereo_points(KeyFrame& kf, Map& map);
  std::vector<Id> local_keyframes(const std::vector<Match>& matches) const;
  // The motion prior's pose at t, else the constant-velocity model's.
  Pose predicted(TimestampNs t_ns, bool* from_prior = nullptr) const;
  void lost(FrameResult& result, double t_s);
  // After loop closing moved the map's keyframes: the last pose follows its
  // reference keyframe, so the motion model predicts in the corrected map.
  void follow_corrections(const Map& map);

  const SlamConfig& config_;
  StereoCamera camera_;
  const ScaleLevels& levels_;
  Atlas& atlas_;
  double max_distance_ = 0;  // descriptor distance limit, set on the first frame

  // Motion model and the last frame.
  bool have_last_ = false;
  Pose last_T_ = Pose::Identity();
  Pose velocity_ = Pose::Identity();  // T_last * T_before^-1
  bool have_velocity_ = false;
  std::vector<Id> last_points_;       // map points tracked in the last frame
  std::vector<cv::Point2f> tracked_uv_;  // and where they were seen
  std::size_t last_index_ = 0;
  Id reference_kf_ = 0;
  Id last_kf_ = 0;
  std::size_t last_kf_index_ = 0;
  int reference_tracked_ = 0;
  // The last tracked pose relative to its reference keyframe, and the map
  // corrections already followed.
  Id anchor_kf_ = 0;
  Pose T_last_anchor_ = Pose::Identity();
  int followed_map_ = -1, followed_corrections_ = 0;
  SimilarKeyframes similar_;
  MotionPrior prior_;
  double bridge_s_ = 0;
  // Loss bookkeeping.
  std::optional<double> lost_since_s_;
  bool start_new_map_ = false;
};

}  // namespace firebot::slam
