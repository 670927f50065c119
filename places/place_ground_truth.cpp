#include "places/place_ground_truth.h"

#include <algorithm>
#include <cmath>

namespace firebot::places {
namespace {

cv::Matx33d rotation_of(cv::Vec4d q) {
  const double n = cv::norm(q);
  if (n > 0) q /= n;
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  return {1 - 2 * (y * y + z * z), 2 * (x * y - w * z),     2 * (x * z + w * y),
          2 * (x * y + w * z),     1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
          2 * (x * z - w * y),     2 * (y * z + w * x),     1 - 2 * (x * x + y * y)};
}

// Normalised linear interpolation: for poses 5 ms apart (200 Hz ground
// truth) or one frame apart it equals slerp to far below a degree.
cv::Vec4d nlerp(const cv::Vec4d& a, cv::Vec4d b, double s) {
  if (a.dot(b) < 0) b = -b;  // the shorter way round
  const cv::Vec4d q = a * (1 - s) + b * s;
  const double n = cv::norm(q);
  return n > 0 ? q / n : a;
}

}  // namespace

CameraTrack::CameraTrack(std::vector<PoseStamped> body, const cv::Matx44d& T_BS) : body_(std::move(body)) {
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) R_bs_(r, c) = T_BS(r, c);
    t_bs_[r] = T_BS(r, 3);
  }
}

CameraTrack CameraTrack::of(const AslDataset& dataset) {
  return CameraTrack(dataset.camera_groundtruth(), cv::Matx44d::eye());
}

std::optional<CameraPlace> CameraTrack::at(TimestampNs t, TimestampNs max_gap_ns) const {
  if (body_.empty() || t < body_.front().t_ns || t > body_.back().t_ns) return std::nullopt;
  const auto after = std::lower_bound(body_.begin(), body_.end(), t,
                                      [](const PoseStamped& p, TimestampNs time) { return p.t_ns < time; });
  const PoseStamped& b = *after;
  // A pose at the very time needs no neighbour (ground truth written at the
  // image stamps, however sparse).
  const PoseStamped& a = after == body_.begin() || b.t_ns == t ? b : *(after - 1);
  if (b.t_ns - a.t_ns > max_gap_ns) return std::nullopt;
  const double s = b.t_ns > a.t_ns ? static_cast<double>(t - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns) : 0.0;
  const cv::Vec3d p_wb = a.position * (1 - s) + b.position * s;
  const cv::Matx33d R_wb = rotation_of(nlerp(a.quaternion_wxyz, b.quaternion_wxyz, s));
  CameraPlace place;
  place.centre = R_wb * t_bs_ + p_wb;
  const cv::Vec3d axis = R_wb * (R_bs_ * cv::Vec3d(0, 0, 1));
  place.axis = axis / cv::norm(axis);
  return place;
}

double distance_m(const CameraPlace& a, const CameraPlace& b) { return cv::norm(a.centre - b.centre); }

double heading_deg(const CameraPlace& a, const CameraPlace& b) {
  const double c = std::clamp(a.axis.dot(b.axis), -1.0, 1.0);
  return std::acos(c) * 180.0 / M_PI;
}

bool same_place(const CameraPlace& a, const CameraPlace& b, const SamePlaceLimits& limits) {
  return distance_m(a, b) <= limits.distance_m && heading_deg(a, b) <= limits.heading_deg;
}

}  // namespace firebot::places
