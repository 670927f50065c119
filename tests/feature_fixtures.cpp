#include "tests/feature_fixtures.h"

#include <opencv2/imgproc.hpp>

namespace firebot::testing {

cv::Mat textured_image(cv::Size size, unsigned seed) {
  cv::RNG rng(seed);
  cv::Mat accumulated(size, CV_32FC1, cv::Scalar(0));
  for (const double sigma : {1.5, 4.0, 10.0, 24.0}) {  // noise at four scales
    cv::Mat noise(size, CV_32FC1);
    rng.fill(noise, cv::RNG::NORMAL, 0.0, 1.0);
    cv::GaussianBlur(noise, noise, cv::Size(), sigma);
    cv::normalize(noise, noise, -1.0, 1.0, cv::NORM_MINMAX);
    accumulated += noise * (sigma < 2.0 ? 12.0 : 30.0);
  }
  cv::Mat image;
  accumulated.convertTo(image, CV_8UC1, 1.0, 128.0);
  const int count = size.area() / 2000;
  for (int i = 0; i < count; ++i) {
    const cv::Point centre(rng.uniform(0, size.width), rng.uniform(0, size.height));
    const auto value = cv::Scalar(rng.uniform(20, 236));
    switch (i % 3) {
      case 0:
        cv::circle(image, centre, rng.uniform(3, 14), value, cv::FILLED, cv::LINE_AA);
        break;
      case 1: {
        const cv::RotatedRect box(centre, cv::Size2f(rng.uniform(6.f, 30.f), rng.uniform(6.f, 30.f)),
                                  rng.uniform(0.f, 180.f));
        cv::Point2f corners[4];
        box.points(corners);
        std::vector<cv::Point> polygon(corners, corners + 4);
        cv::fillConvexPoly(image, polygon, value, cv::LINE_AA);
        break;
      }
      default:
        cv::line(image, centre, centre + cv::Point(rng.uniform(-30, 30), rng.uniform(-30, 30)), value, 2,
                 cv::LINE_AA);
    }
  }
  cv::GaussianBlur(image, image, cv::Size(3, 3), 0.8);  // a lens never gives perfect steps
  return image;
}

cv::Mat textured_image16(cv::Size size, unsigned seed) {
  cv::Mat image16;
  textured_image(size, seed).convertTo(image16, CV_16UC1, (33000.0 - 20500.0) / 255.0, 20500.0);
  return image16;
}

Frame make_frame(const cv::Mat& image) {
  Frame frame;
  if (image.type() == CV_16UC1) {
    frame.raw16 = image;
    frame.source_bit_depth = 16;
    double lo = 0, hi = 0;
    cv::minMaxLoc(image, &lo, &hi);
    image.convertTo(frame.img8, CV_8UC1, 255.0 / std::max(1.0, hi - lo), -lo * 255.0 / std::max(1.0, hi - lo));
  } else {
    frame.img8 = image;
    image.convertTo(frame.raw16, CV_16UC1);
    frame.source_bit_depth = 8;
  }
  return frame;
}

cv::Matx33d rotation_scale_about_center(cv::Size size, double degrees, double scale) {
  const cv::Mat affine = cv::getRotationMatrix2D(cv::Point2f(size.width / 2.f, size.height / 2.f), degrees, scale);
  cv::Matx33d H = cv::Matx33d::eye();
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c < 3; ++c) H(r, c) = affine.at<double>(r, c);
  return H;
}

cv::Matx33d translation(double dx, double dy) { return cv::Matx33d(1, 0, dx, 0, 1, dy, 0, 0, 1); }

cv::Mat warp(const cv::Mat& image, const cv::Matx33d& H) {
  cv::Mat out;
  cv::warpPerspective(image, out, cv::Mat(H), image.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(0));
  return out;
}

cv::Mat add_gaussian_noise(const cv::Mat& image, double sigma, unsigned seed) {
  cv::RNG rng(seed);
  cv::Mat noise(image.size(), CV_32FC1), as_float, out;
  rng.fill(noise, cv::RNG::NORMAL, 0.0, sigma);
  image.convertTo(as_float, CV_32FC1);
  cv::Mat(as_float + noise).convertTo(out, image.type());
  return out;
}

cv::Point2f apply(const cv::Matx33d& H, const cv::Point2f& p) {
  const cv::Vec3d q = H * cv::Vec3d(p.x, p.y, 1.0);
  return {static_cast<float>(q[0] / q[2]), static_cast<float>(q[1] / q[2])};
}

namespace {
bool inside(const cv::Point2f& p, cv::Size size, int border) {
  return p.x >= border && p.y >= border && p.x < size.width - border && p.y < size.height - border;
}
}  // namespace

double repeatability(const std::vector<cv::KeyPoint>& a, const std::vector<cv::KeyPoint>& b, const cv::Matx33d& H,
                     cv::Size size_b, double tolerance_px, int border) {
  std::size_t visible = 0, repeated = 0;
  for (const auto& kp : a) {
    const cv::Point2f p = apply(H, kp.pt);
    if (!inside(p, size_b, border)) continue;
    ++visible;
    for (const auto& other : b)
      if (cv::norm(other.pt - p) <= tolerance_px) {
        ++repeated;
        break;
      }
  }
  return visible == 0 ? 0.0 : static_cast<double>(repeated) / static_cast<double>(visible);
}

double matching_score(const std::vector<cv::KeyPoint>& a, const std::vector<cv::KeyPoint>& b,
                      const std::vector<cv::DMatch>& matches, const cv::Matx33d& H, cv::Size size_b,
                      double tolerance_px) {
  std::size_t visible = 0;
  for (const auto& kp : a) visible += inside(apply(H, kp.pt), size_b, 0) ? 1 : 0;
  std::size_t correct = 0;
  for (const auto& m : matches) {
    const cv::Point2f p = apply(H, a[static_cast<std::size_t>(m.queryIdx)].pt);
    if (cv::norm(b[static_cast<std::size_t>(m.trainIdx)].pt - p) <= tolerance_px) ++correct;
  }
  return visible == 0 ? 0.0 : static_cast<double>(correct) / static_cast<double>(visible);
}

}  // namespace firebot::testing
