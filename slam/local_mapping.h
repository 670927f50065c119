#pragma once
// Local mapping: what happens to a keyframe after tracking made it.
//
//   observations -> point descriptors -> cull recent points seen too rarely
//   -> triangulate unmapped keypoints with neighbouring keyframes -> fuse
//   neighbours' points into the keyframe -> local bundle adjustment over the
//   covisibility window (fixed: the keyframes that only see its points) ->
//   cull redundant keyframes
//
// process() is a step function; slam_system runs it in a thread or inline.
// The map's mutex is held except while the solver runs on a copy.

#include <deque>
#include <functional>
#include <optional>

#include "slam/map.h"
#include "slam/slam_config.h"
#include "slam/window_bundle_adjustment.h"

namespace firebot::slam {

struct MappingStats {
  int keyframes = 0;
  int points_triangulated = 0;
  int points_fused = 0;
  int points_culled = 0;
  int keyframes_culled = 0;
  int ba_runs = 0;
  int ba_iterations = 0;
  int ba_outliers = 0;
  double total_ms = 0, ba_ms = 0;  // wall-clock time spent (not written in deterministic mode)
};

class LocalMapper {
 public:
  LocalMapper(const SlamConfig& config, const StereoCamera& camera, const ScaleLevels& levels, Atlas& atlas);
  void process(Map& map, Id keyframe);
  // Thermal-inertial mode: where local bundle adjustment gets its IMU edges
  // (none while the function returns none).
  void set_inertial(std::function<std::optional<InertialContext>()> context) { inertial_ = std::move(context); }
  const MappingStats& stats() const { return stats_; }

 private:
  void cull_recent_points(Map& map, Id keyframe);
  // A keypoint of the new keyframe matched with one of a neighbour and
  // triangulated from the two views.
  struct NewPoint {
    int keypoint;
    Id other;
    int other_keypoint;
    Eigen::Vector3d position;
  };
  std::vector<NewPoint> triangulate(const KeyFrame& kf, const std::vector<const KeyFrame*>& others) const;
  void add_triangulated(Map& map, KeyFrame& kf, const std::vector<NewPoint>& found);
  void fuse(Map& map, KeyFrame& kf, const std::vector<Id>& neighbours);
  void bundle_adjust(Map& map, Id keyframe);
  void cull_keyframes(Map& map, Id keyframe);

  const SlamConfig& config_;
  StereoCamera camera_;
  const ScaleLevels& levels_;
  Atlas& atlas_;  // for new ids
  std::function<std::optional<InertialContext>()> inertial_;
  double max_distance_ = 0;
  struct Recent {
    Id point;
    int keyframe_seq;
  };
  std::deque<Recent> recent_;
  int keyframe_seq_ = 0;
  MappingStats stats_;
};

}  // namespace firebot::slam
