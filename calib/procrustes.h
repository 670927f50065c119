#pragma once
// The rotation between two sensors from the angular rates both measured at
// the same instants (thesis sec. 4.1.5, eqs. 34-35): the orthogonal
// Procrustes problem, min over rotations R of sum |c_i - R b_i|^2, solved by
// the SVD of H = sum c_i b_i^T = U S V^T:
//
//   R = U D V^T,  D = diag(1, 1, det(U V^T))                 (34), (35)
//
// D keeps R a rotation where U V^T alone would be a reflection (noisy or
// nearly planar data); it flips the axis of the smallest singular value,
// the one the data fixes least.
//
// Observability: rates about one axis only fix R up to any rotation about
// that axis (c = R b holds for R Rot(axis, anything)); two independent
// axes fix it completely, and all three spread the noise over every
// direction. excitation() gives the RMS rate along the principal axes of
// the rates, so a caller can refuse one-axis motion.

#include <Eigen/Core>
#include <vector>

namespace firebot::calib {

struct ProcrustesResult {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();  // c ~ R b
  Eigen::Vector3d singular_values = Eigen::Vector3d::Zero();  // of H, descending
  bool reflection_prevented = false;  // det(U V^T) was -1: D flipped the last axis
};

// Eqs. 34-35 on the pairs (c_i, b_i); at least 2 pairs (ConfigError
// otherwise, or when the sizes differ).
ProcrustesResult procrustes_rotation(const std::vector<Eigen::Vector3d>& c, const std::vector<Eigen::Vector3d>& b);

// The same with an unknown constant offset of b (a gyro bias): c ~ R (b -
// bias). For a given R the best bias is mean(b) - R^T mean(c), so the
// rotation is eqs. 34-35 on the vectors less their means.
struct ProcrustesWithBias {
  ProcrustesResult rotation;
  Eigen::Vector3d bias = Eigen::Vector3d::Zero();
};
ProcrustesWithBias procrustes_rotation_with_bias(const std::vector<Eigen::Vector3d>& c,
                                                 const std::vector<Eigen::Vector3d>& b);

// RMS of v along its principal axes, descending (square roots of the
// eigenvalues of the covariance about the mean).
Eigen::Vector3d excitation(const std::vector<Eigen::Vector3d>& v);

// The angle of the rotation A^T B [rad]: how far apart two rotations are.
double rotation_angle_between(const Eigen::Matrix3d& A, const Eigen::Matrix3d& B);

}  // namespace firebot::calib
