#pragma once
// Stamped trajectories on disk: what the SLAM writes (TUM) and what it is
// evaluated against (TUM, or the ASL/EuRoC ground-truth CSV).
//
//   TUM:  t tx ty tz qx qy qz qw      space separated, t in seconds (or ns)
//   ASL:  t_ns,px,py,pz,qw,qx,qy,qz[,...]   comma separated, further columns ignored
//
// A pose is the camera (body) in the world: p_world = R * p_cam + position.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <filesystem>
#include <vector>

#include "core/frame.h"

namespace firebot::slam {

struct StampedPose {
  TimestampNs t_ns = 0;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();  // camera -> world, unit
};

// Writes TUM with a "# timestamp[s] tx ty tz qx qy qz qw" header line; t in
// seconds with 9 decimals (exact in ns), the rest with 17 significant digits
// (exact doubles). DataError if the file cannot be written.
void write_tum(const std::filesystem::path& file, const std::vector<StampedPose>& poses);
// The text write_tum() writes.
std::string tum_text(const std::vector<StampedPose>& poses);

// Reads a TUM or ASL trajectory, told apart by the first data line (a comma:
// ASL). A TUM time column whose first value exceeds 1e12 is taken as
// nanoseconds (1e12 s is 30000 years; 1e12 ns is 17 minutes after the epoch),
// otherwise as seconds; seconds are parsed digit by digit, so 9 decimals keep
// every nanosecond even for Unix times. '#' lines and blank lines are skipped.
// DataError naming the file and the 1-based line for a malformed line, a
// non-finite number, a quaternion of norm ~0 or a timestamp that does not
// increase; DataError naming the file when it is missing or has no pose.
// Quaternions are normalised.
std::vector<StampedPose> read_trajectory(const std::filesystem::path& file);

}  // namespace firebot::slam
