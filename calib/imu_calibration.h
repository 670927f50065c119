#pragma once
// `firebot calib imu` as a library call: the noise of a static log (Allan
// deviation per axis, calib/allan.h), the defect check, the conservative
// EuRoC noise model, and optionally the six-position bias, scale and
// misalignment (calib/six_position.h). The command only parses, prints and
// writes (calib/imu_calibration_document.h, reports/allan_plot.h).

#include <array>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "calib/allan.h"
#include "calib/six_position.h"
#include "core/calibration.h"
#include "core/params.h"

namespace firebot::calib {

struct ImuCalibrationOptions {
  std::filesystem::path static_log;        // ASL folder or data.csv
  std::filesystem::path six_position_dir;  // empty: none
  std::filesystem::path datasheet;         // EuRoC / Kalibr imu yaml; empty: none
  double defect_factor = 3.0;
  double gravity_mps2 = 9.81;
  double latitude_deg = 52.2;
  double earth_rate_radps = 7.2921150e-5;
  double min_duration_s = 100.0;  // shorter static logs are refused
  AllanOptions allan;
  FitOptions fit;
};

struct SixPositionResult {
  std::filesystem::path folder;
  std::array<double, 6> duration_s{};
  SensorPositions gyro, accel;
  ThesisSixPosition thesis_gyro, thesis_accel;
  LeastSquaresSixPosition least_squares_accel, least_squares_gyro;
  bool gyro_scale_determinable = false;
  std::vector<std::string> notes;
};

struct ImuCalibrationResult {
  std::filesystem::path log_file;
  std::size_t samples = 0;
  double duration_s = 0.0, rate_hz = 0.0;
  std::array<ChannelNoise, 6> channels;
  std::vector<DefectFinding> defects;
  ImuModel model;                      // conservative: max over the good axes
  std::vector<std::string> model_notes;  // how each value was chosen
  std::optional<std::array<SensorSpec, 2>> datasheet;  // [0] gyro, [1] accel
  std::optional<SixPositionResult> six_position;
  std::vector<std::string> warnings;
  double read_seconds = 0.0, allan_seconds = 0.0;  // wall time of each part
};

// step(label, done, total) after each piece of long work.
using CalibrationProgress = std::function<void(const std::string& label, std::size_t done, std::size_t total)>;

// DataError for a missing or unreadable input, a static log shorter than
// options.min_duration_s (naming its length and the length needed), a
// six-position folder missing a position; ConfigError for a bad option.
ImuCalibrationResult calibrate_imu(const ImuCalibrationOptions& options, const CalibrationProgress& progress = {});

// Reads the six position logs of `folder` (x_up/ ... z_down/, each an ASL
// folder or holding data.csv). `drift` (per channel, the bias random walk K)
// adds the mean's wander over a position, K √(T/3), to its standard error.
SixPositionResult six_position_from_folder(const std::filesystem::path& folder, const std::array<double, 6>& drift,
                                           double gravity, double vertical_earth_rate,
                                           std::vector<std::string>& warnings);

}  // namespace firebot::calib
