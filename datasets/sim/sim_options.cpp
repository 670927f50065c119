#include "datasets/sim/sim_options.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "core/error.h"
#include "core/suggest.h"

namespace firebot::sim {
namespace {

HeatLevel heat_from_string(const std::string& s) {
  if (s == "cold") return HeatLevel::Cold;
  if (s == "hot") return HeatLevel::Hot;
  return HeatLevel::Warm;
}

Drive drive_from_string(const std::string& s) {
  if (s == "reverse_exit") return Drive::ReverseExit;
  if (s == "clockwise_reverse_exit") return Drive::ClockwiseReverseExit;
  if (s == "turn_exit") return Drive::TurnExit;
  if (s == "calib_rotation") return Drive::CalibRotation;
  return Drive::Tiny;
}

struct Bounds {
  std::optional<double> min, max;
  std::string help;
  std::vector<std::string> choices = {};
};

// Ranges and help of every option; the defaults come from the preset.
// (written_distortion and has_calibration_error are below, in the public part.)
const std::map<std::string, Bounds>& option_bounds() {
  static const std::map<std::string, Bounds> bounds = {
      {"preset", {{}, {}, "preset the options started from (informational)"}},
      {"seed", {0.0, 9.0e15, "seed of every random choice"}},
      {"frames", {0.0, 100000.0, "number of stereo pairs; 0 = the whole drive"}},
      {"width", {32.0, 4096.0, "image width [px]"}},
      {"height", {32.0, 4096.0, "image height [px]"}},
      {"fx", {1.0, 1.0e5, "focal length x [px]"}},
      {"fy", {1.0, 1.0e5, "focal length y [px]"}},
      {"hfov_deg", {0.0, 1.0e3, "if > 0: pinhole horizontal field of view [deg] that sets fx (and fy in proportion)"}},
      {"cx_left", {{}, {}, "left principal point x [px]"}},
      {"cy_left", {{}, {}, "left principal point y [px]"}},
      {"cx_right", {{}, {}, "right principal point x [px]"}},
      {"cy_right", {{}, {}, "right principal point y [px]"}},
      {"distortion_left", {{}, {}, "left k1 k2 p1 p2 k3"}},
      {"distortion_right", {{}, {}, "right k1 k2 p1 p2 k3"}},
      {"calibration_error_left", {{}, {}, "added to the left k1 k2 p1 p2 k3 written to sensor.yaml (not rendered)"}},
      {"calibration_error_right", {{}, {}, "added to the right k1 k2 p1 p2 k3 written to sensor.yaml (not rendered)"}},
      {"baseline_m", {0.005, 2.0, "stereo baseline [m] (the direction of eq. 50)"}},
      {"fps", {1.0, 200.0, "camera rate [Hz]"}},
      {"timestamp_jitter_ms", {0.0, 10.0, "uniform jitter of the capture instants [ms]"}},
      {"stereo_pairing_period_ms", {0.0, 200.0, "unsynchronised cameras: each runs free at this frame period and a pair "
                                                "takes the latest image of each (the thesis's rig, sec. 4.1), so the right "
                                                "image is captured (u_left - u_right) * period after the left, u uniform in "
                                                "[0, 1) per camera and pair; 0 = synchronised [ms]"}},
      {"imu_rate_hz", {1.0, 2000.0, "IMU rate [Hz]"}},
      {"gyro_noise_density", {0.0, 1.0, "rad/s/sqrt(Hz)"}},
      {"gyro_random_walk", {0.0, 1.0, "rad/s^2/sqrt(Hz)"}},
      {"accel_noise_density", {0.0, 10.0, "m/s^2/sqrt(Hz)"}},
      {"accel_random_walk", {0.0, 10.0, "m/s^3/sqrt(Hz)"}},
      {"gyro_bias_init", {0.0, 1.0, "std of the initial gyro bias [rad/s]"}},
      {"accel_bias_init", {0.0, 10.0, "std of the initial accelerometer bias [m/s^2]"}},
      {"imu_time_offset_s", {-1.0, 1.0, "IMU stamps lag the true instant by this [s] (sec. 5.2.3)"}},
      {"imu_noise", {{}, {}, "add white noise and bias random walk to the IMU"}},
      {"imu_faulty_axis", {-1.0, 2.0, "-1 or the accelerometer axis that drifts like the defective sensor of sec. 5.2.2"}},
      {"drive", {{}, {}, "the path", {"tiny", "reverse_exit", "clockwise_reverse_exit", "turn_exit", "calib_rotation"}}},
      {"speed_mps", {0.2, 0.8, "cruise speed [m/s]"}},
      {"camera_height_m", {0.1, 2.5, "camera height above the floor [m]"}},
      {"vibration_deg", {0.0, 10.0, "roll/pitch vibration amplitude [deg]; drive calib_rotation: the hand's roll/pitch amplitude"}},
      {"stationary_start_s", {0.0, 600.0, "stand still this long [s] before the drive starts (no motion, no vibration)"}},
      {"imu_vibration_mps2", {0.0, 50.0, "high-frequency (23-37 Hz) vibration of the vehicle: acceleration amplitude per axis [m/s^2]"}},
      {"heat_level", {{}, {}, "fire stage, like TSC 1-3", {"cold", "warm", "hot"}}},
      {"smoke_haze", {{}, {}, "smoke haze lowers contrast with distance"}},
      {"counts_at_15c", {0.0, 65535.0, "16-bit counts of a 15 degC surface"}},
      {"counts_per_c", {1.0, 2000.0, "16-bit counts per degC"}},
      {"optics_blur_px", {0.0, 2.0, "sigma of the optics' Gaussian point spread function [px]; 0 = sharp"}},
      {"temporal_noise_counts", {0.0, 5000.0, "temporal noise std [counts]"}},
      {"correlated_noise_counts", {0.0, 5000.0, "spatially correlated temporal noise std [counts], on top of the white; 0 = off"}},
      {"correlated_noise_px", {0.3, 8.0, "sigma of the Gaussian filter that correlates it [px]"}},
      {"fpn_row_counts", {0.0, 5000.0, "row fixed-pattern noise std [counts]"}},
      {"fpn_col_counts", {0.0, 5000.0, "column fixed-pattern noise std [counts]"}},
      {"fpn_drift_period_s", {1.0, 1.0e5, "period of the fixed-pattern drift [s]"}},
      {"vignetting_counts", {0.0, 10000.0, "counts lost in the image corners"}},
      {"ffc_enabled", {{}, {}, "simulate flat-field corrections"}},
      {"ffc_interval_min_s", {0.1, 1.0e5, "shortest time between FFCs [s]"}},
      {"ffc_interval_max_s", {0.1, 1.0e5, "longest time between FFCs [s]"}},
      {"ffc_freeze_min_s", {0.0, 100.0, "shortest freeze [s]"}},
      {"ffc_freeze_max_s", {0.0, 100.0, "longest freeze [s]"}},
      {"ffc_offset_jump_counts", {0.0, 10000.0, "std of the offset jump after an FFC [counts]"}},
      {"thermal_time_constant_ms", {0.0, 100.0, "microbolometer thermal time constant [ms]: smear along the motion; 0 = none"}},
      {"nuc_pixel_drift_counts_per_min", {0.0, 1.0e4, "per-pixel offset drift after an FFC [counts per minute], reset at each FFC"}},
      {"nuc_column_drift_counts_per_min", {0.0, 1.0e4, "per-column offset drift after an FFC [counts per minute], reset at each FFC"}},
      {"right_gain", {0.5, 2.0, "responsivity of the right camera relative to the left (about the 15 degC level)"}},
      {"right_offset_counts", {-1.0e4, 1.0e4, "offset of the right camera relative to the left [counts]"}},
      {"right_optics_blur_px", {0.0, 2.0, "sigma of the right camera's point spread function [px]"}},
      {"right_vignetting_counts", {0.0, 10000.0, "counts the right camera loses in its image corners"}},
      {"dead_pixels", {0.0, 10000.0, "dead or stuck pixels per camera (constant counts)"}},
      {"loop_min_separation_s", {0.0, 1.0e5, "a loop closure pairs frames at least this far apart in time [s]"}},
      {"loop_max_distance_m", {0.0, 100.0, "... and at most this far apart in space [m]"}},
      {"loop_max_heading_deg", {0.0, 180.0, "... with at most this heading difference [deg]"}},
      {"depth_every", {0.0, 1.0e6, "write a ground-truth depth PNG (uint16 mm) every N-th pair; 0 = never"}},
      {"threads", {0.0, 256.0, "render threads; 0 = all cores"}},
  };
  return bounds;
}

std::array<double, 5> distortion_from_json(const Json& value, const std::string& name) {
  if (!value.is_array() || value.size() != 5)
    throw ConfigError("simulate: option '" + name + "' must be an array of 5 numbers (k1 k2 p1 p2 k3)");
  std::array<double, 5> d{};
  for (std::size_t i = 0; i < 5; ++i) {
    if (!value[i].is_number() || !std::isfinite(value[i].get<double>()))
      throw ConfigError("simulate: option '" + name + "' must contain finite numbers");
    d[i] = value[i].get<double>();
  }
  return d;
}

// Largest normalised radius reached by pixels of an image of this size.
double corner_radius(const SimOptions& o, double cx, double cy) {
  double r = 0.0;
  for (double x : {0.0, o.width - 1.0})
    for (double y : {0.0, o.height - 1.0}) r = std::max(r, std::hypot((x - cx) / o.fx, (y - cy) / o.fy));
  return r;
}

// The distortion must map radius to radius monotonically over the image (else
// one pixel sees two directions); this is what makes a field of view possible.
void check_distortion(const std::array<double, 5>& d, double r_image, const std::string& name) {
  double last = 0.0;
  for (int i = 1; i <= 2000; ++i) {
    const double r = 2.5 * i / 2000.0;  // undistorted radius
    const double r2 = r * r;
    const double rd = r * (1 + d[0] * r2 + d[1] * r2 * r2 + d[4] * r2 * r2 * r2);
    if (rd >= r_image * 1.02) return;
    if (rd <= last)
      throw ConfigError("simulate: " + name + " folds over before the image corner (distorted radius stops growing at " +
                        std::to_string(last) + " < " + std::to_string(r_image) + "): impossible field of view");
    last = rd;
  }
  throw ConfigError("simulate: " + name + " needs an undistorted radius > 2.5 (a field of view over 136 deg) "
                    "to reach the image corner: impossible field of view");
}

void check_consistency(const SimOptions& o) {
  if (o.cx_left < 0 || o.cx_left >= o.width || o.cx_right < 0 || o.cx_right >= o.width || o.cy_left < 0 ||
      o.cy_left >= o.height || o.cy_right < 0 || o.cy_right >= o.height)
    throw ConfigError("simulate: principal points must lie inside the " + std::to_string(o.width) + "x" +
                      std::to_string(o.height) + " image");
  if (static_cast<double>(o.dead_pixels) > 0.01 * o.width * o.height)
    throw ConfigError("simulate: dead_pixels = " + std::to_string(o.dead_pixels) +
                      " exceeds 1 % of the image's pixels (a camera that bad is not shipped)");
  if (o.ffc_interval_min_s > o.ffc_interval_max_s || o.ffc_freeze_min_s > o.ffc_freeze_max_s)
    throw ConfigError("simulate: ffc_*_min_s must not exceed ffc_*_max_s");
  if (o.ffc_freeze_max_s >= o.ffc_interval_min_s)
    throw ConfigError("simulate: an FFC freeze (ffc_freeze_max_s) must be shorter than the time between FFCs");
  if (o.timestamp_jitter_ms * 2e-3 >= 1.0 / o.fps)
    throw ConfigError("simulate: timestamp_jitter_ms is too large for the frame rate");
  const double fov = 2.0 * std::atan(o.width / 2.0 / o.fx) * 180.0 / M_PI;
  if (!(fov > 5.0 && fov < 170.0)) throw ConfigError("simulate: impossible field of view " + std::to_string(fov) + " deg");
  check_distortion(o.distortion_left, corner_radius(o, o.cx_left, o.cy_left), "distortion_left");
  check_distortion(o.distortion_right, corner_radius(o, o.cx_right, o.cy_right), "distortion_right");
  check_distortion(written_distortion(o.distortion_left, o.calibration_error_left),
                   corner_radius(o, o.cx_left, o.cy_left), "distortion_left + calibration_error_left");
  check_distortion(written_distortion(o.distortion_right, o.calibration_error_right),
                   corner_radius(o, o.cx_right, o.cy_right), "distortion_right + calibration_error_right");
}

}  // namespace

std::string to_string(HeatLevel heat) {
  switch (heat) {
    case HeatLevel::Cold: return "cold";
    case HeatLevel::Hot: return "hot";
    default: return "warm";
  }
}

std::string to_string(Drive drive) {
  switch (drive) {
    case Drive::ReverseExit: return "reverse_exit";
    case Drive::ClockwiseReverseExit: return "clockwise_reverse_exit";
    case Drive::TurnExit: return "turn_exit";
    case Drive::CalibRotation: return "calib_rotation";
    default: return "tiny";
  }
}

std::vector<std::string> preset_names() { return {"tiny", "garage-cold", "garage-warm", "garage-hot", "calib-rotation"}; }

SimOptions preset_options(const std::string& preset) {
  SimOptions o;
  o.preset = preset;
  if (preset == "tiny") {
    // Half resolution: intrinsics scale with the image.
    o.width = 320;
    o.height = 256;
    o.fx = 204.0;
    o.fy = 205.0;
    o.cx_left = 163.0;
    o.cy_left = 129.0;
    o.cx_right = 157.5;
    o.cy_right = 126.5;
    o.frames = 80;
    o.drive = Drive::Tiny;
    o.heat = HeatLevel::Warm;
    // FFCs close together so that 4 s of data contain some.
    o.ffc_interval_min_s = 1.0;
    o.ffc_interval_max_s = 1.6;
    o.ffc_freeze_min_s = 0.5;
    o.ffc_freeze_max_s = 0.7;
    o.loop_min_separation_s = 2.0;
  } else if (preset == "garage-cold" || preset == "garage-warm" || preset == "garage-hot") {
    o.heat = preset == "garage-cold" ? HeatLevel::Cold : preset == "garage-warm" ? HeatLevel::Warm : HeatLevel::Hot;
    // TSC 1-2 left in reverse along the entry path, TSC 3 turned and drove
    // out; each preset drives its own loop (sim_trajectory.cpp).
    o.drive = o.heat == HeatLevel::Hot    ? Drive::TurnExit
              : o.heat == HeatLevel::Warm ? Drive::ClockwiseReverseExit
                                          : Drive::ReverseExit;
    o.frames = 0;
    // A rig's calibration never fits exactly: the written lenses differ
    // from the rendered ones by what a board calibration leaves (the thesis
    // measured 1.09 px RMS on its boards, sec. 4.1.3), which rectifies to
    // row offsets of 0.8 px median and up to 2 px at the image's top and
    // bottom. The benchmark's rates and the SLAM must be read with it;
    // configs/sim/exact-calibration.json writes the rendered lenses.
    o.calibration_error_left = {-0.008, 0.0, 0.0, 0.0, 0.0};
    o.calibration_error_right = {0.024, -0.008, 0.0, 0.0, 0.0};
  } else if (preset == "calib-rotation") {
    // The recording `firebot calib cam-imu` needs (thesis sec. 4.1.5): the
    // rig held at one place in the warm garage, facing the central car, a
    // still start for the gyro bias, then turned by hand about all three
    // axes for 40 s (sim_trajectory.cpp). Everything else (IMU noise, the
    // 63 ms IMU lag, the thermal time constant, FFCs) is the garage's.
    o.heat = HeatLevel::Warm;
    o.drive = Drive::CalibRotation;
    o.stationary_start_s = 2.0;
    o.camera_height_m = 1.2;  // held at chest height
    o.vibration_deg = 6.0;    // the hand's roll and pitch (0: yaw only, which calib cam-imu refuses)
    o.frames = 0;
  } else {
    std::string names;
    for (const auto& n : preset_names()) names += (names.empty() ? "" : ", ") + n;
    throw ConfigError("simulate: unknown preset '" + preset + "'" + did_you_mean(preset, preset_names()) +
                      " (valid: " + names + ")");
  }
  return o;
}

Json to_json(const SimOptions& o) {
  return Json{{"preset", o.preset},
              {"seed", static_cast<long long>(o.seed)},
              {"frames", o.frames},
              {"width", o.width},
              {"height", o.height},
              {"fx", o.fx},
              {"fy", o.fy},
              {"hfov_deg", 0.0},
              {"cx_left", o.cx_left},
              {"cy_left", o.cy_left},
              {"cx_right", o.cx_right},
              {"cy_right", o.cy_right},
              {"distortion_left", o.distortion_left},
              {"distortion_right", o.distortion_right},
              {"calibration_error_left", o.calibration_error_left},
              {"calibration_error_right", o.calibration_error_right},
              {"baseline_m", o.baseline_m},
              {"fps", o.fps},
              {"timestamp_jitter_ms", o.timestamp_jitter_ms},
              {"stereo_pairing_period_ms", o.stereo_pairing_period_ms},
              {"imu_rate_hz", o.imu_rate_hz},
              {"gyro_noise_density", o.gyro_noise_density},
              {"gyro_random_walk", o.gyro_random_walk},
              {"accel_noise_density", o.accel_noise_density},
              {"accel_random_walk", o.accel_random_walk},
              {"gyro_bias_init", o.gyro_bias_init},
              {"accel_bias_init", o.accel_bias_init},
              {"imu_time_offset_s", o.imu_time_offset_s},
              {"imu_noise", o.imu_noise},
              {"imu_faulty_axis", o.imu_faulty_axis},
              {"drive", to_string(o.drive)},
              {"speed_mps", o.speed_mps},
              {"camera_height_m", o.camera_height_m},
              {"vibration_deg", o.vibration_deg},
              {"stationary_start_s", o.stationary_start_s},
              {"imu_vibration_mps2", o.imu_vibration_mps2},
              {"heat_level", to_string(o.heat)},
              {"smoke_haze", o.smoke_haze},
              {"counts_at_15c", o.counts_at_15c},
              {"counts_per_c", o.counts_per_c},
              {"optics_blur_px", o.optics_blur_px},
              {"temporal_noise_counts", o.temporal_noise_counts},
              {"correlated_noise_counts", o.correlated_noise_counts},
              {"correlated_noise_px", o.correlated_noise_px},
              {"fpn_row_counts", o.fpn_row_counts},
              {"fpn_col_counts", o.fpn_col_counts},
              {"fpn_drift_period_s", o.fpn_drift_period_s},
              {"vignetting_counts", o.vignetting_counts},
              {"ffc_enabled", o.ffc_enabled},
              {"ffc_interval_min_s", o.ffc_interval_min_s},
              {"ffc_interval_max_s", o.ffc_interval_max_s},
              {"ffc_freeze_min_s", o.ffc_freeze_min_s},
              {"ffc_freeze_max_s", o.ffc_freeze_max_s},
              {"ffc_offset_jump_counts", o.ffc_offset_jump_counts},
              {"thermal_time_constant_ms", o.thermal_time_constant_ms},
              {"nuc_pixel_drift_counts_per_min", o.nuc_pixel_drift_counts_per_min},
              {"nuc_column_drift_counts_per_min", o.nuc_column_drift_counts_per_min},
              {"right_gain", o.right_gain},
              {"right_offset_counts", o.right_offset_counts},
              {"right_optics_blur_px", o.right_optics_blur_px},
              {"right_vignetting_counts", o.right_vignetting_counts},
              {"dead_pixels", o.dead_pixels},
              {"loop_min_separation_s", o.loop_min_separation_s},
              {"loop_max_distance_m", o.loop_max_distance_m},
              {"loop_max_heading_deg", o.loop_max_heading_deg},
              {"depth_every", o.depth_every},
              {"threads", o.threads}};
}

SimOptions resolve_options(const std::string& preset, const Json& overrides) {
  const SimOptions base = preset_options(preset);
  const Json defaults = to_json(base);
  ParamSchema schema;
  for (const auto& [name, value] : defaults.items()) {
    const Bounds& b = option_bounds().at(name);
    schema.push_back({name, value, b.help, b.min, b.max, b.choices});
  }
  const Json j = resolve_params(schema, overrides, "simulate preset '" + preset + "'");

  SimOptions o = base;
  o.seed = static_cast<std::uint64_t>(j["seed"].get<long long>());
  o.frames = j["frames"].get<int>();
  o.width = j["width"].get<int>();
  o.height = j["height"].get<int>();
  o.fx = j["fx"].get<double>();
  o.fy = j["fy"].get<double>();
  const double hfov = j["hfov_deg"].get<double>();
  if (hfov != 0.0) {
    if (!(hfov > 5.0 && hfov < 170.0))
      throw ConfigError("simulate: impossible field of view hfov_deg = " + std::to_string(hfov) +
                        " (a pinhole camera needs 5 < hfov_deg < 170)");
    const double ratio = o.fy / o.fx;
    o.fx = o.width / 2.0 / std::tan(hfov * M_PI / 360.0);
    o.fy = o.fx * ratio;
  }
  o.cx_left = j["cx_left"].get<double>();
  o.cy_left = j["cy_left"].get<double>();
  o.cx_right = j["cx_right"].get<double>();
  o.cy_right = j["cy_right"].get<double>();
  o.distortion_left = distortion_from_json(j["distortion_left"], "distortion_left");
  o.distortion_right = distortion_from_json(j["distortion_right"], "distortion_right");
  o.calibration_error_left = distortion_from_json(j["calibration_error_left"], "calibration_error_left");
  o.calibration_error_right = distortion_from_json(j["calibration_error_right"], "calibration_error_right");
  o.baseline_m = j["baseline_m"].get<double>();
  o.fps = j["fps"].get<double>();
  o.timestamp_jitter_ms = j["timestamp_jitter_ms"].get<double>();
  o.stereo_pairing_period_ms = j["stereo_pairing_period_ms"].get<double>();
  o.imu_rate_hz = j["imu_rate_hz"].get<double>();
  o.gyro_noise_density = j["gyro_noise_density"].get<double>();
  o.gyro_random_walk = j["gyro_random_walk"].get<double>();
  o.accel_noise_density = j["accel_noise_density"].get<double>();
  o.accel_random_walk = j["accel_random_walk"].get<double>();
  o.gyro_bias_init = j["gyro_bias_init"].get<double>();
  o.accel_bias_init = j["accel_bias_init"].get<double>();
  o.imu_time_offset_s = j["imu_time_offset_s"].get<double>();
  o.imu_noise = j["imu_noise"].get<bool>();
  o.imu_faulty_axis = j["imu_faulty_axis"].get<int>();
  o.drive = drive_from_string(j["drive"].get<std::string>());
  o.speed_mps = j["speed_mps"].get<double>();
  o.camera_height_m = j["camera_height_m"].get<double>();
  o.vibration_deg = j["vibration_deg"].get<double>();
  o.stationary_start_s = j["stationary_start_s"].get<double>();
  o.imu_vibration_mps2 = j["imu_vibration_mps2"].get<double>();
  o.heat = heat_from_string(j["heat_level"].get<std::string>());
  o.smoke_haze = j["smoke_haze"].get<bool>();
  o.counts_at_15c = j["counts_at_15c"].get<double>();
  o.counts_per_c = j["counts_per_c"].get<double>();
  o.optics_blur_px = j["optics_blur_px"].get<double>();
  o.temporal_noise_counts = j["temporal_noise_counts"].get<double>();
  o.correlated_noise_counts = j["correlated_noise_counts"].get<double>();
  o.correlated_noise_px = j["correlated_noise_px"].get<double>();
  o.fpn_row_counts = j["fpn_row_counts"].get<double>();
  o.fpn_col_counts = j["fpn_col_counts"].get<double>();
  o.fpn_drift_period_s = j["fpn_drift_period_s"].get<double>();
  o.vignetting_counts = j["vignetting_counts"].get<double>();
  o.ffc_enabled = j["ffc_enabled"].get<bool>();
  o.ffc_interval_min_s = j["ffc_interval_min_s"].get<double>();
  o.ffc_interval_max_s = j["ffc_interval_max_s"].get<double>();
  o.ffc_freeze_min_s = j["ffc_freeze_min_s"].get<double>();
  o.ffc_freeze_max_s = j["ffc_freeze_max_s"].get<double>();
  o.ffc_offset_jump_counts = j["ffc_offset_jump_counts"].get<double>();
  o.thermal_time_constant_ms = j["thermal_time_constant_ms"].get<double>();
  o.nuc_pixel_drift_counts_per_min = j["nuc_pixel_drift_counts_per_min"].get<double>();
  o.nuc_column_drift_counts_per_min = j["nuc_column_drift_counts_per_min"].get<double>();
  o.right_gain = j["right_gain"].get<double>();
  o.right_offset_counts = j["right_offset_counts"].get<double>();
  o.right_optics_blur_px = j["right_optics_blur_px"].get<double>();
  o.right_vignetting_counts = j["right_vignetting_counts"].get<double>();
  o.dead_pixels = j["dead_pixels"].get<int>();
  o.loop_min_separation_s = j["loop_min_separation_s"].get<double>();
  o.loop_max_distance_m = j["loop_max_distance_m"].get<double>();
  o.loop_max_heading_deg = j["loop_max_heading_deg"].get<double>();
  o.depth_every = j["depth_every"].get<int>();
  o.threads = j["threads"].get<int>();
  check_consistency(o);
  return o;
}

std::array<double, 5> written_distortion(const std::array<double, 5>& rendered, const std::array<double, 5>& error) {
  std::array<double, 5> d{};
  for (std::size_t i = 0; i < 5; ++i) d[i] = rendered[i] + error[i];
  return d;
}

bool has_calibration_error(const SimOptions& o) {
  const auto nonzero = [](const std::array<double, 5>& e) {
    return std::any_of(e.begin(), e.end(), [](double v) { return v != 0.0; });
  };
  return nonzero(o.calibration_error_left) || nonzero(o.calibration_error_right);
}

}  // namespace firebot::sim
