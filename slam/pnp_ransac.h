#pragma once
// Camera pose from 2D-3D correspondences with outliers: RANSAC over minimal
// P3P samples (OpenCV's AP3P solver, 3 points + 1 to pick the solution), then
// a refinement on all inliers. The generator is seeded by the caller, so
// the result is the same on every run (--deterministic).

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "slam/stereo_camera.h"

namespace firebot::slam {

struct PnpOptions {
  double reprojection_px = 3.0;  // inlier threshold
  int iterations = 200;          // at most; fewer when the inlier share allows
  double confidence = 0.999;
  int min_inliers = 15;
  std::uint64_t seed = 1;
};

struct PnpResult {
  bool ok = false;
  Pose T_cw = Pose::Identity();
  std::vector<int> inliers;  // indices into the correspondences
  int iterations = 0;
};

// pixels[i] is where world point points[i] is seen in the (rectified left)
// camera. Needs >= 4 correspondences.
PnpResult pnp_ransac(const StereoCamera& camera, const std::vector<Eigen::Vector2d>& pixels,
                     const std::vector<Eigen::Vector3d>& points, const PnpOptions& options);

}  // namespace firebot::slam
