#pragma once
// Bundle adjustment of a window of keyframes on a map: the given keyframes
// and every point they see are free; the other keyframes that see those
// points are held fixed; the map's first keyframe anchors the gauge when it
// is in the window (else the oldest keyframe when nothing else is fixed).
// Local mapping runs it on a keyframe and its covisible neighbours, loop
// closing on the whole map (global BA) or around a seam (welding BA).
//
// The map's mutex is held while the problem is built and while the result
// is written back, not while the solver runs on the copy. Afterwards,
// observations beyond the chi-square limit are erased and points pushed
// farther than `far_m` from their reference keyframe are dropped.

#include <functional>
#include <optional>
#include <vector>

#include "slam/map.h"
#include "slam/scale_levels.h"
#include "slam/stereo_camera.h"

namespace firebot::slam {

struct WindowBaOutcome {
  bool ran = false;  // false when the window had no observation
  int iterations = 0;
  int outliers = 0;
  int points_culled = 0;
  double solve_ms = 0;
};

// Thermal-inertial mode: keyframes of the window with an inertial state,
// consecutive in time and at most max_edge_s apart, are joined by their
// preintegrated IMU (slam/imu_factors.h); their velocities and biases are
// optimised with the poses.
struct InertialContext {
  // The IMU between two camera times at a bias; none where it has a gap.
  std::function<std::optional<Preintegration>(TimestampNs, TimestampNs, const ImuBias&)> preintegrate;
  Pose T_cb = Pose::Identity();
  Eigen::Vector3d gravity_w = Eigen::Vector3d::Zero();
  double max_edge_s = 3.0;
  double sigma_scale = 1.0;  // imu.inertial_ba_sigma_scale
};

WindowBaOutcome bundle_adjust_window(Map& map, const std::vector<Id>& free_keyframes, const StereoCamera& camera,
                                     const ScaleLevels& levels, int iterations, double far_m,
                                     const InertialContext* inertial = nullptr);

}  // namespace firebot::slam
