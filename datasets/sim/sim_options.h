#pragma once
// Options of the garage simulator: presets and JSON overrides.
//
// A preset (tiny, garage-cold, garage-warm, garage-hot, calib-rotation) gives a complete set
// of options; a JSON object may override any of them. The schema is built
// from the preset, so an unknown key or a value of the wrong type or out of
// range is a ConfigError that lists the valid names (core/params.h).

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/params.h"

namespace firebot::sim {

enum class HeatLevel { Cold, Warm, Hot };
// CalibRotation: standing at one place, the rig is turned by hand about all
// three axes (`firebot calib cam-imu`, sim_trajectory.cpp).
enum class Drive { Tiny, ReverseExit, ClockwiseReverseExit, TurnExit, CalibRotation };

struct SimOptions {
  std::string preset = "tiny";
  std::uint64_t seed = 1;
  int frames = 0;  // 0: the whole drive

  // Cameras (eqs. 47-50): pinhole + radial-tangential k1 k2 p1 p2 k3.
  int width = 640;
  int height = 512;
  double fx = 408.0, fy = 410.0;
  double cx_left = 326.0, cy_left = 258.0;
  double cx_right = 315.0, cy_right = 253.0;
  std::array<double, 5> distortion_left{-0.26, 0.075, 0.0004, -0.0003, -0.009};
  std::array<double, 5> distortion_right{-0.255, 0.072, -0.0002, 0.0003, -0.008};
  // A calibration as a real rig has it: the sensor.yaml files get these
  // added to the distortion the images were rendered with (k1 k2 p1 p2 k3),
  // so images rectified with them keep a residual distortion that grows
  // towards the edges, as the thesis's rectified pairs did (sec. 5.2.1:
  // 1.09 px RMS row difference on the boards, more at the top). The true
  // calibration then goes to truth/cam0_sensor.yaml and truth/cam1_sensor.yaml.
  // Zeros here; the garage presets set configs/sim/calibration-error.json's
  // values (sim_options.cpp). The bench's ground-truth precision reads
  // truth/, and the SLAM corrects the difference itself (self-calibration).
  std::array<double, 5> calibration_error_left{}, calibration_error_right{};
  double baseline_m = 0.08122;
  double fps = 20.0;
  double timestamp_jitter_ms = 1.0;
  double stereo_pairing_period_ms = 0.0;  // 0: synchronised cameras; else latest-image pairing (sim_options.cpp)

  // IMU (table 2, eqs. 52-53, sec. 5.2.3).
  double imu_rate_hz = 100.0;
  double gyro_noise_density = 1.07e-4;   // rad/s/sqrt(Hz)
  double gyro_random_walk = 1.54e-6;     // rad/s^2/sqrt(Hz)
  double accel_noise_density = 4.38e-4;  // m/s^2/sqrt(Hz)
  double accel_random_walk = 1.13e-5;    // m/s^3/sqrt(Hz)
  double gyro_bias_init = 0.001;         // std of the initial bias [rad/s]
  double accel_bias_init = 0.01;         // std of the initial bias [m/s^2]
  double imu_time_offset_s = 0.063;      // IMU stamps lag the camera
  bool imu_noise = true;
  int imu_faulty_axis = -1;              // -1 none, 0..2: that accelerometer axis drifts (sec. 5.2.2)

  // Motion.
  Drive drive = Drive::Tiny;
  double speed_mps = 0.6;
  double camera_height_m = 0.5;
  double vibration_deg = 0.15;  // Drive::CalibRotation: the hand's roll/pitch amplitude
  // Seconds standing still before the drive starts (IMU initialisation);
  // the drive follows shifted by them.
  double stationary_start_s = 0.0;
  // Engine-like vibration of the whole vehicle, per world axis at 23-37 Hz
  // (amplitude of the acceleration [m/s^2]; the displacement is microns):
  // what the IMU feels, the images hardly.
  double imu_vibration_mps2 = 0.0;

  // Thermal scene and radiometry. What the scene looks like at each heat
  // level (smoke layer, plume, heated structure, texture) is set in
  // sim_scene.cpp, with the reasons there.
  HeatLevel heat = HeatLevel::Warm;
  bool smoke_haze = true;
  double counts_at_15c = 22000.0;  // 16-bit counts of a 15 degC surface
  double counts_per_c = 170.0;

  // Optics and detector, chosen physically and checked against the thesis's
  // keypoint counts (scripts/sim_realism.sh; tables 10-12):
  // - Gaussian point spread function of sigma optics_blur_px [px] (0 = none):
  //   LWIR optics are diffraction limited, the Airy disc of f/1.0 at 10 um
  //   (24 um) spans about 1.4 pixels of 17 um, plus the pixel's own aperture:
  //   sigma ~0.5 px. Without it the point-sampled edges alias into extra
  //   corners.
  // - Temporal noise 7 counts = 41 mK NETD at counts_per_c (uncooled 640 x
  //   512 cores: 30-50 mK). After the AGC of a cold scene (about 12000 counts
  //   to 255 grey levels, gain ~2.5) that is ~0.4 grey levels, so it hardly
  //   creates features: doubling it added 6 % SIFT keypoints and 5 % FAST
  //   corners, and 150 counts (tried with an earlier, opaque smoke layer)
  //   gave 4x the thesis's SIFT count but a fifth of its FAST corners. Noise
  //   is not what makes the corners of the real data.
  // - Residual row / column fixed-pattern noise after an FFC of 6 / 5 counts,
  //   below the temporal noise as the shutter has just re-calibrated the
  //   offsets; at 20 / 16 counts the stripes showed in the AGC'd close-ups
  //   and gave SIFT a few hundred extra keypoints per frame.
  // Measured with all of sim_scene.cpp's values (FRAMES=0 STRIDE=20
  // scripts/sim_realism.sh: the whole drives, every 20th left frame), mean
  // keypoints cold / warm / hot against the thesis's TSC 1 / 2 / 3, with the
  // fractal surfaces, fittings, plumes and heat levels of issue 14 and the
  // sensor effects below (each preset on its own drive):
  //   SIFT  908 /  570 /  385   thesis  580 /  521 /  479   (+57 /  +9 / -20 %)
  //   ORB  1574 / 1638 / 1728   thesis 1795 / 1700 / 1682   (-12 /  -4 /  +3 %)
  //   FAST 1445 /  493 /  174   thesis 1789 /  923 /  844   (-19 / -47 / -79 %)
  //   GFTT 1500 / 1500 / 1449   thesis 1484 / 1433 / 1492   ( +1 /  +5 /  -3 %)
  // Before them (block walls, one drive, no sensor effects):
  //   SIFT  782 /  686 /  528, ORB 1545 / 1557 / 1602, FAST 1314 / 972 / 604,
  //   GFTT 1500 / 1500 / 1499. The block lattice's corners were most of the
  //   FAST corners of the warm and hot runs; without it FAST falls with the
  //   heat much faster than in the thesis (open: sharper heated structure).
  double optics_blur_px = 0.5;
  double temporal_noise_counts = 7.0;
  // Temporal noise with spatial structure, on top of the white noise above:
  // cameras filter their output (a Boson's spatial denoise, the readout's
  // crosstalk), which leaves noise in blotches of a few pixels that a
  // descriptor's smoothed samples do not average away. Gaussian-filtered
  // white noise: std `correlated_noise_counts`, filter sigma
  // `correlated_noise_px` (its autocorrelation falls as exp(-d^2 / (4 s^2))).
  // Off by default (an experiment of issue 14; README "Simulator").
  double correlated_noise_counts = 0.0;
  double correlated_noise_px = 1.5;
  double fpn_row_counts = 6.0;
  double fpn_col_counts = 5.0;
  double fpn_drift_period_s = 120.0;
  double vignetting_counts = 350.0;
  bool ffc_enabled = true;
  double ffc_interval_min_s = 20.0, ffc_interval_max_s = 60.0;
  double ffc_freeze_min_s = 0.5, ffc_freeze_max_s = 2.0;
  double ffc_offset_jump_counts = 150.0;

  // Microbolometer effects beyond noise (README's simulator section):
  // - thermal time constant: uncooled VOx / a-Si cores respond as a
  //   first-order low-pass of 8-12 ms, so the image smears along its motion
  //   (sim_sensor.h); 0 = an ideal, instant detector;
  // - non-uniformity drift: after an FFC the per-pixel and per-column
  //   offsets wander again (the housing warms, the shutter's correction ages)
  //   until the next FFC resets them; the drift grows linearly with the time
  //   since the FFC, with a per-pixel and a per-column pattern redrawn at
  //   each FFC. At 10 / 6 counts per minute it reaches 1.4 / 0.9 times the
  //   temporal noise after the longest FFC interval (60 s): visible in flat
  //   regions before the FFC, as on real cores;
  // - the right camera's differences from the left: responsivity (gain about
  //   the 15 degC level), offset, optics blur and centre-edge offset
  //   (vignetting / narcissus) — two cores of one model differ by a few
  //   percent and a few hundred counts before any correction;
  // - dead or stuck pixels that the camera's bad-pixel replacement missed:
  //   per camera, at places and constant counts drawn from the seed (counts
  //   of 10-40 degC, inside the scene's range).
  double thermal_time_constant_ms = 10.0;
  double nuc_pixel_drift_counts_per_min = 10.0;
  double nuc_column_drift_counts_per_min = 6.0;
  double right_gain = 1.04;
  double right_offset_counts = 150.0;
  double right_optics_blur_px = 0.6;
  double right_vignetting_counts = 420.0;
  int dead_pixels = 8;

  // Ground-truth loop closures.
  double loop_min_separation_s = 30.0;
  double loop_max_distance_m = 0.5;
  double loop_max_heading_deg = 20.0;

  int depth_every = 0;  // write a ground-truth depth PNG (mm) every N-th pair; 0 = never
  int threads = 0;      // 0 = hardware concurrency
};

std::vector<std::string> preset_names();
// The options of a preset; ConfigError naming the valid presets when unknown.
SimOptions preset_options(const std::string& preset);
// The preset with `overrides` (a JSON object, null = none) applied and
// checked: ConfigError for unknown keys, wrong types, out-of-range values and
// options that cannot describe a camera (e.g. an impossible field of view).
SimOptions resolve_options(const std::string& preset, const Json& overrides);
// All options as JSON (recorded in scene.json; accepted back as overrides).
Json to_json(const SimOptions& options);

// The coefficients a sensor.yaml gets: the rendered ones plus the error.
std::array<double, 5> written_distortion(const std::array<double, 5>& rendered, const std::array<double, 5>& error);
bool has_calibration_error(const SimOptions& options);

std::string to_string(HeatLevel heat);
std::string to_string(Drive drive);

}  // namespace firebot::sim
