#pragma once
// Ceres problems of the SLAM: the pose-only optimisation of tracking and the
// local bundle adjustment of mapping, over one stereo reprojection factor
// (slam/ceres_factors.h; this header keeps Ceres and glog out of its users).
//
// Parameter blocks: a pose T_cw as 7 doubles [tx ty tz qx qy qz qw] on the
// manifold of left increments T <- Exp(delta) T with delta = [rho, phi]
// (R <- exp(phi) R, t <- exp(phi) t + rho), and a point as 3 doubles (world).
// The factor's analytic Jacobians are written for that increment: d p_c /
// d rho = I, d p_c / d phi = -[p_c]x, d p_c / d p_w = R. (The ambient 7-column
// Jacobian holds the 6 tangent columns and a zero column, and the manifold's
// PlusJacobian is [I6; 0], so Ceres's product is the tangent Jacobian.)

#include <vector>

#include "slam/imu_preintegration.h"
#include "slam/stereo_camera.h"

namespace firebot::slam {

void pose_to_array(const Pose& T, double* out);
Pose pose_from_array(const double* x);

// Chi-square limits (95 %) of a squared, information-weighted residual.
constexpr double kChi2Mono = 5.991;
constexpr double kChi2Stereo = 7.815;

// ---- pose-only optimisation ------------------------------------------------

struct PoseObservation {
  StereoObservation obs;
  Eigen::Vector3d point;  // world
  double information = 1;
  bool outlier = false;
};

// Optimises T_cw over the observations (Huber loss at the chi-square limit),
// re-classifying outliers after each of `rounds` rounds (ORB-SLAM's scheme:
// outliers are left out of the next round, and may come back). Returns the
// number of inliers.
int optimise_pose(const StereoCamera& camera, Pose& T_cw, std::vector<PoseObservation>& observations, int rounds);

// ---- local bundle adjustment ------------------------------------------------

struct BaObservation {
  int pose = 0;   // index into BaProblem::poses
  int point = 0;  // index into BaProblem::points
  StereoObservation obs;
  double information = 1;
  bool outlier = false;  // set by local_bundle_adjustment
};

// Visual-inertial terms (thermal-inertial mode): poses with a velocity and
// bias state, and preintegrated IMU edges between consecutive ones. A fixed
// pose keeps its velocity and bias fixed too.
struct BaInertialEdge {
  int pose_i = 0, pose_j = 0;  // indices into BaProblem::poses, i before j
  Preintegration preintegration;
};

struct BaProblem {
  std::vector<Pose> poses;
  std::vector<bool> pose_fixed;
  std::vector<Eigen::Vector3d> points;
  std::vector<BaObservation> observations;
  // Inertial (empty in stereo mode): per pose, whether it has a state.
  std::vector<bool> has_inertial;
  std::vector<Eigen::Vector3d> velocities;
  std::vector<ImuBias> biases;
  std::vector<BaInertialEdge> inertial_edges;
  Pose T_cb = Pose::Identity();  // camera <- body
  Eigen::Vector3d gravity_w = Eigen::Vector3d::Zero();
  double inertial_sigma_scale = 1.0;  // widens the preintegration's sigmas
};

struct BaResult {
  int iterations = 0;
  double initial_cost = 0, final_cost = 0;
  int outliers = 0;
};

// Optimises the free poses and all points (Huber loss), then flags
// observations beyond the chi-square limit or behind the camera as outliers.
BaResult local_bundle_adjustment(const StereoCamera& camera, BaProblem& problem, int iterations);

}  // namespace firebot::slam
