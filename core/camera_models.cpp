// The camera-model table and the one place that dispatches on it.
// See camera_models.h for the models, their names and formulas.

#include "core/camera_models.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>
#include <opencv2/calib3d.hpp>

#include "core/error.h"

namespace firebot {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

[[noreturn]] void invalid_model(const std::string& what, const std::string& problem) {
  throw CalibrationError(what + ": " + problem);
}

// Lower case, '_' -> '-', surrounding blanks dropped.
std::string name_key(std::string_view name) {
  const std::size_t begin = name.find_first_not_of(" \t");
  const std::size_t end = name.find_last_not_of(" \t");
  std::string key;
  if (begin == std::string_view::npos) return key;
  for (const char c : name.substr(begin, end - begin + 1)) {
    key += c == '_' ? '-' : static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  }
  return key;
}

std::string counts_text(const std::vector<std::size_t>& counts) {
  std::string text;
  for (std::size_t i = 0; i < counts.size(); ++i) {
    if (i) text += i + 1 == counts.size() ? " or " : ", ";
    text += std::to_string(counts[i]);
  }
  return text;
}

bool takes(const DistortionModelInfo& model, std::size_t count) {
  return std::find(model.counts.begin(), model.counts.end(), count) != model.counts.end();
}

cv::Mat coefficient_row(const CameraModel& camera) {
  return cv::Mat(camera.distortion, true).reshape(1, 1);
}

// ---------------------------------------------------------------------------
// Equidistant (OpenCV fisheye, Kannala-Brandt k1..k4)
// ---------------------------------------------------------------------------

// theta_d(theta) = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8).
double equidistant_theta_d(const std::vector<double>& k, double theta) {
  const double t2 = theta * theta;
  return theta * (1.0 + t2 * (k[0] + t2 * (k[1] + t2 * (k[2] + t2 * k[3]))));
}

cv::Point2d equidistant_project(const CameraModel& camera, const cv::Point3d& p) {
  const double r = std::hypot(p.x, p.y);
  const cv::Matx33d& K = camera.K;
  if (!(r > 0.0)) {
    if (p.z > 0.0) return {K(0, 2), K(1, 2)};  // on the optical axis
    return {kNaN, kNaN};
  }
  const double theta = std::atan2(r, p.z);
  const double scale = equidistant_theta_d(camera.distortion, theta) / r;
  return {K(0, 0) * scale * p.x + K(0, 2), K(1, 1) * scale * p.y + K(1, 2)};
}

// Newton's method on theta_d(theta) = theta_d from theta = theta_d.
cv::Point2d equidistant_undistort(const CameraModel& camera, const cv::Point2d& pixel) {
  const cv::Matx33d& K = camera.K;
  const std::vector<double>& k = camera.distortion;
  const double xd = (pixel.x - K(0, 2)) / K(0, 0), yd = (pixel.y - K(1, 2)) / K(1, 1);
  const double theta_d = std::hypot(xd, yd);
  if (!std::isfinite(theta_d)) return {kNaN, kNaN};
  if (theta_d == 0.0) return {0.0, 0.0};
  double theta = theta_d;
  bool converged = false;
  for (int it = 0; it < 100 && !converged; ++it) {
    const double t2 = theta * theta;
    const double slope = 1.0 + t2 * (3 * k[0] + t2 * (5 * k[1] + t2 * (7 * k[2] + t2 * 9 * k[3])));
    if (!(std::abs(slope) > 1e-12)) break;
    const double step = (equidistant_theta_d(k, theta) - theta_d) / slope;
    theta -= step;
    converged = std::abs(step) < 1e-14 * std::max(1.0, theta);
  }
  if (!converged || !(theta >= 0.0) || theta >= M_PI / 2.0 ||
      std::abs(equidistant_theta_d(k, theta) - theta_d) > 1e-10) {
    return {kNaN, kNaN};
  }
  const double scale = std::tan(theta) / theta_d;
  return {scale * xd, scale * yd};
}

}  // namespace

// ---------------------------------------------------------------------------
// The table
// ---------------------------------------------------------------------------

const std::vector<DistortionModelInfo>& distortion_models() {
  static const std::vector<DistortionModelInfo> models = {
      {"radial-tangential", {"radtan", "pinhole-radtan", "plumb_bob"}, {4, 5}, "k1 k2 p1 p2 [k3]",
       DistortionFamily::opencv},
      {"rational", {"rational_polynomial"}, {8}, "k1 k2 p1 p2 k3 k4 k5 k6", DistortionFamily::opencv},
      {"thin-prism", {"thin_prism"}, {12}, "k1 k2 p1 p2 k3 k4 k5 k6 s1 s2 s3 s4",
       DistortionFamily::opencv},
      {"tilted", {"tilted_thin_prism"}, {14}, "k1 k2 p1 p2 k3 k4 k5 k6 s1 s2 s3 s4 tau_x tau_y",
       DistortionFamily::opencv},
      {"equidistant", {"pinhole-equi", "equi", "fisheye", "kannala-brandt", "kb4"}, {4}, "k1 k2 k3 k4",
       DistortionFamily::fisheye},
  };
  return models;
}

const DistortionModelInfo* find_distortion_model(std::string_view name) {
  const std::string key = name_key(name);
  for (const DistortionModelInfo& model : distortion_models()) {
    if (name_key(model.name) == key) return &model;
    for (const std::string_view alias : model.aliases) {
      if (name_key(alias) == key) return &model;
    }
  }
  return nullptr;
}

std::string describe_distortion_models() {
  std::string text;
  for (const DistortionModelInfo& model : distortion_models()) {
    if (!text.empty()) text += ", ";
    text += std::string(model.name) + " (";
    for (const std::string_view alias : model.aliases) text += std::string(alias) + ", ";
    text.resize(text.size() - 2);  // every model has an alias
    text += "; " + counts_text(model.counts) + " coefficients: " + std::string(model.coefficients) + ")";
  }
  return text;
}

std::string canonical_distortion_model(std::string_view name, const std::string& what) {
  const DistortionModelInfo* model = find_distortion_model(name);
  if (model == nullptr) {
    invalid_model(what, "distortion_model '" + std::string(name) + "' is unknown; known models: " +
                      describe_distortion_models());
  }
  return std::string(model->name);
}

const DistortionModelInfo* opencv_model_for_count(std::size_t count) {
  for (const DistortionModelInfo& model : distortion_models()) {
    if (model.family == DistortionFamily::opencv && takes(model, count)) return &model;
  }
  return nullptr;
}

void validate_distortion(std::string_view model_name, const std::vector<double>& coefficients,
                         const std::string& what) {
  const DistortionModelInfo* model = find_distortion_model(model_name);
  if (model == nullptr) canonical_distortion_model(model_name, what);  // throws, listing the names
  const std::size_t n = coefficients.size();
  if (!takes(*model, n)) {
    std::string others;
    for (const DistortionModelInfo& other : distortion_models()) {
      if (takes(other, n)) others += (others.empty() ? "" : ", ") + std::string(other.name);
    }
    invalid_model(what, "distortion has " + std::to_string(n) + " coefficients, but distortion model '" +
                      std::string(model->name) + "' takes " + counts_text(model->counts) + " (" +
                      std::string(model->coefficients) + ")" +
                      (others.empty() ? "" : "; " + std::to_string(n) + " coefficients fit: " + others));
  }
  for (const double d : coefficients) {
    if (!std::isfinite(d)) invalid_model(what, "distortion has non-finite values");
  }
}

const DistortionModelInfo& model_of(const CameraModel& camera) {
  validate(camera, "camera model");
  return *find_distortion_model(camera.distortion_model);
}

// ---------------------------------------------------------------------------
// Operations
// ---------------------------------------------------------------------------

std::vector<cv::Point2d> project_points(const CameraModel& camera,
                                        const std::vector<cv::Point3d>& points) {
  const DistortionModelInfo& model = model_of(camera);
  std::vector<cv::Point2d> pixels;
  if (points.empty()) return pixels;
  switch (model.family) {
    case DistortionFamily::opencv:
      cv::projectPoints(points, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), cv::Mat(camera.K),
                        coefficient_row(camera), pixels);
      for (std::size_t i = 0; i < points.size(); ++i) {
        if (!(points[i].z > 0.0)) pixels[i] = cv::Point2d(kNaN, kNaN);
      }
      break;
    case DistortionFamily::fisheye:
      pixels.reserve(points.size());
      for (const cv::Point3d& p : points) pixels.push_back(equidistant_project(camera, p));
      break;
  }
  return pixels;
}

std::vector<cv::Point2d> undistort_points(const CameraModel& camera,
                                          const std::vector<cv::Point2d>& pixels) {
  const DistortionModelInfo& model = model_of(camera);
  std::vector<cv::Point2d> normalised;
  if (pixels.empty()) return normalised;
  switch (model.family) {
    case DistortionFamily::opencv: {
      // OpenCV's default 5 iterations are not enough near the corners.
      const cv::TermCriteria criteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 200, 1e-12);
      cv::undistortPoints(pixels, normalised, cv::Mat(camera.K), coefficient_row(camera), cv::noArray(),
                          cv::noArray(), criteria);
      break;
    }
    case DistortionFamily::fisheye:
      normalised.reserve(pixels.size());
      for (const cv::Point2d& p : pixels) normalised.push_back(equidistant_undistort(camera, p));
      break;
  }
  return normalised;
}

std::vector<cv::Point2d> undistort_points(const CameraModel& camera,
                                          const std::vector<cv::Point2d>& pixels,
                                          const cv::Matx33d& R, const cv::Matx34d& P) {
  const cv::Matx33d KR = P.get_minor<3, 3>(0, 0) * R;
  std::vector<cv::Point2d> out = undistort_points(camera, pixels);
  for (cv::Point2d& p : out) {
    const cv::Vec3d q = KR * cv::Vec3d(p.x, p.y, 1.0);
    p = cv::Point2d(q[0] / q[2], q[1] / q[2]);
  }
  return out;
}

void stereo_rectify(const StereoCalibration& stereo, double alpha, cv::Matx33d& R1, cv::Matx33d& R2,
                    cv::Matx34d& P1, cv::Matx34d& P2, cv::Matx44d& Q) {
  const DistortionModelInfo& left = model_of(stereo.left);
  const DistortionModelInfo& right = model_of(stereo.right);
  if (left.family != right.family) {
    invalid_model("stereo calibration",
            "the left camera's distortion model '" + std::string(left.name) + "' and the right camera's '" +
                std::string(right.name) +
                "' cannot be rectified together: OpenCV rectifies two cameras of the OpenCV models "
                "(radial-tangential, rational, thin-prism, tilted) or two equidistant ones");
  }
  // Both rectifications turn the baseline into the x axis of the camera
  // orientation half-way between the two (cv::fisheye::stereoRectify even
  // when the cameras are stacked, rotating the images by 90 degrees).
  cv::Vec3d rvec;
  cv::Rodrigues(stereo.R, rvec);
  cv::Matx33d half;
  cv::Rodrigues(-0.5 * rvec, half);
  const cv::Vec3d t = half * stereo.T;
  if (std::abs(t[1]) > std::abs(t[0])) {
    invalid_model("stereo calibration", "the cameras are displaced vertically; only side-by-side "
                                  "stereo is supported");
  }
  const cv::Size size = stereo.left.resolution;
  const cv::Mat K1(stereo.left.K), K2(stereo.right.K);
  const cv::Mat D1 = coefficient_row(stereo.left), D2 = coefficient_row(stereo.right);
  cv::Mat r1, r2, p1, p2, q;
  switch (left.family) {
    case DistortionFamily::opencv:
      cv::stereoRectify(K1, D1, K2, D2, size, cv::Mat(stereo.R), cv::Mat(stereo.T), r1, r2, p1, p2, q,
                        cv::CALIB_ZERO_DISPARITY, alpha, size);
      break;
    case DistortionFamily::fisheye:
      cv::fisheye::stereoRectify(K1, D1, K2, D2, size, cv::Mat(stereo.R), cv::Mat(stereo.T), r1, r2, p1,
                                 p2, q, cv::CALIB_ZERO_DISPARITY, size, alpha < 0.0 ? 0.0 : alpha, 1.0);
      break;
  }
  r1.convertTo(r1, CV_64F);
  r2.convertTo(r2, CV_64F);
  p1.convertTo(p1, CV_64F);
  p2.convertTo(p2, CV_64F);
  q.convertTo(q, CV_64F);
  R1 = r1;
  R2 = r2;
  P1 = p1;
  P2 = p2;
  Q = q;
}

void init_undistort_rectify_map(const CameraModel& camera, const cv::Matx33d& R,
                                const cv::Matx34d& P, const cv::Size& size, int map1_type,
                                cv::Mat& map1, cv::Mat& map2) {
  const DistortionModelInfo& model = model_of(camera);
  switch (model.family) {
    case DistortionFamily::opencv:
      cv::initUndistortRectifyMap(cv::Mat(camera.K), coefficient_row(camera), cv::Mat(R), cv::Mat(P), size,
                                  map1_type, map1, map2);
      break;
    case DistortionFamily::fisheye:
      cv::fisheye::initUndistortRectifyMap(cv::Mat(camera.K), coefficient_row(camera), cv::Mat(R),
                                           cv::Mat(P), size, map1_type, map1, map2);
      break;
  }
}

}  // namespace firebot
