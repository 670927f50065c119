#include "slam/pnp_ransac.h"

#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <random>

namespace firebot::slam {
namespace {

cv::Matx33d intrinsics(const StereoCamera& c) { return {c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1}; }

Pose pose_from_cv(const cv::Mat& rvec, const cv::Mat& tvec) {
  cv::Matx33d R;
  cv::Rodrigues(rvec, R);
  Pose T = Pose::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) T.linear()(r, c) = R(r, c);
    T.translation()[r] = tvec.at<double>(r);
  }
  return T;
}

std::vector<int> inliers_of(const StereoCamera& camera, const Pose& T, const std::vector<Eigen::Vector2d>& pixels,
                            const std::vector<Eigen::Vector3d>& points, double threshold) {
  std::vector<int> out;
  const double t2 = threshold * threshold;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d pc = T * points[i];
    if (pc.z() <= 1e-6) continue;
    const StereoObservation p = camera.project(pc);
    const double du = p.u - pixels[i].x(), dv = p.v - pixels[i].y();
    if (du * du + dv * dv <= t2) out.push_back(static_cast<int>(i));
  }
  return out;
}

// Distinct random indices: a partial Fisher-Yates shuffle with our generator
// (std::shuffle's and std::uniform_int_distribution's output is
// implementation-defined, so the same seed could differ across libraries).
void sample(std::mt19937_64& rng, std::vector<int>& pool, int k) {
  for (int i = 0; i < k; ++i) {
    const std::size_t remaining = pool.size() - static_cast<std::size_t>(i);
    const std::size_t j = static_cast<std::size_t>(i) + static_cast<std::size_t>(rng() % remaining);
    std::swap(pool[static_cast<std::size_t>(i)], pool[j]);
  }
}

bool refine(const StereoCamera& camera, const std::vector<Eigen::Vector2d>& pixels,
            const std::vector<Eigen::Vector3d>& points, const std::vector<int>& use, Pose& T) {
  std::vector<cv::Point3d> obj;
  std::vector<cv::Point2d> img;
  for (int i : use) {
    obj.emplace_back(points[static_cast<std::size_t>(i)].x(), points[static_cast<std::size_t>(i)].y(),
                     points[static_cast<std::size_t>(i)].z());
    img.emplace_back(pixels[static_cast<std::size_t>(i)].x(), pixels[static_cast<std::size_t>(i)].y());
  }
  cv::Matx33d R;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R(r, c) = T.rotation()(r, c);
  cv::Mat rvec, tvec(3, 1, CV_64F);
  cv::Rodrigues(R, rvec);
  for (int r = 0; r < 3; ++r) tvec.at<double>(r) = T.translation()[r];
  if (!cv::solvePnP(obj, img, intrinsics(camera), cv::noArray(), rvec, tvec, true, cv::SOLVEPNP_ITERATIVE)) return false;
  T = pose_from_cv(rvec, tvec);
  return true;
}

}  // namespace

PnpResult pnp_ransac(const StereoCamera& camera, const std::vector<Eigen::Vector2d>& pixels,
                     const std::vector<Eigen::Vector3d>& points, const PnpOptions& options) {
  PnpResult best;
  const int n = static_cast<int>(points.size());
  if (n < 4 || pixels.size() != points.size()) return best;
  std::mt19937_64 rng(options.seed);
  std::vector<int> pool(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) pool[static_cast<std::size_t>(i)] = i;
  int needed = options.iterations;
  const cv::Matx33d K = intrinsics(camera);
  for (int it = 0; it < std::min(needed, options.iterations); ++it) {
    best.iterations = it + 1;
    sample(rng, pool, 4);
    std::vector<cv::Point3d> obj;
    std::vector<cv::Point2d> img;
    for (int k = 0; k < 4; ++k) {
      const auto& p = points[static_cast<std::size_t>(pool[static_cast<std::size_t>(k)])];
      const auto& q = pixels[static_cast<std::size_t>(pool[static_cast<std::size_t>(k)])];
      obj.emplace_back(p.x(), p.y(), p.z());
      img.emplace_back(q.x(), q.y());
    }
    cv::Mat rvec, tvec;
    bool solved = false;
    try {
      solved = cv::solvePnP(obj, img, K, cv::noArray(), rvec, tvec, false, cv::SOLVEPNP_AP3P);
    } catch (const cv::Exception&) {
      solved = false;  // a degenerate sample (collinear points)
    }
    if (!solved || rvec.empty()) continue;
    const Pose T = pose_from_cv(rvec, tvec);
    std::vector<int> inl = inliers_of(camera, T, pixels, points, options.reprojection_px);
    if (inl.size() > best.inliers.size()) {
      best.inliers = std::move(inl);
      best.T_cw = T;
      const double w = static_cast<double>(best.inliers.size()) / n;
      const double denom = std::log(1.0 - std::pow(w, 4));
      if (denom < 0) needed = static_cast<int>(std::ceil(std::log(1.0 - options.confidence) / denom));
    }
  }
  if (static_cast<int>(best.inliers.size()) < options.min_inliers) return best;
  Pose T = best.T_cw;
  if (refine(camera, pixels, points, best.inliers, T)) {
    std::vector<int> inl = inliers_of(camera, T, pixels, points, options.reprojection_px);
    if (inl.size() >= best.inliers.size()) {
      best.T_cw = T;
      best.inliers = std::move(inl);
    }
  }
  best.ok = static_cast<int>(best.inliers.size()) >= options.min_inliers;
  return best;
}

}  // namespace firebot::slam
