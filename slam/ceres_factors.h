#pragma once
// The Ceres pieces of slam/optimizer.h: the stereo reprojection factor with
// analytic Jacobians and the pose manifold (conventions in optimizer.h).
// This header includes Ceres, and with it glog, whose CHECK() replaces
// Catch's: a test includes it before catch.hpp and then #undef CHECK.

#include <ceres/ceres.h>

#include "slam/stereo_camera.h"

namespace firebot::slam {

// Residual = sqrt(information) * (observed - projected): [u, v, right_u]
// for a stereo observation, [u, v] for a monocular one.
class StereoReprojectionFactor : public ceres::CostFunction {
 public:
  StereoReprojectionFactor(const StereoCamera& camera, const StereoObservation& obs, double information);
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  StereoCamera camera_;
  StereoObservation obs_;
  double sqrt_info_;
};

// The same factor with the point held fixed (tracking): one pose block.
class PoseOnlyFactor : public ceres::CostFunction {
 public:
  PoseOnlyFactor(const StereoCamera& camera, const StereoObservation& obs, const Eigen::Vector3d& point,
                 double information);
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  StereoReprojectionFactor factor_;
  double point_[3];
};

class PoseManifold : public ceres::Manifold {
 public:
  int AmbientSize() const override { return 7; }
  int TangentSize() const override { return 6; }
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override;
  bool PlusJacobian(const double* x, double* jacobian) const override;
  bool Minus(const double* y, const double* x, double* y_minus_x) const override;
  bool MinusJacobian(const double* x, double* jacobian) const override;
};

}  // namespace firebot::slam
