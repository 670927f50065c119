#include "calib/procrustes.h"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace firebot::calib {
namespace {

Eigen::Vector3d mean_of(const std::vector<Eigen::Vector3d>& v) {
  Eigen::Vector3d m = Eigen::Vector3d::Zero();
  for (const auto& x : v) m += x;
  return v.empty() ? m : Eigen::Vector3d(m / static_cast<double>(v.size()));
}

}  // namespace

ProcrustesResult procrustes_rotation(const std::vector<Eigen::Vector3d>& c, const std::vector<Eigen::Vector3d>& b) {
  if (c.size() != b.size() || c.size() < 2)
    throw ConfigError("procrustes: needs at least 2 pairs of vectors (got " + std::to_string(c.size()) + " and " +
                      std::to_string(b.size()) + ")");
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < c.size(); ++i) H += c[i] * b[i].transpose();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d U = svd.matrixU(), V = svd.matrixV();
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (U * V.transpose()).determinant() < 0 ? -1.0 : 1.0;  // eq. 35
  ProcrustesResult r;
  r.R = U * D * V.transpose();  // eq. 34
  r.singular_values = svd.singularValues();
  r.reflection_prevented = D(2, 2) < 0;
  return r;
}

ProcrustesWithBias procrustes_rotation_with_bias(const std::vector<Eigen::Vector3d>& c,
                                                 const std::vector<Eigen::Vector3d>& b) {
  const Eigen::Vector3d mc = mean_of(c), mb = mean_of(b);
  std::vector<Eigen::Vector3d> cc, bc;
  cc.reserve(c.size());
  bc.reserve(b.size());
  for (const auto& x : c) cc.push_back(x - mc);
  for (const auto& x : b) bc.push_back(x - mb);
  ProcrustesWithBias r;
  r.rotation = procrustes_rotation(cc, bc);
  r.bias = mb - r.rotation.R.transpose() * mc;
  return r;
}

Eigen::Vector3d excitation(const std::vector<Eigen::Vector3d>& v) {
  if (v.empty()) return Eigen::Vector3d::Zero();
  const Eigen::Vector3d m = mean_of(v);
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (const auto& x : v) C += (x - m) * (x - m).transpose();
  C /= static_cast<double>(v.size());
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(C);
  Eigen::Vector3d s = eig.eigenvalues().cwiseMax(0.0).cwiseSqrt();  // ascending
  return {s[2], s[1], s[0]};
}

double rotation_angle_between(const Eigen::Matrix3d& A, const Eigen::Matrix3d& B) {
  const double cosine = std::clamp(((A.transpose() * B).trace() - 1.0) / 2.0, -1.0, 1.0);
  return std::acos(cosine);
}

}  // namespace firebot::calib
