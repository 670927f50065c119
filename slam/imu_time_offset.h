#pragma once
// The camera-IMU time offset from the images themselves (thesis sec. 4.2.3,
// 5.2.3: the TSC recordings' IMU lagged the cameras by tens of ms).
//
// Between two tracked frames the visual rotation and the gyroscope's
// integrated rotation must agree once the IMU stamps are shifted by the
// right offset. For every candidate offset on a 1 ms grid the residuals of
// all frame intervals are summed, with the gyro bias that fits them best
// removed (a bias only adds a constant rate; the offset moves the turns and
// the vibration's wiggles). The minimum is refined by a parabola through its
// neighbours. The estimate is refused when the curve has no clear minimum
// (a robot that has not turned or vibrated yet), so a caller keeps its
// configured offset instead of a random one.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/frame.h"
#include "datasets/asl_dataset.h"

namespace firebot::slam {

struct VisualRotation {
  TimestampNs t_ns = 0;           // camera clock
  Eigen::Matrix3d R_wb;           // body (IMU) orientation from tracking
};

struct TimeOffsetEstimate {
  bool ok = false;
  double offset_s = 0;            // IMU stamp - camera stamp of one instant
  double contrast = 0;            // median cost / minimum cost over the search (1: flat)
  int intervals = 0;              // frame intervals used
  double rotation_rms_rad_s = 0;  // how much the body turned (excitation)
  std::string reason;             // why not ok
};

// `imu` in IMU stamps (sorted, finite). Offsets centre +- half_width_s are tried.
TimeOffsetEstimate estimate_time_offset(const std::vector<VisualRotation>& frames, const std::vector<ImuSample>& imu,
                                        double centre_s, double half_width_s, double step_s = 0.001);

}  // namespace firebot::slam
