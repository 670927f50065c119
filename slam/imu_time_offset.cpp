#include "slam/imu_time_offset.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "slam/gyro_integral.h"
#include "slam/stereo_camera.h"

namespace firebot::slam {
namespace {

// Median over minimum cost of the search that counts as a clear minimum.
// Measured: pure noise (a body that never turns) gives 1.0-1.05; the
// simulated garage drives' vibration and first turns 1.24-1.32 with the
// minimum within 1 ms of the true offset (an ideal detector) or at the
// thermal lag below it (sec. note in README).
constexpr double kMinContrast = 1.15;

struct Interval {
  double t0 = 0, t1 = 0;       // camera clock [s]
  Eigen::Vector3d rotation;    // visual rotation vector in the body frame
};

// Sum of squared residuals with the best-fitting constant bias removed.
double cost(const std::vector<Interval>& intervals, const GyroIntegral& gyro, double offset_s, int& used) {
  Eigen::Vector3d weighted = Eigen::Vector3d::Zero();
  double squares = 0, dt2 = 0;
  used = 0;
  for (const Interval& iv : intervals) {
    if (!gyro.covers(iv.t0 + offset_s) || !gyro.covers(iv.t1 + offset_s)) continue;
    const Eigen::Vector3d r = iv.rotation - (gyro.at(iv.t1 + offset_s) - gyro.at(iv.t0 + offset_s));
    const double dt = iv.t1 - iv.t0;
    squares += r.squaredNorm();
    weighted += r * dt;
    dt2 += dt * dt;
    ++used;
  }
  if (used == 0 || dt2 <= 0) return std::numeric_limits<double>::infinity();
  return (squares - weighted.squaredNorm() / dt2) / used;
}

}  // namespace

TimeOffsetEstimate estimate_time_offset(const std::vector<VisualRotation>& frames, const std::vector<ImuSample>& imu,
                                        double centre_s, double half_width_s, double step_s) {
  TimeOffsetEstimate e;
  e.offset_s = centre_s;
  std::vector<Interval> intervals;
  Eigen::Vector3d mean_rate = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> rates;
  for (std::size_t k = 1; k < frames.size(); ++k) {
    const double t0 = ns_to_seconds(frames[k - 1].t_ns), t1 = ns_to_seconds(frames[k].t_ns);
    if (!(t1 > t0) || t1 - t0 > 0.25) continue;  // dropped frames: the small-rotation sum no longer holds
    Interval iv{t0, t1, log_so3(frames[k - 1].R_wb.transpose() * frames[k].R_wb)};
    rates.push_back(iv.rotation / (t1 - t0));
    mean_rate += rates.back();
    intervals.push_back(iv);
  }
  if (intervals.size() < 20) {
    e.reason = "too few tracked frame intervals (" + std::to_string(intervals.size()) + ", need 20)";
    return e;
  }
  mean_rate /= static_cast<double>(rates.size());
  double spread = 0;
  for (const auto& r : rates) spread += (r - mean_rate).squaredNorm();
  e.rotation_rms_rad_s = std::sqrt(spread / static_cast<double>(rates.size()));

  const GyroIntegral gyro(imu);
  const int steps = std::max(1, static_cast<int>(std::lround(half_width_s / step_s)));
  const int n = 2 * steps + 1;
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  // Coarse to fine: every 5th offset, then every offset around the best.
  std::vector<double> costs(static_cast<std::size_t>(n), nan);
  auto evaluate = [&](int i) {
    if (i < 0 || i >= n || !std::isnan(costs[static_cast<std::size_t>(i)])) return;
    int used = 0;
    double c = cost(intervals, gyro, centre_s + (i - steps) * step_s, used);
    if (used < static_cast<int>(intervals.size()) * 3 / 4) c = inf;
    costs[static_cast<std::size_t>(i)] = c;
  };
  auto best_so_far = [&] {
    int best = -1;
    for (int i = 0; i < n; ++i) {
      const double c = costs[static_cast<std::size_t>(i)];
      if (std::isfinite(c) && (best < 0 || c < costs[static_cast<std::size_t>(best)])) best = i;
    }
    return best;
  };
  constexpr int kCoarse = 5;
  for (int i = 0; i < n; i += kCoarse) evaluate(i);
  evaluate(n - 1);
  std::vector<double> finite;
  for (double c : costs)
    if (std::isfinite(c)) finite.push_back(c);
  int best = best_so_far();
  if (best < 0) {
    e.reason = "the IMU does not cover the tracked frames at any offset in the search";
    return e;
  }
  for (int i = best - kCoarse; i <= best + kCoarse; ++i) evaluate(i);
  best = best_so_far();
  evaluate(best - 1);
  evaluate(best + 1);
  std::nth_element(finite.begin(), finite.begin() + static_cast<std::ptrdiff_t>(finite.size() / 2), finite.end());
  const double median = finite[finite.size() / 2];
  const double c0 = costs[static_cast<std::size_t>(best)];
  e.contrast = c0 > 0 ? median / c0 : std::numeric_limits<double>::infinity();
  e.intervals = static_cast<int>(intervals.size());
  double refined = best;
  if (best > 0 && best + 1 < n && std::isfinite(costs[static_cast<std::size_t>(best - 1)]) &&
      std::isfinite(costs[static_cast<std::size_t>(best + 1)])) {
    const double a = costs[static_cast<std::size_t>(best - 1)], c = costs[static_cast<std::size_t>(best + 1)];
    const double curvature = a - 2 * c0 + c;
    if (curvature > 0) refined += 0.5 * (a - c) / curvature;
  }
  e.offset_s = centre_s + (refined - steps) * step_s;
  if (best == 0 || best == n - 1)
    e.reason = "the best offset lies on the edge of the search (widen imu.time_offset_search_s)";
  else if (e.contrast < kMinContrast)
    e.reason = "no clear minimum (the body has hardly turned: rotation rate spread " +
               std::to_string(e.rotation_rms_rad_s) + " rad/s)";
  else
    e.ok = true;
  return e;
}

}  // namespace firebot::slam
