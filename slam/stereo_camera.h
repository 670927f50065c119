#pragma once
// The rectified stereo camera the SLAM works in: both images share fx, fy,
// cx, cy, rows are epipolar lines and the right camera sits `baseline`
// metres along the left camera's +x axis. Built once from the
// Rectification (core/calibration.h), so every stage projects the same way.
//
// Poses are T_cw (world -> camera, p_c = R_cw p_w + t_cw) as Eigen
// isometries; the outputs convert to T_wc (camera in the world) at the edge.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

namespace firebot {
struct Rectification;
}

namespace firebot::slam {

using Pose = Eigen::Isometry3d;

// A stereo observation: left pixel and the right image's column (the row is
// the same after rectification). right_u < 0: no right observation.
struct StereoObservation {
  double u = 0, v = 0, right_u = -1;
  bool stereo() const { return right_u >= 0; }
};

struct StereoCamera {
  double fx = 1, fy = 1, cx = 0, cy = 0;
  double baseline = 0;  // metres, > 0
  cv::Size size;

  double bf() const { return fx * baseline; }
  // Camera-frame point of a left pixel with stereo disparity d = u - right_u > 0.
  Eigen::Vector3d unproject(double u, double v, double depth) const {
    return {(u - cx) * depth / fx, (v - cy) * depth / fy, depth};
  }
  double depth_from_disparity(double disparity) const { return bf() / disparity; }
  // Projection of a camera-frame point with z > 0.
  StereoObservation project(const Eigen::Vector3d& p) const {
    const double inv_z = 1.0 / p.z();
    const double u = fx * p.x() * inv_z + cx;
    return {u, fy * p.y() * inv_z + cy, u - bf() * inv_z};
  }
  bool inside(double u, double v, double border = 0) const {
    return u >= border && v >= border && u < size.width - border && v < size.height - border;
  }

  // From the rectified projection matrices (P1, P2, baseline); CalibrationError
  // when they cannot describe a rectified pair.
  static StereoCamera from_rectification(const Rectification& rect);
};

// The rotation of a rotation vector (Rodrigues) and its inverse, for pose
// increments and errors.
Eigen::Matrix3d exp_so3(const Eigen::Vector3d& omega);
Eigen::Vector3d log_so3(const Eigen::Matrix3d& R);
// A pose with R, t re-orthonormalised (accumulated products drift).
Pose normalised(const Pose& T);

}  // namespace firebot::slam
