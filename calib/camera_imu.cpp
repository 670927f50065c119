#include "calib/camera_imu.h"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

#include "calib/procrustes.h"
#include "calib/rate_series.h"
#include "core/error.h"
#include "slam/gyro_integral.h"

namespace firebot::calib {
namespace {

std::string fixed(double v, int decimals) {
  char text[64];
  std::snprintf(text, sizeof text, "%.*f", decimals, v);
  return text;
}

// Steps 1-2: enough rates, about more than one axis.
void check_excitation(const CamImuResult& r, const CamImuOptions& o, const std::filesystem::path& where) {
  const Eigen::Vector3d& s = r.excitation;
  if (s[0] < o.min_rotation_rad_s)
    throw DataError(where, "too little rotation: the camera's rate has an RMS of " + fixed(s[0], 3) +
                               " rad/s along its strongest axis (need " + fixed(o.min_rotation_rad_s, 3) +
                               "): turn the rig about all three axes while recording");
  if (s[1] < o.min_axis_ratio * s[0] || s[1] < o.min_second_axis_rad_s)
    throw DataError(where, "rotation about one axis only (RMS rates " + fixed(s[0], 3) + ", " + fixed(s[1], 3) + ", " +
                               fixed(s[2], 3) + " rad/s along the principal axes): the rotation about that axis "
                               "cannot be determined; turn the rig about all three axes (yaw, pitch and roll)");
}

// The mean gyro over a still start. The IMU tells it (its noise is a
// fraction of a camera's rate noise): the leading samples that stay within
// still_rate of the first ten's mean, less the last 0.25 s, where the
// motion may already have begun below the threshold.
void still_start_bias(const std::vector<ImuSample>& imu, const CamImuOptions& o, CamImuResult& r) {
  constexpr std::size_t kFirst = 10;
  constexpr double kOnsetS = 0.25;
  if (imu.size() < 2 * kFirst) return;
  auto gyro = [&](std::size_t i) { return Eigen::Vector3d(imu[i].gyro[0], imu[i].gyro[1], imu[i].gyro[2]); };
  Eigen::Vector3d reference = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < kFirst; ++i) reference += gyro(i) / static_cast<double>(kFirst);
  std::size_t end = 0;
  while (end < imu.size() && (gyro(end) - reference).norm() < o.still_rate_rad_s) ++end;
  if (end == 0) return;
  const double t0 = ns_to_seconds(imu.front().t_ns), t_end = ns_to_seconds(imu[end - 1].t_ns);
  r.still_start_s = t_end - t0;
  if (t_end - kOnsetS - t0 < o.min_still_s) return;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  int n = 0;
  for (std::size_t i = 0; i < end && ns_to_seconds(imu[i].t_ns) <= t_end - kOnsetS; ++i, ++n) sum += gyro(i);
  r.still_bias = Eigen::Vector3d(sum / n);
}

// Step 3.
void time_offset(const CameraRates& rates, const slam::GyroIntegral& gyro, const Eigen::Vector3d& bias,
                 const CamImuOptions& o, const std::filesystem::path& where, CamImuResult& r) {
  Grid grid;
  grid.step_s = o.grid_step_s;
  grid.t0_s = rates.samples.front().mid_s() - o.max_offset_s - grid.step_s;
  const double end = rates.samples.back().mid_s() + o.max_offset_s + grid.step_s;
  grid.n = static_cast<int>(std::ceil((end - grid.t0_s) / grid.step_s)) + 1;
  const UniformSeries camera = camera_rate_norms(rates.samples, grid, 1.5 * rates.frame_period_s);
  const UniformSeries imu = imu_rate_norms(gyro, bias, grid, rates.median_dt_s);
  r.peak = correlate_fft(camera, imu, o.max_offset_s);
  if (!r.peak.found)
    throw DataError(where, "no time offset within +-" + fixed(o.max_offset_s, 3) +
                               " s: the IMU's samples do not overlap the tracked frames enough");
  if (r.peak.correlation < o.min_correlation)
    throw DataError(where, "flat correlation of |omega| between camera and IMU (peak " + fixed(r.peak.correlation, 3) +
                               ", need " + fixed(o.min_correlation, 2) +
                               "): too little or too uniform rotation, or the IMU is not the rig's");
  if (r.peak.correlation - r.peak.second_correlation < o.min_peak_margin)
    throw DataError(where, "ambiguous time offset: two alignments of |omega| fit almost equally (correlation " +
                               fixed(r.peak.correlation, 3) + " and " + fixed(r.peak.second_correlation, 3) +
                               "): the motion is too regular; vary the speed and the axes of the turns");
  if (std::abs(r.peak.lag_s) > o.max_offset_s - 2 * grid.step_s)
    throw DataError(where, "the best time offset lies on the edge of the search (+-" + fixed(o.max_offset_s, 3) +
                               " s): widen it (--max-offset)");
  r.offset_s = r.peak.lag_s;
}

struct Pairs {
  std::vector<Eigen::Vector3d> camera, imu;
  std::vector<double> t;
};

// Step 4's input: each camera interval and the IMU's mean rate over it, shifted by the offset.
Pairs synchronised_pairs(const CameraRates& rates, const slam::GyroIntegral& gyro, const Eigen::Vector3d& bias,
                         double offset_s) {
  Pairs p;
  for (const RateSample& s : rates.samples) {
    Eigen::Vector3d w;
    if (!imu_mean_rate(gyro, s.t0_s + offset_s, s.t1_s + offset_s, w)) continue;
    p.camera.push_back(s.omega);
    p.imu.push_back(w - bias);
    p.t.push_back(s.mid_s());
  }
  return p;
}

std::vector<Eigen::Vector3d> residuals(const Pairs& p, const ProcrustesWithBias& fit) {
  std::vector<Eigen::Vector3d> e;
  e.reserve(p.camera.size());
  for (std::size_t i = 0; i < p.camera.size(); ++i) e.push_back(p.camera[i] - fit.rotation.R * (p.imu[i] - fit.bias));
  return e;
}

// Step 4: eqs. 34-35 with the bias, then again without the outliers.
void rotation(Pairs p, const Eigen::Vector3d& bias0, const CamImuOptions& o, const std::filesystem::path& where,
              CamImuResult& r) {
  if (static_cast<int>(p.camera.size()) < o.min_frames)
    throw DataError(where, "only " + std::to_string(p.camera.size()) + " camera intervals have IMU samples at the offset (need " +
                               std::to_string(o.min_frames) + ")");
  ProcrustesWithBias fit = procrustes_rotation_with_bias(p.camera, p.imu);
  std::vector<double> norms;
  for (const auto& e : residuals(p, fit)) norms.push_back(e.norm());
  std::vector<double> sorted = norms;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2), sorted.end());
  const double limit = o.outlier_factor * sorted[sorted.size() / 2];
  Pairs kept;
  for (std::size_t i = 0; i < norms.size(); ++i)
    if (!(norms[i] > limit)) {
      kept.camera.push_back(p.camera[i]);
      kept.imu.push_back(p.imu[i]);
      kept.t.push_back(p.t[i]);
    }
  r.outliers = static_cast<int>(p.camera.size() - kept.camera.size());
  if (r.outliers > 0 && kept.camera.size() >= 2) {
    p = std::move(kept);
    fit = procrustes_rotation_with_bias(p.camera, p.imu);
  }
  r.R_cam_imu = fit.rotation.R;
  r.reflection_prevented = fit.rotation.reflection_prevented;
  r.fitted_bias = bias0 + fit.bias;
  r.pairs = static_cast<int>(p.camera.size());
  Eigen::Vector3d squares = Eigen::Vector3d::Zero();
  double rate2 = 0;
  const std::vector<Eigen::Vector3d> e = residuals(p, fit);
  for (std::size_t i = 0; i < e.size(); ++i) {
    squares += e[i].cwiseAbs2();
    rate2 += p.camera[i].squaredNorm();
    r.t_s.push_back(p.t[i]);
    r.omega_cam.push_back(p.camera[i]);
    r.omega_imu_rotated.push_back(fit.rotation.R * (p.imu[i] - fit.bias));
  }
  const double n = static_cast<double>(e.size());
  r.residual_rms_axis = (squares / n).cwiseSqrt();
  r.residual_rms_rad_s = std::sqrt(squares.sum() / n);
  r.rate_rms_rad_s = std::sqrt(rate2 / n);
}

// Step 5: the SLAM's estimator on the longest segment (one world frame),
// with the body orientation R_wb = R_wc R_cam_imu, around the FFT's offset.
// It compares whole rotations on all three axes, where the FFT sees only
// |omega| (whose noise rectifies: |omega + noise| > |omega| on average), so
// where it finds a clear minimum near the FFT's it refines the offset;
// otherwise the FFT's stays, with a warning.
bool refine_offset(const std::vector<CameraOrientation>& camera, const std::vector<ImuSample>& imu,
                   const CamImuOptions& o, CamImuResult& r) {
  std::map<int, int> length;
  for (const CameraOrientation& c : camera) ++length[c.segment];
  const auto longest =
      std::max_element(length.begin(), length.end(), [](const auto& a, const auto& b) { return a.second < b.second; });
  std::vector<slam::VisualRotation> frames;
  for (const CameraOrientation& c : camera)
    if (c.segment == longest->first) frames.push_back({c.t_ns, c.R_wc * r.R_cam_imu});
  // +-0.15 s: the estimator's contrast (median over minimum cost) needs
  // offsets far enough off to be clearly worse.
  r.check = slam::estimate_time_offset(frames, imu, r.peak.lag_s, 0.15, 0.001);
  if (!r.check.ok) {
    r.warnings.push_back("the offset stays the FFT's: the SLAM's estimator (integrated gyro vs visual rotation) "
                         "found no clear minimum: " + r.check.reason);
    return false;
  }
  if (std::abs(r.check.offset_s - r.peak.lag_s) > o.max_refinement_s) {
    r.warnings.push_back("the offset stays the FFT's: the SLAM's estimator finds " + fixed(r.check.offset_s * 1e3, 1) +
                         " ms, more than " + fixed(o.max_refinement_s * 1e3, 0) + " ms from |omega|'s " +
                         fixed(r.peak.lag_s * 1e3, 1) + " ms");
    return false;
  }
  r.offset_s = r.check.offset_s;
  return true;
}

Json vec(const Eigen::Vector3d& v) { return Json::array({v[0], v[1], v[2]}); }

// The pairs the rotation was fitted on: camera time (s from the first), camera rate, rotated IMU rate.
Json synchronised_json(const CamImuResult& r) {
  Json t = Json::array(), c = Json::array(), b = Json::array();
  for (std::size_t i = 0; i < r.t_s.size(); ++i) {
    t.push_back(r.t_s[i] - r.t_s.front());
    c.push_back(vec(r.omega_cam[i]));
    b.push_back(vec(r.omega_imu_rotated[i]));
  }
  return {{"t_s", t}, {"omega_cam_rad_s", c}, {"omega_imu_rotated_rad_s", b}};
}

}  // namespace

CamImuResult calibrate_camera_imu(const std::vector<CameraOrientation>& camera, const std::vector<ImuSample>& imu,
                                  const CamImuOptions& o, const std::filesystem::path& where) {
  CamImuResult r;
  r.tracked = static_cast<int>(camera.size());
  r.imu_samples = static_cast<int>(imu.size());
  if (imu.size() < 2)
    throw DataError(where, "no IMU samples (mav0/imu0/data.csv): the camera-IMU calibration compares the camera's "
                           "rotation with the gyroscope's");
  const CameraRates rates = camera_rates(camera, o.rate_window_frames);
  r.rate_samples = static_cast<int>(rates.samples.size());
  r.rejected_rates = rates.rejected;
  r.frame_period_s = rates.frame_period_s;
  r.rate_interval_s = rates.median_dt_s;
  if (r.rate_samples < o.min_frames)
    throw DataError(where, "too few frames: " + std::to_string(r.rate_samples) +
                               " intervals between consecutive tracked frames (need " + std::to_string(o.min_frames) +
                               "); record longer, or a scene the stereo tracking can follow (textured and warm)");
  std::vector<Eigen::Vector3d> omegas;
  for (const RateSample& s : rates.samples) omegas.push_back(s.omega);
  r.excitation = excitation(omegas);
  check_excitation(r, o, where);
  if (r.excitation[2] < o.warn_axis_ratio * r.excitation[0])
    r.warnings.push_back("the third axis is hardly excited (RMS rates " + fixed(r.excitation[0], 3) + ", " +
                         fixed(r.excitation[1], 3) + ", " + fixed(r.excitation[2], 3) +
                         " rad/s): the rotation is determined by two axes, but turn about all three for a better one");

  still_start_bias(imu, o, r);
  const Eigen::Vector3d bias0 = r.still_bias.value_or(Eigen::Vector3d::Zero());
  if (!r.still_bias)
    r.warnings.push_back("no still start (" + fixed(r.still_start_s, 2) +
                         " s): the gyro bias is only the constant fitted with the rotation");
  const slam::GyroIntegral gyro(imu);
  time_offset(rates, gyro, bias0, o, where, r);
  rotation(synchronised_pairs(rates, gyro, bias0, r.offset_s), bias0, o, where, r);
  // The rotation again at the refined offset (the fit is cheap; the pairs change with the shift).
  r.offset_refined = refine_offset(camera, imu, o, r);
  if (r.offset_refined) {
    r.t_s.clear();
    r.omega_cam.clear();
    r.omega_imu_rotated.clear();
    rotation(synchronised_pairs(rates, gyro, bias0, r.offset_s), bias0, o, where, r);
  }
  if (r.reflection_prevented)
    r.warnings.push_back("the rates' best orthogonal fit was a reflection (eq. 35 turned it into a rotation): check "
                         "that the IMU's axes are right-handed and the data is the rig's");
  return r;
}

Json to_json(const CamImuResult& r) {
  Json R = Json::array();
  for (int i = 0; i < 3; ++i) R.push_back(Json::array({r.R_cam_imu(i, 0), r.R_cam_imu(i, 1), r.R_cam_imu(i, 2)}));
  const Eigen::Vector3d& s = r.excitation;
  Json check = {{"ok", r.check.ok},
                {"offset_s", r.check.offset_s},
                {"contrast", r.check.contrast},
                {"intervals", r.check.intervals},
                {"reason", r.check.reason}};
  return {
      {"input",
       {{"frames", r.frames},
        {"tracked_frames", r.tracked},
        {"rate_intervals", r.rate_samples},
        {"rejected_intervals", r.rejected_rates},
        {"frame_period_s", r.frame_period_s},
        {"rate_interval_s", r.rate_interval_s},
        {"imu_samples", r.imu_samples}}},
      {"gyro_bias",
       {{"still_start_s", r.still_start_s},
        {"still_start_mean_rad_s", r.still_bias ? vec(*r.still_bias) : Json()},
        {"removed_rad_s", vec(r.fitted_bias)}}},
      {"excitation",
       {{"rms_rate_principal_axes_rad_s", vec(s)},
        {"axis_ratios", Json::array({s[0] > 0 ? s[1] / s[0] : 0.0, s[0] > 0 ? s[2] / s[0] : 0.0})}}},
      {"time_offset",
       {{"offset_s", r.offset_s},
        {"offset_fft_s", r.peak.lag_s},
        {"refined_by_slam_estimator", r.offset_refined},
        {"meaning", "IMU stamp - camera stamp of one instant (positive: the IMU lags); the image content's, which a "
                    "microbolometer delays by about its thermal time constant; what slam imu.time_offset_s takes"},
        {"method", "normalised cross-correlation of |omega| (FFT), parabola through the peak; then, with the "
                   "rotation known, the SLAM's estimator (integrated gyro vs visual rotation, 1 ms grid, parabola) "
                   "within max_refinement_s of it"},
        {"correlation", r.peak.correlation},
        {"second_correlation", r.peak.second_correlation},
        {"overlap_samples", r.peak.overlap},
        {"lag_samples", r.peak.lag_samples},
        {"slam_estimator", check},
        {"curve", {{"lags_s", r.peak.lags_s}, {"correlation", r.peak.correlations}}}}},
      {"rotation",
       {{"R_cam0_imu", R},
        {"meaning", "p_cam0 = R_cam0_imu p_imu (the IMU's axes in cam0's, eq. 52's cRb)"},
        {"determinant", r.R_cam_imu.determinant()},
        {"reflection_prevented", r.reflection_prevented},
        {"pairs", r.pairs},
        {"outliers_dropped", r.outliers},
        {"residual_rms_rad_s", r.residual_rms_rad_s},
        {"residual_rms_axis_rad_s", vec(r.residual_rms_axis)},
        {"camera_rate_rms_rad_s", r.rate_rms_rad_s}}},
      {"synchronised", synchronised_json(r)},
      {"warnings", r.warnings}};
}

}  // namespace firebot::calib
