#include "slam/optimizer.h"

#include "slam/ceres_factors.h"
#include "slam/imu_factors.h"

#include <cmath>

namespace firebot::slam {

// ---- the factor -----------------------------------------------------------------

StereoReprojectionFactor::StereoReprojectionFactor(const StereoCamera& camera, const StereoObservation& obs,
                                                   double information)
    : camera_(camera), obs_(obs), sqrt_info_(std::sqrt(information)) {
  set_num_residuals(obs.stereo() ? 3 : 2);
  mutable_parameter_block_sizes()->push_back(7);
  mutable_parameter_block_sizes()->push_back(3);
}

bool StereoReprojectionFactor::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const double* pose = parameters[0];
  const Eigen::Map<const Eigen::Vector3d> t(pose);
  const Eigen::Quaterniond q(pose[6], pose[3], pose[4], pose[5]);
  const Eigen::Matrix3d R = q.toRotationMatrix();
  const Eigen::Map<const Eigen::Vector3d> pw(parameters[1]);
  const Eigen::Vector3d pc = R * pw + t;
  const bool stereo = obs_.stereo();
  const int n = stereo ? 3 : 2;
  // Behind or on the camera plane: a large constant residual with zero
  // Jacobian keeps the solver away without dividing by zero.
  if (pc.z() < 1e-6) {
    for (int i = 0; i < n; ++i) residuals[i] = 1e3;
    if (jacobians) {
      if (jacobians[0]) std::fill(jacobians[0], jacobians[0] + n * 7, 0.0);
      if (jacobians[1]) std::fill(jacobians[1], jacobians[1] + n * 3, 0.0);
    }
    return true;
  }
  const StereoObservation proj = camera_.project(pc);
  residuals[0] = sqrt_info_ * (obs_.u - proj.u);
  residuals[1] = sqrt_info_ * (obs_.v - proj.v);
  if (stereo) residuals[2] = sqrt_info_ * (obs_.right_u - proj.right_u);
  if (!jacobians) return true;

  const double inv_z = 1.0 / pc.z(), inv_z2 = inv_z * inv_z;
  // d projection / d p_c (rows u, v, right_u), negated for residual = obs - proj.
  Eigen::Matrix<double, 3, 3> dproj;
  dproj << camera_.fx * inv_z, 0, -camera_.fx * pc.x() * inv_z2,  //
      0, camera_.fy * inv_z, -camera_.fy * pc.y() * inv_z2,       //
      camera_.fx * inv_z, 0, (-camera_.fx * pc.x() + camera_.bf()) * inv_z2;
  const Eigen::Matrix<double, 3, 3> dres = -sqrt_info_ * dproj;
  if (jacobians[0]) {
    Eigen::Matrix3d skew;
    skew << 0, -pc.z(), pc.y(), pc.z(), 0, -pc.x(), -pc.y(), pc.x(), 0;
    Eigen::Matrix<double, 3, 6> dpc;
    dpc.leftCols<3>().setIdentity();
    dpc.rightCols<3>() = -skew;
    const Eigen::Matrix<double, 3, 6> j = dres * dpc;
    for (int r = 0; r < n; ++r) {
      for (int c = 0; c < 6; ++c) jacobians[0][r * 7 + c] = j(r, c);
      jacobians[0][r * 7 + 6] = 0.0;
    }
  }
  if (jacobians[1]) {
    const Eigen::Matrix3d j = dres * R;
    for (int r = 0; r < n; ++r)
      for (int c = 0; c < 3; ++c) jacobians[1][r * 3 + c] = j(r, c);
  }
  return true;
}

PoseOnlyFactor::PoseOnlyFactor(const StereoCamera& camera, const StereoObservation& obs, const Eigen::Vector3d& point,
                               double information)
    : factor_(camera, obs, information), point_{point.x(), point.y(), point.z()} {
  set_num_residuals(obs.stereo() ? 3 : 2);
  mutable_parameter_block_sizes()->push_back(7);
}

bool PoseOnlyFactor::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const double* blocks[2] = {parameters[0], point_};
  double* jac[2] = {jacobians ? jacobians[0] : nullptr, nullptr};
  return factor_.Evaluate(blocks, residuals, jacobians ? jac : nullptr);
}

// ---- the pose manifold ------------------------------------------------------------

void pose_to_array(const Pose& T, double* out) {
  const Eigen::Quaterniond q(T.rotation());
  out[0] = T.translation().x();
  out[1] = T.translation().y();
  out[2] = T.translation().z();
  out[3] = q.x();
  out[4] = q.y();
  out[5] = q.z();
  out[6] = q.w();
}

Pose pose_from_array(const double* x) {
  Pose T = Pose::Identity();
  T.linear() = Eigen::Quaterniond(x[6], x[3], x[4], x[5]).normalized().toRotationMatrix();
  T.translation() = Eigen::Vector3d(x[0], x[1], x[2]);
  return T;
}

bool PoseManifold::Plus(const double* x, const double* delta, double* x_plus_delta) const {
  const Pose T = pose_from_array(x);
  const Eigen::Matrix3d dR = exp_so3(Eigen::Vector3d(delta[3], delta[4], delta[5]));
  Pose out = Pose::Identity();
  out.linear() = dR * T.rotation();
  out.translation() = dR * T.translation() + Eigen::Vector3d(delta[0], delta[1], delta[2]);
  pose_to_array(out, x_plus_delta);
  return true;
}

bool PoseManifold::PlusJacobian(const double*, double* jacobian) const {
  Eigen::Map<Eigen::Matrix<double, 7, 6, Eigen::RowMajor>> J(jacobian);
  J.setZero();
  J.topRows<6>().setIdentity();
  return true;
}

bool PoseManifold::Minus(const double* y, const double* x, double* y_minus_x) const {
  const Pose Ty = pose_from_array(y), Tx = pose_from_array(x);
  const Eigen::Matrix3d dR = Ty.rotation() * Tx.rotation().transpose();
  const Eigen::Vector3d phi = log_so3(dR);
  const Eigen::Vector3d rho = Ty.translation() - dR * Tx.translation();
  for (int i = 0; i < 3; ++i) {
    y_minus_x[i] = rho[i];
    y_minus_x[3 + i] = phi[i];
  }
  return true;
}

bool PoseManifold::MinusJacobian(const double*, double* jacobian) const {
  Eigen::Map<Eigen::Matrix<double, 6, 7, Eigen::RowMajor>> J(jacobian);
  J.setZero();
  J.leftCols<6>().setIdentity();
  return true;
}

// ---- pose-only -----------------------------------------------------------------------

namespace {

double squared_error(const StereoCamera& camera, const Pose& T_cw, const PoseObservation& o, bool& behind) {
  const Eigen::Vector3d pc = T_cw * o.point;
  behind = pc.z() <= 1e-6;
  if (behind) return 1e12;
  const StereoObservation p = camera.project(pc);
  double e = (o.obs.u - p.u) * (o.obs.u - p.u) + (o.obs.v - p.v) * (o.obs.v - p.v);
  if (o.obs.stereo()) e += (o.obs.right_u - p.right_u) * (o.obs.right_u - p.right_u);
  return e * o.information;
}

}  // namespace

int optimise_pose(const StereoCamera& camera, Pose& T_cw, std::vector<PoseObservation>& observations, int rounds) {
  if (observations.size() < 3) return 0;
  double x[7];
  pose_to_array(T_cw, x);
  for (auto& o : observations) o.outlier = false;
  int inliers = 0;
  std::vector<char> previous(observations.size(), 0);
  for (int round = 0; round < rounds; ++round) {
    ceres::Problem::Options problem_options;
    problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::Problem problem(problem_options);
    PoseManifold manifold;
    problem.AddParameterBlock(x, 7, &manifold);
    int used = 0;
    for (const auto& o : observations) {
      if (o.outlier) continue;
      const double delta = std::sqrt(o.obs.stereo() ? kChi2Stereo : kChi2Mono);
      problem.AddResidualBlock(new PoseOnlyFactor(camera, o.obs, o.point, o.information), new ceres::HuberLoss(delta), x);
      ++used;
    }
    if (used < 3) break;
    ceres::Solver::Options options;
    // Six unknowns: the normal equations are the cheapest exact solve.
    options.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
    options.max_num_iterations = round == 0 ? 10 : 5;  // later rounds start next to the optimum
    options.num_threads = 1;
    options.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(options, &problem, &summary);
    const Pose T = pose_from_array(x);
    inliers = 0;
    for (auto& o : observations) {
      bool behind = false;
      const double chi2 = squared_error(camera, T, o, behind);
      o.outlier = behind || chi2 > (o.obs.stereo() ? kChi2Stereo : kChi2Mono);
      if (!o.outlier) ++inliers;
    }
    if (inliers < 3) break;
    // The same outliers as after the last round: another round would solve
    // the same problem from its optimum, so the result is final.
    bool changed = round == 0;
    for (std::size_t i = 0; i < observations.size(); ++i) {
      changed = changed || previous[i] != static_cast<char>(observations[i].outlier);
      previous[i] = static_cast<char>(observations[i].outlier);
    }
    if (!changed) break;
  }
  T_cw = pose_from_array(x);
  return inliers;
}

// ---- local bundle adjustment ---------------------------------------------------------

namespace {

// The IMU edges of a visual-inertial window: an inertial factor and a bias
// random-walk factor per edge. A window without a fixed inertial state gets
// a weak prior on its oldest bias, so the biases have a gauge.
void add_inertial_terms(const BaProblem& problem, ceres::Problem& cp, std::vector<double>& poses,
                        std::vector<double>& velocities, std::vector<double>& biases) {
  bool anchored = false;
  for (std::size_t i = 0; i < problem.velocities.size(); ++i) {
    for (int k = 0; k < 3; ++k) velocities[i * 3 + static_cast<std::size_t>(k)] = problem.velocities[i][k];
    bias_to_array(problem.biases[i], &biases[i * 6]);
  }
  std::vector<bool> used(problem.velocities.size(), false);
  for (const BaInertialEdge& e : problem.inertial_edges) {
    const auto i = static_cast<std::size_t>(e.pose_i), j = static_cast<std::size_t>(e.pose_j);
    cp.AddResidualBlock(new InertialFactor(e.preintegration, problem.T_cb, problem.gravity_w, problem.inertial_sigma_scale), nullptr, &poses[i * 7],
                        &velocities[i * 3], &biases[i * 6], &poses[j * 7], &velocities[j * 3], &biases[j * 6]);
    cp.AddResidualBlock(new BiasWalkFactor(e.preintegration.bias_walk_covariance()), nullptr, &biases[i * 6],
                        &biases[j * 6]);
    used[i] = used[j] = true;
  }
  std::size_t oldest = problem.velocities.size();
  for (std::size_t i = 0; i < used.size(); ++i) {
    if (!used[i]) continue;
    if (oldest == problem.velocities.size()) oldest = i;
    if (problem.pose_fixed[i]) {
      cp.SetParameterBlockConstant(&velocities[i * 3]);
      cp.SetParameterBlockConstant(&biases[i * 6]);
      anchored = true;
    }
  }
  if (!anchored && oldest < problem.velocities.size()) {
    Matrix6d prior = Matrix6d::Zero();
    prior.diagonal() << 1e-4, 1e-4, 1e-4, 1e-2, 1e-2, 1e-2;  // (0.01 rad/s)^2, (0.1 m/s^2)^2
    cp.AddResidualBlock(new BiasPriorFactor(problem.biases[oldest], prior), nullptr, &biases[oldest * 6]);
  }
}

}  // namespace

BaResult local_bundle_adjustment(const StereoCamera& camera, BaProblem& problem, int iterations) {
  BaResult result;
  std::vector<double> poses(problem.poses.size() * 7);
  for (std::size_t i = 0; i < problem.poses.size(); ++i) pose_to_array(problem.poses[i], &poses[i * 7]);
  std::vector<double> points(problem.points.size() * 3);
  for (std::size_t i = 0; i < problem.points.size(); ++i)
    for (int k = 0; k < 3; ++k) points[i * 3 + static_cast<std::size_t>(k)] = problem.points[i][k];

  ceres::Problem::Options problem_options;
  problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem cp(problem_options);
  PoseManifold manifold;
  for (std::size_t i = 0; i < problem.poses.size(); ++i) {
    cp.AddParameterBlock(&poses[i * 7], 7, &manifold);
    if (problem.pose_fixed[i]) cp.SetParameterBlockConstant(&poses[i * 7]);
  }
  for (const auto& o : problem.observations) {
    const double delta = std::sqrt(o.obs.stereo() ? kChi2Stereo : kChi2Mono);
    cp.AddResidualBlock(new StereoReprojectionFactor(camera, o.obs, o.information), new ceres::HuberLoss(delta),
                        &poses[static_cast<std::size_t>(o.pose) * 7], &points[static_cast<std::size_t>(o.point) * 3]);
  }
  // Inertial blocks: velocity (3) and bias (6) per pose with a state.
  std::vector<double> velocities(problem.velocities.size() * 3), biases(problem.biases.size() * 6);
  if (!problem.inertial_edges.empty()) add_inertial_terms(problem, cp, poses, velocities, biases);
  ceres::Solver::Options options;
  // A window of about ten keyframes: the reduced camera system (60 x 60)
  // is small enough that the dense Schur complement is the fastest.
  options.linear_solver_type = ceres::DENSE_SCHUR;
  options.max_num_iterations = iterations;
  options.num_threads = 1;
  options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &cp, &summary);
  result.iterations = static_cast<int>(summary.iterations.size());
  result.initial_cost = summary.initial_cost;
  result.final_cost = summary.final_cost;

  for (std::size_t i = 0; i < problem.poses.size(); ++i) problem.poses[i] = pose_from_array(&poses[i * 7]);
  for (std::size_t i = 0; i < problem.points.size(); ++i)
    problem.points[i] = Eigen::Vector3d(points[i * 3], points[i * 3 + 1], points[i * 3 + 2]);
  if (!problem.inertial_edges.empty())
    for (std::size_t i = 0; i < problem.velocities.size(); ++i) {
      problem.velocities[i] = Eigen::Vector3d(velocities[i * 3], velocities[i * 3 + 1], velocities[i * 3 + 2]);
      problem.biases[i] = bias_from_array(&biases[i * 6]);
    }
  for (auto& o : problem.observations) {
    const Eigen::Vector3d pc = problem.poses[static_cast<std::size_t>(o.pose)] * problem.points[static_cast<std::size_t>(o.point)];
    if (pc.z() <= 1e-6) {
      o.outlier = true;
    } else {
      const StereoObservation p = camera.project(pc);
      double e = (o.obs.u - p.u) * (o.obs.u - p.u) + (o.obs.v - p.v) * (o.obs.v - p.v);
      if (o.obs.stereo()) e += (o.obs.right_u - p.right_u) * (o.obs.right_u - p.right_u);
      o.outlier = e * o.information > (o.obs.stereo() ? kChi2Stereo : kChi2Mono);
    }
    if (o.outlier) ++result.outliers;
  }
  return result;
}

}  // namespace firebot::slam
