// The SLAM's Ceres problems (slam/optimizer.h): the stereo reprojection
// factor's analytic Jacobians against numeric differentiation on the pose
// manifold, the manifold itself, the pose-only optimisation with gross
// outliers and the local bundle adjustment on a synthetic problem.

// slam/ceres_factors.h includes Ceres, which includes glog, whose CHECK(condition)
// aborts the process instead of reporting to Catch. It comes first, and its
// CHECK is dropped before Catch defines its own (the other glog macros,
// CHECK_EQ and so on, do not clash with Catch's names).
#include "slam/ceres_factors.h"  // first: glog's CHECK, then Catch's
#undef CHECK
#include "slam/optimizer.h"

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <random>
#include <vector>

#include "tests/slam_fixtures.h"

namespace firebot::slam {
namespace {

using testing::test_camera;
using testing::gaussian;
using testing::uniform;

Pose random_pose(std::mt19937_64& rng, double max_angle_rad, double max_translation) {
  const Eigen::Vector3d axis(uniform(rng, -1, 1), uniform(rng, -1, 1), uniform(rng, -1, 1));
  Pose T = Pose::Identity();
  T.linear() = exp_so3(axis.normalized() * uniform(rng, 0, max_angle_rad));
  T.translation() = Eigen::Vector3d(uniform(rng, -1, 1), uniform(rng, -1, 1), uniform(rng, -1, 1)) * max_translation;
  return T;
}

// A world point that pose T sees in its image at depth z in [z_min, z_max].
Eigen::Vector3d point_in_view(std::mt19937_64& rng, const StereoCamera& camera, const Pose& T_cw, double z_min,
                              double z_max, double border = 20) {
  const double u = uniform(rng, border, camera.size.width - border);
  const double v = uniform(rng, border, camera.size.height - border);
  const Eigen::Vector3d pc = camera.unproject(u, v, uniform(rng, z_min, z_max));
  return T_cw.inverse() * pc;
}

double rotation_error_deg(const Pose& a, const Pose& b) {
  return log_so3(a.rotation() * b.rotation().transpose()).norm() * 180.0 / M_PI;
}

double translation_error(const Pose& a, const Pose& b) { return (a.translation() - b.translation()).norm(); }

// Pose error as the camera centre's error and the rotation's angle (the
// translation of T_cw mixes the rotation in at the scene's distance).
double centre_error(const Pose& a, const Pose& b) {
  return (a.inverse().translation() - b.inverse().translation()).norm();
}

// ---- the factor -------------------------------------------------------------------

TEST_CASE("reprojection factor: analytic Jacobians agree with numeric ones on the manifold", "[slam][optimizer]") {
  const StereoCamera camera = test_camera();
  const PoseManifold manifold;
  std::mt19937_64 rng(7);
  double worst_pose = 0, worst_point = 0;
  int checked = 0;
  for (int trial = 0; trial < 20; ++trial) {
    const Pose T = random_pose(rng, 1.5, 3.0);
    const Eigen::Vector3d pw = point_in_view(rng, camera, T, 0.8, 20.0, -50);
    const StereoObservation truth = camera.project(T * pw);
    for (const bool stereo : {true, false}) {
      // An observation a few pixels off, so the residuals are not zero.
      StereoObservation obs{truth.u + uniform(rng, -3, 3), truth.v + uniform(rng, -3, 3), -1};
      if (stereo) obs.right_u = std::max(0.0, truth.right_u + uniform(rng, -3, 3));
      const double information = uniform(rng, 0.3, 1.0);
      const StereoReprojectionFactor factor(camera, obs, information);
      const int n = stereo ? 3 : 2;
      REQUIRE(factor.num_residuals() == n);
      REQUIRE(factor.parameter_block_sizes() == std::vector<int>{7, 3});

      double x[7], p[3] = {pw.x(), pw.y(), pw.z()};
      pose_to_array(T, x);
      const double* params[2] = {x, p};
      double residuals[3], j_pose[3 * 7], j_point[3 * 3];
      double* jacobians[2] = {j_pose, j_point};
      REQUIRE(factor.Evaluate(params, residuals, jacobians));
      for (int r = 0; r < n; ++r) CHECK(j_pose[r * 7 + 6] == 0.0);  // the ambient 7th column

      // Central differences over the 6 tangent directions (Plus) and the 3 coordinates.
      Eigen::Matrix<double, 3, 6> numeric_pose = Eigen::Matrix<double, 3, 6>::Zero();
      Eigen::Matrix<double, 3, 3> numeric_point = Eigen::Matrix<double, 3, 3>::Zero();
      const double h = 1e-6;
      for (int k = 0; k < 6; ++k) {
        double delta[6] = {0, 0, 0, 0, 0, 0}, xp[7], xm[7], rp[3], rm[3];
        delta[k] = h;
        manifold.Plus(x, delta, xp);
        delta[k] = -h;
        manifold.Plus(x, delta, xm);
        const double* pp[2] = {xp, p};
        const double* pm[2] = {xm, p};
        factor.Evaluate(pp, rp, nullptr);
        factor.Evaluate(pm, rm, nullptr);
        for (int r = 0; r < n; ++r) numeric_pose(r, k) = (rp[r] - rm[r]) / (2 * h);
      }
      for (int k = 0; k < 3; ++k) {
        double qp[3] = {p[0], p[1], p[2]}, qm[3] = {p[0], p[1], p[2]}, rp[3], rm[3];
        qp[k] += h;
        qm[k] -= h;
        const double* pp[2] = {x, qp};
        const double* pm[2] = {x, qm};
        factor.Evaluate(pp, rp, nullptr);
        factor.Evaluate(pm, rm, nullptr);
        for (int r = 0; r < n; ++r) numeric_point(r, k) = (rp[r] - rm[r]) / (2 * h);
      }
      Eigen::Matrix<double, 3, 6> analytic_pose = Eigen::Matrix<double, 3, 6>::Zero();
      Eigen::Matrix<double, 3, 3> analytic_point = Eigen::Matrix<double, 3, 3>::Zero();
      for (int r = 0; r < n; ++r) {
        for (int c = 0; c < 6; ++c) analytic_pose(r, c) = j_pose[r * 7 + c];
        for (int c = 0; c < 3; ++c) analytic_point(r, c) = j_point[r * 3 + c];
      }
      const double e_pose = (analytic_pose - numeric_pose).norm() / analytic_pose.norm();
      const double e_point = (analytic_point - numeric_point).norm() / analytic_point.norm();
      INFO("trial " << trial << (stereo ? " stereo" : " mono") << ": relative errors pose " << e_pose << ", point "
                    << e_point << "\nanalytic\n" << analytic_pose << "\nnumeric\n" << numeric_pose);
      // Measured: at most 2.4e-10 (pose) and 3.6e-9 (point) over the 40 cases;
      // a wrong sign, a swapped column or a missing term is of order 1e-2..1.
      CHECK(e_pose < 1e-6);
      CHECK(e_point < 1e-6);
      worst_pose = std::max(worst_pose, e_pose);
      worst_point = std::max(worst_point, e_point);
      ++checked;
    }
  }
  INFO("worst relative errors: pose " << worst_pose << ", point " << worst_point);
  CHECK(checked == 40);
}

TEST_CASE("reprojection factor: residual is sqrt(information) * (observed - projected)", "[slam][optimizer]") {
  const StereoCamera camera = test_camera();
  const Eigen::Vector3d pw(0.5, -0.25, 4.0);
  const StereoObservation proj = camera.project(pw);  // identity pose
  const StereoObservation obs{proj.u + 2.0, proj.v - 1.0, proj.right_u + 0.5};
  const StereoReprojectionFactor factor(camera, obs, 4.0);
  double x[7];
  pose_to_array(Pose::Identity(), x);
  double p[3] = {pw.x(), pw.y(), pw.z()};
  const double* params[2] = {x, p};
  double r[3];
  REQUIRE(factor.Evaluate(params, r, nullptr));
  CHECK(r[0] == Approx(4.0));
  CHECK(r[1] == Approx(-2.0));
  CHECK(r[2] == Approx(1.0));
  // The pose-only factor is the same with the point held.
  const PoseOnlyFactor pose_only(camera, obs, pw, 4.0);
  const double* pose_params[1] = {x};
  double r2[3], j2[21];
  double* jac2[1] = {j2};
  REQUIRE(pose_only.Evaluate(pose_params, r2, jac2));
  CHECK(r2[0] == r[0]);
  CHECK(r2[2] == r[2]);
  // Behind the camera: finite residuals, zero Jacobian.
  double behind[3] = {0.0, 0.0, -2.0}, jp[21], jq[9];
  double* jac[2] = {jp, jq};
  const double* params_behind[2] = {x, behind};
  REQUIRE(factor.Evaluate(params_behind, r, jac));
  CHECK(std::isfinite(r[0]));
  CHECK(std::all_of(jp, jp + 21, [](double v) { return v == 0.0; }));
}

// ---- the manifold -----------------------------------------------------------------

TEST_CASE("pose manifold: Plus with zero is the identity, Minus undoes Plus", "[slam][optimizer]") {
  const PoseManifold manifold;
  std::mt19937_64 rng(11);
  double worst = 0;
  for (int trial = 0; trial < 50; ++trial) {
    const Pose T = random_pose(rng, 3.0, 5.0);
    double x[7], y[7];
    pose_to_array(T, x);
    const double zero[6] = {0, 0, 0, 0, 0, 0};
    REQUIRE(manifold.Plus(x, zero, y));
    const Pose Ty = pose_from_array(y);
    CHECK(translation_error(Ty, T) < 1e-12);
    CHECK(rotation_error_deg(Ty, T) < 1e-9);

    double delta[6];
    for (int k = 0; k < 3; ++k) delta[k] = uniform(rng, -0.5, 0.5);
    for (int k = 3; k < 6; ++k) delta[k] = uniform(rng, -0.5, 0.5);  // |phi| < 0.87 rad
    REQUIRE(manifold.Plus(x, delta, y));
    double back[6];
    REQUIRE(manifold.Minus(y, x, back));
    for (int k = 0; k < 6; ++k) worst = std::max(worst, std::abs(back[k] - delta[k]));
    // Plus is a left increment: T' = Exp(delta) T.
    Pose expected = Pose::Identity();
    const Eigen::Matrix3d dR = exp_so3(Eigen::Vector3d(delta[3], delta[4], delta[5]));
    expected.linear() = dR * T.rotation();
    expected.translation() = dR * T.translation() + Eigen::Vector3d(delta[0], delta[1], delta[2]);
    CHECK(translation_error(pose_from_array(y), expected) < 1e-12);
    CHECK(rotation_error_deg(pose_from_array(y), expected) < 1e-9);
    // And the other way round: Plus(x, Minus(y, x)) == y.
    double y2[7];
    REQUIRE(manifold.Plus(x, back, y2));
    CHECK(translation_error(pose_from_array(y2), pose_from_array(y)) < 1e-12);
    double self[6];
    REQUIRE(manifold.Minus(x, x, self));
    const double self_norm = Eigen::Map<Eigen::Matrix<double, 6, 1>>(self).norm();
    CHECK(self_norm < 1e-12);
  }
  INFO("worst |Minus(Plus(x, d), x) - d|: " << worst);
  CHECK(worst < 1e-12);  // measured ~1e-15
  // The Jacobians Ceres multiplies with: [I6; 0] and [I6 0].
  double x[7], J[42];
  pose_to_array(Pose::Identity(), x);
  REQUIRE(manifold.PlusJacobian(x, J));
  const Eigen::Map<Eigen::Matrix<double, 7, 6, Eigen::RowMajor>> plus_j(J);
  CHECK(plus_j.topRows<6>().isIdentity());
  CHECK(plus_j.row(6).isZero());
  CHECK(manifold.AmbientSize() == 7);
  CHECK(manifold.TangentSize() == 6);
}

// ---- pose-only optimisation --------------------------------------------------------

TEST_CASE("optimise_pose: 200 stereo points, 0.5 px noise, 20 % gross outliers", "[slam][optimizer]") {
  const StereoCamera camera = test_camera();
  std::mt19937_64 rng(3);
  Pose truth = Pose::Identity();
  truth.linear() = exp_so3(Eigen::Vector3d(0.05, -0.3, 0.02));
  truth.translation() = Eigen::Vector3d(0.4, -0.1, 1.5);
  std::vector<PoseObservation> observations;
  std::vector<bool> is_outlier;
  for (int i = 0; i < 200; ++i) {
    PoseObservation o;
    o.point = point_in_view(rng, camera, truth, 1.5, 12.0);
    const StereoObservation p = camera.project(truth * o.point);
    const bool outlier = i % 5 == 0;  // 40 of 200
    if (outlier) {
      // A wrong match: tens of pixels away, the disparity unrelated.
      const double angle = uniform(rng, 0, 2 * M_PI), r = uniform(rng, 15, 60);
      o.obs = {p.u + r * std::cos(angle), p.v + r * std::sin(angle), -1};
      o.obs.right_u = o.obs.u - uniform(rng, 1, 40);
    } else {
      o.obs = {p.u + gaussian(rng, 0.5), p.v + gaussian(rng, 0.5), -1};
      o.obs.right_u = p.right_u + gaussian(rng, 0.5);
    }
    // Every 4th a monocular observation (beyond stereo range).
    if (i % 4 == 1) o.obs.right_u = -1;
    observations.push_back(o);
    is_outlier.push_back(outlier);
  }
  // Start 10 cm and 3 degrees off, as a bad motion-model prediction.
  Pose T = truth;
  T.linear() = exp_so3(Eigen::Vector3d(0.03, 0.04, -0.02)) * T.rotation();
  T.translation() += Eigen::Vector3d(0.06, -0.05, 0.06);
  const int inliers = optimise_pose(camera, T, observations, 4);
  int flagged_outliers = 0, flagged_inliers = 0;
  for (std::size_t i = 0; i < observations.size(); ++i) {
    if (!observations[i].outlier) continue;
    if (is_outlier[i]) ++flagged_outliers;
    else ++flagged_inliers;
  }
  const double t_err = centre_error(T, truth), r_err = rotation_error_deg(T, truth);
  INFO("centre error " << t_err << " m, rotation error " << r_err << " deg, " << inliers << " inliers, "
                       << flagged_outliers << " of 40 outliers flagged, " << flagged_inliers << " inliers flagged");
  // Measured: 0.37 mm, 0.0063 deg, all 40 outliers flagged, no inlier flagged
  // (1 cm / 0.1 deg would be the tracking's needs; the bounds are at 1.3x).
  CHECK(t_err < 0.0005);
  CHECK(r_err < 0.008);
  CHECK(flagged_outliers == 40);
  CHECK(flagged_inliers <= 2);  // 0.5 px noise is far inside the chi-square limits of 1 px
  CHECK(inliers == 200 - flagged_outliers - flagged_inliers);

  // Too few observations: nothing to optimise, the pose is left alone.
  std::vector<PoseObservation> two(observations.begin() + 1, observations.begin() + 3);
  Pose unchanged = truth;
  CHECK(optimise_pose(camera, unchanged, two, 4) == 0);
  CHECK(translation_error(unchanged, truth) == 0.0);
}

// ---- local bundle adjustment --------------------------------------------------------

TEST_CASE("local bundle adjustment: 5 poses, 100 points, perturbed start converges to the truth", "[slam][optimizer]") {
  const StereoCamera camera = test_camera();
  std::mt19937_64 rng(5);
  BaProblem truth;
  // The camera drives forward 0.25 m per keyframe, turning slightly.
  for (int k = 0; k < 5; ++k) {
    Pose T_wc = Pose::Identity();
    T_wc.linear() = exp_so3(Eigen::Vector3d(0.0, 0.04 * k, 0.005 * k));
    T_wc.translation() = Eigen::Vector3d(0.05 * k, 0.0, 0.25 * k);
    truth.poses.push_back(T_wc.inverse());
    truth.pose_fixed.push_back(k == 0);
  }
  // Points in front of the middle pose, seen from all five.
  while (truth.points.size() < 100) {
    const Eigen::Vector3d p = point_in_view(rng, camera, truth.poses[2], 3.0, 10.0, 60);
    bool visible = true;
    for (const Pose& T : truth.poses) {
      const Eigen::Vector3d pc = T * p;
      const StereoObservation o = camera.project(pc);
      visible = visible && pc.z() > 0.5 && camera.inside(o.u, o.v, 2) && o.right_u >= 0;
    }
    if (visible) truth.points.push_back(p);
  }
  for (int k = 0; k < 5; ++k)
    for (int i = 0; i < 100; ++i) {
      BaObservation o;
      o.pose = k;
      o.point = i;
      o.obs = camera.project(truth.poses[static_cast<std::size_t>(k)] * truth.points[static_cast<std::size_t>(i)]);
      if ((i + k) % 3 == 0) o.obs.right_u = -1;  // a third monocular
      o.information = 1.0;
      truth.observations.push_back(o);
    }

  BaProblem problem = truth;
  for (std::size_t k = 1; k < problem.poses.size(); ++k) {
    Pose& T = problem.poses[k];
    T.linear() = exp_so3(Eigen::Vector3d(gaussian(rng, 0.005), gaussian(rng, 0.005), gaussian(rng, 0.005))) * T.rotation();
    T.translation() += Eigen::Vector3d(gaussian(rng, 0.02), gaussian(rng, 0.02), gaussian(rng, 0.02));
  }
  double initial_point_error = 0;
  for (auto& p : problem.points) {
    const Eigen::Vector3d d(gaussian(rng, 0.03), gaussian(rng, 0.03), gaussian(rng, 0.03));
    p += d;
    initial_point_error = std::max(initial_point_error, d.norm());
  }
  const BaResult result = local_bundle_adjustment(camera, problem, 30);

  double worst_centre = 0, worst_rotation = 0, worst_point = 0;
  for (std::size_t k = 0; k < problem.poses.size(); ++k) {
    worst_centre = std::max(worst_centre, centre_error(problem.poses[k], truth.poses[k]));
    worst_rotation = std::max(worst_rotation, rotation_error_deg(problem.poses[k], truth.poses[k]));
  }
  for (std::size_t i = 0; i < problem.points.size(); ++i)
    worst_point = std::max(worst_point, (problem.points[i] - truth.points[i]).norm());
  INFO(result.iterations << " iterations, cost " << result.initial_cost << " -> " << result.final_cost << ", "
                         << result.outliers << " outliers; worst errors: centre " << worst_centre << " m, rotation "
                         << worst_rotation << " deg, point " << worst_point << " m (initially up to "
                         << initial_point_error << " m)");
  // The fixed pose stays exactly where it was.
  CHECK(centre_error(problem.poses[0], truth.poses[0]) == 0.0);
  // Measured with exact observations, 6 iterations: errors 2.1e-9 m, 3.0e-9
  // deg, 4.3e-8 m, cost 5618 -> 1.6e-14; the start was off by 2 cm / 0.5 deg
  // per pose and up to 10 cm per point. (The bounds leave room for a solver
  // that stops an iteration earlier; a local minimum is centimetres off.)
  CHECK(worst_centre < 1e-5);
  CHECK(worst_rotation < 1e-5);
  CHECK(worst_point < 1e-5);
  CHECK(result.final_cost < 1e-9 * result.initial_cost);
  CHECK(result.outliers == 0);
  CHECK(result.iterations > 1);
  for (const auto& o : problem.observations) CHECK_FALSE(o.outlier);

  // An observation moved 30 px is flagged, the others not.
  BaProblem with_outlier = truth;
  with_outlier.observations[17].obs.u += 30;
  const BaResult r2 = local_bundle_adjustment(camera, with_outlier, 10);
  CHECK(r2.outliers == 1);
  CHECK(with_outlier.observations[17].outlier);
}

}  // namespace
}  // namespace firebot::slam
