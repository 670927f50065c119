#pragma once
// Where the left camera was when an image was taken, from a dataset's
// ground truth, to judge loop candidates: two images show the same place
// when the camera centres are close and the optical axes point the same way.
//
// A track is built from body poses T_WB and the camera's T_BS: the camera is
// T_WC = T_WB * T_BS. A dataset's track is its camera ground truth (which
// the reader already derives through cam0's T_BS where only the body's is
// stored), with T_BS = identity.

#include <optional>
#include <vector>

#include "core/frame.h"
#include "datasets/asl_dataset.h"

namespace firebot::places {

struct CameraPlace {
  cv::Vec3d centre;  // world frame [m]
  cv::Vec3d axis;    // optical axis (camera +z) in the world, unit length
};

class CameraTrack {
 public:
  CameraTrack() = default;
  // `body` sorted by time (the dataset readers guarantee it).
  CameraTrack(std::vector<PoseStamped> body, const cv::Matx44d& T_BS);
  // The dataset's camera ground truth; empty without ground truth.
  static CameraTrack of(const AslDataset& dataset);

  bool empty() const { return body_.empty(); }
  // The camera at time t: the pose at t, or interpolated between the two
  // poses around it (linear centre, normalised-linear rotation); none
  // outside the ground truth's span or inside a gap of more than
  // `max_gap_ns` between poses.
  std::optional<CameraPlace> at(TimestampNs t, TimestampNs max_gap_ns = 500'000'000) const;

 private:
  std::vector<PoseStamped> body_;
  cv::Matx33d R_bs_ = cv::Matx33d::eye();
  cv::Vec3d t_bs_;
};

double distance_m(const CameraPlace& a, const CameraPlace& b);
// Angle between the optical axes [deg], in [0, 180].
double heading_deg(const CameraPlace& a, const CameraPlace& b);

struct SamePlaceLimits {
  double distance_m = 1.0;
  double heading_deg = 30.0;
};
bool same_place(const CameraPlace& a, const CameraPlace& b, const SamePlaceLimits& limits);

}  // namespace firebot::places
