#include "slam/factor_jacobian_check.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "slam/ceres_factors.h"

namespace firebot::slam {

namespace {

using Vector = std::vector<double>;

Vector evaluate(const ceres::CostFunction& factor, const std::vector<Vector>& blocks) {
  std::vector<const double*> pointers;
  for (const Vector& b : blocks) pointers.push_back(b.data());
  Vector r(static_cast<std::size_t>(factor.num_residuals()));
  if (!factor.Evaluate(pointers.data(), r.data(), nullptr)) throw Error("Jacobian check: the factor failed to evaluate");
  return r;
}

int tangent_size(BlockKind kind, int ambient) { return kind == BlockKind::pose ? 6 : ambient; }

// The block moved by `amount` along tangent direction d.
Vector moved(const Vector& x, BlockKind kind, int d, double amount) {
  Vector out = x;
  if (kind == BlockKind::pose) {
    double delta[6] = {0, 0, 0, 0, 0, 0};
    delta[d] = amount;
    PoseManifold().Plus(x.data(), delta, out.data());
  } else {
    out[static_cast<std::size_t>(d)] += amount;
  }
  return out;
}

}  // namespace

std::vector<BlockJacobianCheck> check_tangent_jacobians(const ceres::CostFunction& factor,
                                                        const std::vector<const double*>& parameters,
                                                        const std::vector<BlockKind>& kinds, double step) {
  const std::vector<int32_t>& sizes = factor.parameter_block_sizes();
  if (parameters.size() != sizes.size() || kinds.size() != sizes.size())
    throw Error("Jacobian check: " + std::to_string(sizes.size()) + " parameter blocks expected");
  const int n_res = factor.num_residuals();
  std::vector<Vector> blocks;
  for (std::size_t k = 0; k < sizes.size(); ++k) {
    if (kinds[k] == BlockKind::pose && sizes[k] != 7)
      throw Error("Jacobian check: block " + std::to_string(k) + " is a pose but has " + std::to_string(sizes[k]) +
                  " values, not 7");
    blocks.emplace_back(parameters[k], parameters[k] + sizes[k]);
  }

  // The analytic Jacobians, row-major (residual x ambient size).
  std::vector<Vector> analytic;
  std::vector<double*> jac_pointers;
  for (int32_t size : sizes) analytic.emplace_back(static_cast<std::size_t>(n_res * size), 0.0);
  for (Vector& a : analytic) jac_pointers.push_back(a.data());
  Vector r0(static_cast<std::size_t>(n_res));
  if (!factor.Evaluate(parameters.data(), r0.data(), jac_pointers.data()))
    throw Error("Jacobian check: the factor failed to evaluate");

  std::vector<BlockJacobianCheck> out(sizes.size());
  for (std::size_t k = 0; k < sizes.size(); ++k) {
    const int ambient = sizes[k];
    for (int d = 0; d < tangent_size(kinds[k], ambient); ++d) {
      std::vector<Vector> plus = blocks, minus = blocks;
      plus[k] = moved(blocks[k], kinds[k], d, step);
      minus[k] = moved(blocks[k], kinds[k], d, -step);
      const Vector rp = evaluate(factor, plus), rm = evaluate(factor, minus);
      for (int i = 0; i < n_res; ++i) {
        const double numeric = (rp[static_cast<std::size_t>(i)] - rm[static_cast<std::size_t>(i)]) / (2 * step);
        const double value = analytic[k][static_cast<std::size_t>(i * ambient + d)];
        out[k].max_abs_error = std::max(out[k].max_abs_error, std::abs(value - numeric));
        out[k].max_abs_jacobian = std::max(out[k].max_abs_jacobian, std::abs(numeric));
      }
    }
    if (kinds[k] == BlockKind::pose)
      for (int i = 0; i < n_res; ++i)
        out[k].seventh_column_zero = out[k].seventh_column_zero && analytic[k][static_cast<std::size_t>(i * 7 + 6)] == 0.0;
  }
  return out;
}

}  // namespace firebot::slam
