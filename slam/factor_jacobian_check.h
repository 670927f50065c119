#pragma once
// Checks a factor's analytic Jacobians against central differences in the
// tangent space, the space Ceres actually steps in: a pose block is moved by
// PoseManifold::Plus (left increment [rho, phi], slam/optimizer.h), any
// other block by plain addition. For a pose block the analytic Jacobian's 6
// tangent columns are compared and its 7th column must be zero (the
// manifold's PlusJacobian is the fake [I6; 0]).
//
// This header includes Ceres (and glog: see slam/ceres_factors.h for tests).

#include <ceres/ceres.h>

#include <algorithm>
#include <vector>

namespace firebot::slam {

enum class BlockKind { pose, euclidean };

struct BlockJacobianCheck {
  double max_abs_error = 0;     // largest |analytic - numeric| entry
  double max_abs_jacobian = 0;  // largest |numeric| entry, for a relative bound
  bool seventh_column_zero = true;
  double relative_error() const { return max_abs_error / std::max(1.0, max_abs_jacobian); }
};

// One result per parameter block. `parameters` are the factor's blocks (left
// unchanged), `kinds` says which are poses; `step` is the tangent step.
std::vector<BlockJacobianCheck> check_tangent_jacobians(const ceres::CostFunction& factor,
                                                        const std::vector<const double*>& parameters,
                                                        const std::vector<BlockKind>& kinds, double step = 1e-6);

}  // namespace firebot::slam
