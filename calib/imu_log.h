#pragma once
// A recorded IMU log read for calibration: an ASL/EuRoC folder (mav0/imu0/
// data.csv), an imu0 folder, or the data.csv itself. Hours of samples at
// hundreds of Hz are millions of lines, so the file is read whole and parsed
// with std::from_chars, not line by line through streams.
//
// Bad input is a DataError naming the file (and the line): a missing file, a
// folder with no IMU, a malformed line, a stamp that does not increase.
// Lines with a NaN or infinite value are skipped and reported in `warnings`
// (count and first line), as slam/imu_stream.h does.

#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include "core/frame.h"

namespace firebot::calib {

// Six channels in the CSV's order: gyro x y z [rad/s], accel x y z [m/s^2].
struct ImuLog {
  std::filesystem::path file;
  std::vector<TimestampNs> t_ns;
  std::array<std::vector<double>, 6> channels;
  std::vector<std::string> warnings;

  std::size_t size() const { return t_ns.size(); }
  double duration_s() const;
  // The median sample interval's rate [Hz]; 0 with fewer than 2 samples.
  double rate_hz() const;
};

// The data.csv of `path`: path itself when it is a file, else the first of
// path/mav0/imu0/data.csv, path/imu0/data.csv, path/data.csv that exists.
// DataError when none does ("no IMU in ...").
std::filesystem::path locate_imu_csv(const std::filesystem::path& path);

ImuLog read_imu_log(const std::filesystem::path& path);

// Channel names for messages and tables: gyro_x ... accel_z.
const std::array<std::string, 6>& channel_names();

}  // namespace firebot::calib
