#include "calib/imu_calibration.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "calib/imu_log.h"
#include "core/calibration_formats.h"
#include "core/error.h"
#include "core/progress.h"  // seconds_since

namespace firebot::calib {
namespace fs = std::filesystem;
namespace {

const std::array<std::string, 6> kPositions = {"x_up", "x_down", "y_up", "y_down", "z_up", "z_down"};

void check_long_enough(const ImuLog& log, double min_duration_s) {
  if (log.size() < 2 || log.duration_s() < min_duration_s) {
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "the static log is %.1f s long (%zu samples); the Allan deviation needs at least %.0f s "
                  "(and hours for the rate random walk: record the IMU at rest for 2-4 h)",
                  log.duration_s(), log.size(), min_duration_s);
    throw DataError(log.file, buf);
  }
}

// The Allan deviation takes the samples as evenly spaced: say so when they
// are not (dropped samples shift every later cluster).
void warn_about_gaps(const ImuLog& log, double rate_hz, std::vector<std::string>& warnings) {
  const double limit_ns = 2.0e9 / rate_hz;
  std::size_t gaps = 0;
  TimestampNs largest = 0;
  for (std::size_t i = 1; i < log.size(); ++i) {
    const TimestampNs dt = log.t_ns[i] - log.t_ns[i - 1];
    if (static_cast<double>(dt) > limit_ns) ++gaps;
    largest = std::max(largest, dt);
  }
  if (gaps > 0)
    warnings.push_back(log.file.string() + ": " + std::to_string(gaps) +
                       " gap(s) longer than two sample periods (largest " + std::to_string(ns_to_seconds(largest)) +
                       " s); the Allan deviation takes the samples as evenly spaced");
}

std::array<SensorSpec, 2> read_datasheet(const fs::path& file) {
  const ImuModel m = read_imu_noise_yaml(file);
  return {SensorSpec{m.gyroscope_noise_density, m.gyroscope_random_walk},
          SensorSpec{m.accelerometer_noise_density, m.accelerometer_random_walk}};
}

// The conservative value of one sensor: the largest N and K of its good axes
// (a filter that trusts the sensor more than its worst good axis deserves
// diverges first). Flagged axes are left out unless every axis is flagged.
void choose_sensor(const ImuCalibrationResult& r, std::size_t sensor, double& n, double& k,
                   std::vector<std::string>& notes) {
  const std::string name = sensor == 0 ? "gyroscope" : "accelerometer";
  std::vector<std::size_t> good;
  for (std::size_t a = 3 * sensor; a < 3 * sensor + 3; ++a)
    if (std::none_of(r.defects.begin(), r.defects.end(), [&](const DefectFinding& d) { return d.channel == a; }))
      good.push_back(a);
  if (good.empty()) {
    notes.push_back(name + ": every axis is flagged; the values are the maximum over all axes");
    for (std::size_t a = 3 * sensor; a < 3 * sensor + 3; ++a) good.push_back(a);
  } else if (good.size() < 3) {
    notes.push_back(name + ": flagged axes left out of the noise model");
  }
  n = 0.0;
  k = 0.0;
  bool bound = false;
  for (std::size_t a : good) {
    const NoiseFit& f = r.channels[a].fit;
    n = std::max(n, f.white.found ? f.white.value : f.minimum_adev);
    if (f.random_walk.found) {
      k = std::max(k, f.random_walk.value);
    } else {
      k = std::max(k, f.random_walk_bound);
      bound = true;
    }
  }
  notes.push_back(name + ": noise density and random walk are the maximum over the good axes" +
                  (bound ? std::string(" (random walk: an upper bound, the log does not reach the +1/2 slope)") : ""));
}

SensorPositions& sensor_of(SixPositionResult& r, std::size_t channel) { return channel < 3 ? r.gyro : r.accel; }

}  // namespace

SixPositionResult six_position_from_folder(const fs::path& folder, const std::array<double, 6>& drift, double gravity,
                                           double vertical_earth_rate, std::vector<std::string>& warnings) {
  SixPositionResult r;
  r.folder = folder;
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) throw DataError(folder, "no such six-position folder");
  for (std::size_t p = 0; p < 6; ++p) {
    const fs::path sub = folder / kPositions[p];
    if (!fs::exists(sub, ec))
      throw DataError(sub, "the six-position folder has no position '" + kPositions[p] +
                               "' (expected x_up, x_down, y_up, y_down, z_up, z_down, each with mav0/imu0/data.csv)");
    const ImuLog log = read_imu_log(sub);
    warnings.insert(warnings.end(), log.warnings.begin(), log.warnings.end());
    if (log.size() < 10) throw DataError(log.file, "a position needs at least 10 samples, it has " + std::to_string(log.size()));
    r.duration_s[p] = log.duration_s();
    for (std::size_t c = 0; c < 6; ++c) {
      const std::vector<double>& v = log.channels[c];
      const double n = static_cast<double>(v.size());
      double mean = 0.0, sq = 0.0;
      for (double x : v) mean += x;
      mean /= n;
      for (double x : v) sq += (x - mean) * (x - mean);
      const double white = std::sqrt(sq / (n - 1.0) / n);
      const double wander = drift[c] * std::sqrt(r.duration_s[p] / 3.0);
      sensor_of(r, c).mean[p][static_cast<int>(c % 3)] = mean;
      sensor_of(r, c).se[p][static_cast<int>(c % 3)] = std::hypot(white, wander);
    }
  }
  r.thesis_accel = thesis_six_position(r.accel, gravity);
  r.thesis_gyro = thesis_six_position(r.gyro, vertical_earth_rate);
  r.least_squares_accel = least_squares_six_position(r.accel, gravity);
  r.least_squares_gyro = least_squares_six_position(r.gyro, vertical_earth_rate);
  const double worst_se = std::max({r.thesis_gyro.scale_se[0], r.thesis_gyro.scale_se[1], r.thesis_gyro.scale_se[2]});
  r.gyro_scale_determinable = scale_determinable(worst_se);
  r.notes.push_back("accelerometer: the reported scale and misalignment are the least-squares T = I + S + M over all six "
                    "positions (eq. 20's convention: row = measured axis, column = true axis), the reported bias is eq. 22 "
                    "(second order in a placement tilt; the least-squares bias is first order in it)");
  // What noise alone would leave as the residual, against what is left.
  double se_sum = 0.0;
  for (const auto& se : r.accel.se) se_sum += (se[0] + se[1] + se[2]) / 18.0;
  if (r.least_squares_accel.residual_rms > 5.0 * se_sum) {
    char tilt[300];
    std::snprintf(tilt, sizeof tilt,
                  "accelerometer: the six positions disagree by %.3g m/s^2 rms, %.0fx what the noise explains: the box "
                  "was not square on a level table (a tilt of ~%.2f deg); the misalignment includes that tilt",
                  r.least_squares_accel.residual_rms, r.least_squares_accel.residual_rms / se_sum,
                  r.least_squares_accel.residual_rms / gravity * 180.0 / M_PI);
    r.notes.push_back(tilt);
  }
  r.notes.push_back("gyroscope: the reported bias is eq. 23 (each pair has its axis vertical, so the horizontal Earth rate "
                    "cancels; the six-position mean would keep it)");
  char buf[400];
  std::snprintf(buf, sizeof buf,
                "gyroscope scale and misalignment (eqs. 25/27) divide by w_e sin(psi) = %.3g rad/s: their standard error "
                "is up to %.3g, %s; eqs. 25/27 also ignore the horizontal Earth rate w_e cos(psi), which enters the "
                "misalignment of the horizontal axes",
                vertical_earth_rate, worst_se,
                r.gyro_scale_determinable ? "small enough to use"
                                          : "so they say nothing about the gyro: use the accelerometer's scale and "
                                            "misalignment for it (as the thesis did, sec. 5.2.2) or a rate table");
  r.notes.push_back(buf);
  return r;
}

ImuCalibrationResult calibrate_imu(const ImuCalibrationOptions& o, const CalibrationProgress& progress) {
  if (!(o.defect_factor > 1.0)) throw ConfigError("calib imu: --defect-factor must be > 1");
  ImuCalibrationResult r;
  if (!o.datasheet.empty()) r.datasheet = read_datasheet(o.datasheet);
  auto start = std::chrono::steady_clock::now();
  const ImuLog log = read_imu_log(o.static_log);
  r.read_seconds = seconds_since(start);
  r.log_file = log.file;
  r.warnings = log.warnings;
  check_long_enough(log, o.min_duration_s);
  r.samples = log.size();
  r.duration_s = log.duration_s();
  r.rate_hz = log.rate_hz();
  warn_about_gaps(log, r.rate_hz, r.warnings);

  start = std::chrono::steady_clock::now();
  for (std::size_t c = 0; c < 6; ++c) {
    ChannelNoise& ch = r.channels[c];
    ch.name = channel_names()[c];
    ch.curve = allan_deviation(log.channels[c], r.rate_hz, o.allan);
    ch.fit = fit_noise(ch.curve, o.fit);
    if (progress) progress("allan", c + 1, 6);
  }
  r.allan_seconds = seconds_since(start);
  r.defects = find_defects(r.channels, r.datasheet, o.defect_factor);

  r.model.rate_hz = r.rate_hz;
  choose_sensor(r, 0, r.model.gyroscope_noise_density, r.model.gyroscope_random_walk, r.model_notes);
  choose_sensor(r, 1, r.model.accelerometer_noise_density, r.model.accelerometer_random_walk, r.model_notes);

  if (!o.six_position_dir.empty()) {
    std::array<double, 6> drift{};
    for (std::size_t c = 0; c < 6; ++c) {
      const NoiseFit& f = r.channels[c].fit;
      drift[c] = f.random_walk.found ? f.random_walk.value : f.random_walk_bound;
    }
    const double vertical = o.earth_rate_radps * std::sin(o.latitude_deg * M_PI / 180.0);
    r.six_position = six_position_from_folder(o.six_position_dir, drift, o.gravity_mps2, vertical, r.warnings);
    if (progress) progress("six-position", 1, 1);
  }
  return r;
}

}  // namespace firebot::calib
