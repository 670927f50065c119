#include "calib/rate_series.h"

#include <algorithm>
#include <cmath>

#include "calib/angular_rate.h"

namespace firebot::calib {

namespace {
double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}
}  // namespace

CameraRates camera_rates(const std::vector<CameraOrientation>& orientations, int window, double max_step_s) {
  CameraRates rates;
  window = std::max(1, window);
  std::vector<double> dts, steps;
  // run: how many steps of one segment, each short enough, end at k.
  int run = 0;
  for (std::size_t k = 1; k < orientations.size(); ++k) {
    const CameraOrientation &a = orientations[k - 1], &b = orientations[k];
    const double step = ns_to_seconds(b.t_ns) - ns_to_seconds(a.t_ns);
    run = a.segment == b.segment && step > 0 && step <= max_step_s ? run + 1 : 0;
    if (run < window) continue;
    const CameraOrientation& first = orientations[k - static_cast<std::size_t>(window)];
    const double t0 = ns_to_seconds(first.t_ns), t1 = ns_to_seconds(b.t_ns);
    const auto omega = camera_rate(first.R_wc, b.R_wc, t1 - t0);
    if (!omega) {
      ++rates.rejected;
      continue;
    }
    if (!rates.samples.empty()) steps.push_back(0.5 * (t0 + t1) - rates.samples.back().mid_s());
    rates.samples.push_back({t0, t1, *omega});
    dts.push_back(t1 - t0);
  }
  rates.median_dt_s = median(dts);
  rates.frame_period_s = median(steps);
  return rates;
}

UniformSeries camera_rate_norms(const std::vector<RateSample>& samples, const Grid& grid, double max_gap_s) {
  UniformSeries s;
  s.t0_s = grid.t0_s;
  s.step_s = grid.step_s;
  s.values.assign(static_cast<std::size_t>(grid.n), 0.0);
  s.valid.assign(static_cast<std::size_t>(grid.n), 0);
  for (std::size_t k = 1; k < samples.size(); ++k) {
    const double ta = samples[k - 1].mid_s(), tb = samples[k].mid_s();
    if (!(tb > ta) || tb - ta > max_gap_s) continue;
    const double na = samples[k - 1].omega.norm(), nb = samples[k].omega.norm();
    // Grid points in [ta, tb).
    const int first = std::max(0, static_cast<int>(std::ceil((ta - grid.t0_s) / grid.step_s)));
    for (int i = first; i < grid.n && grid.t(i) < tb; ++i) {
      const double u = (grid.t(i) - ta) / (tb - ta);
      s.values[static_cast<std::size_t>(i)] = na + u * (nb - na);
      s.valid[static_cast<std::size_t>(i)] = 1;
    }
  }
  return s;
}

bool imu_mean_rate(const slam::GyroIntegral& gyro, double t0_s, double t1_s, Eigen::Vector3d& rate) {
  if (!(t1_s > t0_s) || !gyro.covers(t0_s) || !gyro.covers(t1_s)) return false;
  rate = (gyro.at(t1_s) - gyro.at(t0_s)) / (t1_s - t0_s);
  return true;
}

UniformSeries imu_rate_norms(const slam::GyroIntegral& gyro, const Eigen::Vector3d& bias, const Grid& grid,
                             double window_s) {
  UniformSeries s;
  s.t0_s = grid.t0_s;
  s.step_s = grid.step_s;
  s.values.assign(static_cast<std::size_t>(grid.n), 0.0);
  s.valid.assign(static_cast<std::size_t>(grid.n), 0);
  for (int i = 0; i < grid.n; ++i) {
    Eigen::Vector3d rate;
    if (!imu_mean_rate(gyro, grid.t(i) - 0.5 * window_s, grid.t(i) + 0.5 * window_s, rate)) continue;
    s.values[static_cast<std::size_t>(i)] = (rate - bias).norm();
    s.valid[static_cast<std::size_t>(i)] = 1;
  }
  return s;
}

}  // namespace firebot::calib
