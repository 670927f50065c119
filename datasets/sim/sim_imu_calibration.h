#pragma once
// Simulated recordings for calibrating an IMU (`firebot simulate --preset
// calib-imu-static | calib-six-position`), pure functions of the options and
// the seed, written in the ASL/EuRoC layout with a truth.json of every true
// value:
//
// - calib-imu-static: one static log (default 4 h at 200 Hz) for the Allan
//   variance (thesis sec. 4.1.4, table 2): white noise of a known density and
//   a bias random walk per sensor axis, gravity along a chosen axis.
//   Optionally one defective axis (sec. 5.2.2): its white noise and its bias
//   random walk multiplied by factors. The thesis's measured z accelerometer
//   descends later (higher noise density) and rebounds early and clearly
//   (much higher rate random walk) than the datasheet curve, so both are
//   scaled; a pure drift would only show as the second.
//     DIR/mav0/imu0/data.csv, DIR/mav0/imu0/sensor.yaml, DIR/truth.json
//
// - calib-six-position: the six static orientations of eqs. 22-27 (each axis
//   up and down), one folder per position, with a known scale factor matrix,
//   misalignment and bias per sensor (eqs. 20-21) and the Earth's rotation
//   for the gyroscope at a chosen latitude and heading. The Earth rate has
//   its horizontal (north) part too, ω_e cos ψ, which eqs. 25 and 27 leave
//   out: a real gyro feels it, so the simulated one does.
//     DIR/x_up/mav0/imu0/data.csv ... DIR/z_down/..., DIR/truth.json
//
// The orientation of each position is the base heading (body x at heading_deg
// from east, counter-clockwise, z up) followed by the rotation that turns the
// named axis up or down; placement_error_deg adds a random small tilt per
// position (a box on an imperfect table). The bias random walk runs on
// through the positions in the order above, as in one session.

#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "core/params.h"
#include "datasets/asl_dataset.h"

namespace firebot::sim {

// Noise of one sensor's axes: white noise density and bias random walk.
struct AxisNoise {
  double noise_density = 0.0;  // [unit / sqrt(Hz)]
  double random_walk = 0.0;    // [unit / s / sqrt(Hz)]
};

struct ImuCalibSimOptions {
  std::string preset = "calib-imu-static";
  std::uint64_t seed = 1;
  double duration_s = 4 * 3600.0;  // the static log; per position for six-position
  double rate_hz = 200.0;
  // Table 2 (SimOptions' defaults).
  double gyro_noise_density = 1.07e-4;   // rad/s/sqrt(Hz)
  double gyro_random_walk = 1.54e-6;     // rad/s^2/sqrt(Hz)
  double accel_noise_density = 4.38e-4;  // m/s^2/sqrt(Hz)
  double accel_random_walk = 1.13e-5;    // m/s^3/sqrt(Hz)
  double gravity_mps2 = 9.81;            // local gravity g_l
  std::array<double, 3> gyro_bias{1.5e-3, 3.4e-4, 2.0e-3};    // rad/s (order of table 5)
  std::array<double, 3> accel_bias{-0.0056, -0.0034, 0.0018};  // m/s^2 (table 5)
  // Static log.
  std::string gravity_axis = "z";  // the axis pointing up: x, -x, y, -y, z, -z
  std::string defect_sensor = "accel";  // accel | gyro
  int defect_axis = -1;                 // -1: none
  double defect_noise_factor = 10.0;
  double defect_random_walk_factor = 100.0;
  // Six positions: eq. 20/21 matrices, row = measured axis, column = true axis.
  std::array<double, 3> accel_scale{-2.3e-3, 1.8e-5, -5.7e-4};  // S_a diagonal (table 5)
  std::array<double, 6> accel_misalignment{6.8e-3, 8.3e-3, -2.3e-3, -6.7e-3, 1.6e-2, 2.9e-3};  // xy xz yx yz zx zy
  std::array<double, 3> gyro_scale{1.0e-3, -2.0e-3, 1.5e-3};
  std::array<double, 6> gyro_misalignment{1.0e-3, -5.0e-4, 8.0e-4, -1.2e-3, 6.0e-4, -9.0e-4};
  double latitude_deg = 52.2;  // Enschede
  double heading_deg = 30.0;
  double earth_rate_radps = 7.2921150e-5;
  double placement_error_deg = 0.0;
};

// The six positions in their recording order, as folder names.
const std::vector<std::string>& six_position_names();  // x_up x_down y_up y_down z_up z_down

bool is_imu_calibration_preset(const std::string& preset);
std::vector<std::string> imu_calibration_preset_names();
// The preset with `overrides` (JSON object or null) applied and checked:
// ConfigError listing the valid names for an unknown key, out-of-range values.
ImuCalibSimOptions resolve_imu_calibration_options(const std::string& preset, const Json& overrides);
Json to_json(const ImuCalibSimOptions& options);

// The samples of the static log, in order (for tests; the writer streams).
std::vector<ImuSample> static_log_samples(const ImuCalibSimOptions& options);
// The samples of one position (0..5 in six_position_names() order). Each
// position continues the bias random walk of the previous one, so this
// generates the earlier positions too (cheap next to writing them).
std::vector<ImuSample> six_position_samples(const ImuCalibSimOptions& options, int position);

// Samples the preset writes in all (for progress).
std::size_t imu_calibration_sample_count(const ImuCalibSimOptions& options);

// Everything true about the recording (written as truth.json).
Json imu_calibration_truth(const ImuCalibSimOptions& options);

// Writes the preset's recording under `out`; progress(done, total) after
// each chunk of samples. Returns the number of samples written.
using SampleProgress = std::function<void(std::size_t done, std::size_t total)>;
std::size_t write_imu_calibration(const ImuCalibSimOptions& options, const std::filesystem::path& out,
                                  const SampleProgress& progress = {});

}  // namespace firebot::sim
