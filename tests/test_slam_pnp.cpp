// PnP RANSAC (slam/pnp_ransac.h): the pose and inlier set from synthetic
// 2D-3D correspondences with many outliers, the same result for the same
// seed, and refusal (no crash) of too few or inconsistent inputs.

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <random>
#include <set>
#include <vector>

#include "tests/slam_fixtures.h"

#include "slam/pnp_ransac.h"

namespace firebot::slam {
namespace {

using testing::test_camera;
using testing::gaussian;
using testing::uniform;

struct Correspondences {
  Pose truth = Pose::Identity();
  std::vector<Eigen::Vector2d> pixels;
  std::vector<Eigen::Vector3d> points;
  std::vector<bool> outlier;
};

// n correspondences seen by `truth`, a share of them outliers (a pixel
// anywhere in the image, far from where the point projects).
Correspondences make_correspondences(int n, double outlier_share, double noise_px, std::uint64_t seed) {
  const StereoCamera camera = test_camera();
  std::mt19937_64 rng(seed);
  Correspondences c;
  c.truth.linear() = exp_so3(Eigen::Vector3d(-0.1, 0.6, 0.05));
  c.truth.translation() = Eigen::Vector3d(1.2, 0.1, -0.8);
  const Pose T_wc = c.truth.inverse();
  const int outliers = static_cast<int>(std::lround(n * outlier_share));
  for (int i = 0; i < n; ++i) {
    const double u = uniform(rng, 10, 630), v = uniform(rng, 10, 502);
    const Eigen::Vector3d pc = camera.unproject(u, v, uniform(rng, 1.5, 15.0));
    c.points.push_back(T_wc * pc);
    const bool is_outlier = i < outliers;
    Eigen::Vector2d pixel(u + gaussian(rng, noise_px), v + gaussian(rng, noise_px));
    if (is_outlier) {
      do {
        pixel = Eigen::Vector2d(uniform(rng, 0, 640), uniform(rng, 0, 512));
      } while ((pixel - Eigen::Vector2d(u, v)).norm() < 20);
    }
    c.pixels.push_back(pixel);
    c.outlier.push_back(is_outlier);
  }
  // Outliers spread among the inliers, not in one block.
  std::vector<int> order(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) order[static_cast<std::size_t>(i)] = i;
  for (int i = n - 1; i > 0; --i) std::swap(order[static_cast<std::size_t>(i)], order[rng() % static_cast<std::size_t>(i + 1)]);
  Correspondences shuffled = c;
  for (int i = 0; i < n; ++i) {
    const auto j = static_cast<std::size_t>(order[static_cast<std::size_t>(i)]);
    shuffled.pixels[static_cast<std::size_t>(i)] = c.pixels[j];
    shuffled.points[static_cast<std::size_t>(i)] = c.points[j];
    shuffled.outlier[static_cast<std::size_t>(i)] = c.outlier[j];
  }
  return shuffled;
}

TEST_CASE("pnp_ransac: 200 correspondences, 40 % outliers, 0.5 px noise", "[slam][pnp]") {
  const StereoCamera camera = test_camera();
  const Correspondences c = make_correspondences(200, 0.4, 0.5, 21);
  PnpOptions options;
  options.seed = 9;
  const PnpResult r = pnp_ransac(camera, c.pixels, c.points, options);
  REQUIRE(r.ok);
  const double centre_error = (r.T_cw.inverse().translation() - c.truth.inverse().translation()).norm();
  const double rotation_error = log_so3(r.T_cw.rotation() * c.truth.rotation().transpose()).norm() * 180.0 / M_PI;
  int true_inliers = 0, found_true = 0, found_outliers = 0;
  for (bool o : c.outlier) true_inliers += o ? 0 : 1;
  for (int i : r.inliers) (c.outlier[static_cast<std::size_t>(i)] ? found_outliers : found_true)++;
  const std::set<int> unique(r.inliers.begin(), r.inliers.end());
  INFO("centre error " << centre_error << " m, rotation error " << rotation_error << " deg, " << r.iterations
                       << " iterations; inliers: " << found_true << " of " << true_inliers << " true, "
                       << found_outliers << " outliers");
  // Measured: 1.24 mm, 0.0120 deg, 120 of 120 true inliers, no outlier, 52
  // iterations; seed 12345 below: 1.61 mm, 0.0129 deg on the same inlier set
  // (the refinement stops short of the common optimum). Bounds at 1.25x the
  // worse seed; relocalisation needs about 1 cm / 0.1 deg.
  CHECK(centre_error < 0.002);
  CHECK(rotation_error < 0.016);
  CHECK(found_true >= 0.95 * true_inliers);
  CHECK(found_outliers < 0.02 * static_cast<double>(r.inliers.size()));
  CHECK(unique.size() == r.inliers.size());
  CHECK(std::is_sorted(r.inliers.begin(), r.inliers.end()));
  // The adaptive stop: at 60 % inliers far fewer than the 200 allowed.
  CHECK(r.iterations >= 1);
  CHECK(r.iterations < options.iterations);

  SECTION("the same seed gives the same result") {
    const PnpResult again = pnp_ransac(camera, c.pixels, c.points, options);
    CHECK(again.ok);
    CHECK(again.iterations == r.iterations);
    CHECK(again.inliers == r.inliers);
    CHECK(again.T_cw.matrix() == r.T_cw.matrix());  // bit for bit
  }
  SECTION("another seed finds the same pose") {
    PnpOptions other = options;
    other.seed = 12345;
    const PnpResult r2 = pnp_ransac(camera, c.pixels, c.points, other);
    REQUIRE(r2.ok);
    INFO("seed 12345: centre error " << (r2.T_cw.inverse().translation() - c.truth.inverse().translation()).norm()
                                     << " m, rotation error "
                                     << log_so3(r2.T_cw.rotation() * c.truth.rotation().transpose()).norm() * 180.0 / M_PI
                                     << " deg, " << r2.inliers.size() << " inliers (same set: "
                                     << (r2.inliers == r.inliers) << "), " << r2.iterations << " iterations");
    CHECK((r2.T_cw.inverse().translation() - c.truth.inverse().translation()).norm() < 0.002);
    CHECK(log_so3(r2.T_cw.rotation() * c.truth.rotation().transpose()).norm() * 180.0 / M_PI < 0.016);
    CHECK(r2.inliers.size() >= 0.95 * true_inliers);
  }
}

TEST_CASE("pnp_ransac: too few, mismatched or hopeless inputs give ok = false", "[slam][pnp]") {
  const StereoCamera camera = test_camera();
  const Correspondences c = make_correspondences(60, 0.0, 0.0, 4);
  const PnpOptions options;
  for (std::size_t n : {0, 1, 3}) {
    const std::vector<Eigen::Vector2d> px(c.pixels.begin(), c.pixels.begin() + static_cast<long>(n));
    const std::vector<Eigen::Vector3d> pts(c.points.begin(), c.points.begin() + static_cast<long>(n));
    const PnpResult r = pnp_ransac(camera, px, pts, options);
    CHECK_FALSE(r.ok);
    CHECK(r.inliers.empty());
  }
  {
    // More pixels than points.
    std::vector<Eigen::Vector3d> pts(c.points.begin(), c.points.end() - 1);
    CHECK_FALSE(pnp_ransac(camera, c.pixels, pts, options).ok);
  }
  {
    // Exact correspondences, but fewer than min_inliers (15).
    const std::vector<Eigen::Vector2d> px(c.pixels.begin(), c.pixels.begin() + 10);
    const std::vector<Eigen::Vector3d> pts(c.points.begin(), c.points.begin() + 10);
    CHECK_FALSE(pnp_ransac(camera, px, pts, options).ok);
  }
  {
    // All outliers.
    const Correspondences bad = make_correspondences(100, 1.0, 0.0, 5);
    const PnpResult r = pnp_ransac(camera, bad.pixels, bad.points, options);
    CHECK_FALSE(r.ok);
  }
  {
    // Degenerate: every point the same.
    const std::vector<Eigen::Vector3d> pts(30, Eigen::Vector3d(0.1, 0.2, 3.0));
    const std::vector<Eigen::Vector2d> px(30, Eigen::Vector2d(330, 270));
    CHECK_NOTHROW(pnp_ransac(camera, px, pts, options));
  }
  // Exact, enough: found.
  const PnpResult r = pnp_ransac(camera, c.pixels, c.points, options);
  REQUIRE(r.ok);
  CHECK(r.inliers.size() == 60);
  CHECK((r.T_cw.inverse().translation() - c.truth.inverse().translation()).norm() < 1e-6);
}

}  // namespace
}  // namespace firebot::slam
