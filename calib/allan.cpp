#include "calib/allan.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>

namespace firebot::calib {
namespace {

// Log-spaced distinct cluster sizes 1 .. m_max.
std::vector<std::size_t> cluster_sizes(std::size_t m_max, int per_decade) {
  std::vector<std::size_t> sizes;
  for (int i = 0;; ++i) {
    const auto m = static_cast<std::size_t>(std::llround(std::pow(10.0, static_cast<double>(i) / per_decade)));
    if (m > m_max) break;
    if (sizes.empty() || m != sizes.back()) sizes.push_back(m);
  }
  return sizes;
}

// θ_k = τ0 Σ_{j<k} (y_j - mean): the mean is taken out first so that the
// sums of hours of 9.81 m/s² keep the precision of the noise.
std::vector<double> integrated(const std::vector<double>& y, double tau0) {
  const double mean = std::accumulate(y.begin(), y.end(), 0.0) / static_cast<double>(y.size());
  std::vector<double> theta(y.size() + 1, 0.0);
  for (std::size_t k = 0; k < y.size(); ++k) theta[k + 1] = theta[k] + (y[k] - mean) * tau0;
  return theta;
}

double allan_variance(const std::vector<double>& theta, std::size_t m, double tau) {
  const std::size_t n = theta.size() - 1;
  const std::size_t terms = n - 2 * m + 1;
  double sum = 0.0;
  for (std::size_t k = 0; k < terms; ++k) {
    const double d = theta[k + 2 * m] - 2.0 * theta[k + m] + theta[k];
    sum += d * d;
  }
  return sum / (2.0 * tau * tau * static_cast<double>(terms));
}

// The longest run of indices in [from, to) whose slope is within tol of target.
std::pair<std::size_t, std::size_t> longest_run(const std::vector<double>& slopes, std::size_t from, double target,
                                                double tol) {
  std::size_t best_begin = 0, best_len = 0, begin = from;
  for (std::size_t i = from; i <= slopes.size(); ++i) {
    const bool in = i < slopes.size() && std::abs(slopes[i] - target) <= tol;
    if (in) continue;
    if (i - begin > best_len) {
      best_len = i - begin;
      best_begin = begin;
    }
    begin = i + 1;
  }
  return {best_begin, best_begin + best_len};
}

// log σ = log c + slope log τ over [begin, end), c by weighted least squares
// with the slope fixed; the weight of a point is its number of independent
// clusters (N/m), as its relative spread goes with 1/√(N/m).
double fixed_slope_intercept(const AllanCurve& c, std::size_t begin, std::size_t end, double slope) {
  double sw = 0.0, s = 0.0;
  for (std::size_t i = begin; i < end; ++i) {
    const double w = static_cast<double>(c.samples) / static_cast<double>(c.cluster[i]);
    s += w * (std::log(c.adev[i]) - slope * std::log(c.tau[i]));
    sw += w;
  }
  return std::exp(s / sw);
}

SlopeFit fit_region(const AllanCurve& c, std::pair<std::size_t, std::size_t> run, double slope, double at_tau,
                    int min_points) {
  SlopeFit f;
  if (static_cast<int>(run.second - run.first) < min_points) return f;
  f.found = true;
  f.tau_from = c.tau[run.first];
  f.tau_to = c.tau[run.second - 1];
  f.points = static_cast<int>(run.second - run.first);
  f.value = fixed_slope_intercept(c, run.first, run.second, slope) * std::pow(at_tau, slope);
  return f;
}

// Least-squares slope of log σ against log τ over [begin, end).
double free_slope(const AllanCurve& c, std::size_t begin, std::size_t end) {
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  const auto n = static_cast<double>(end - begin);
  for (std::size_t i = begin; i < end; ++i) {
    const double x = std::log(c.tau[i]), y = std::log(c.adev[i]);
    sx += x;
    sy += y;
    sxx += x * x;
    sxy += x * y;
  }
  return (n * sxy - sx * sy) / (n * sxx - sx * sx);
}

std::pair<std::size_t, std::size_t> random_walk_run(const AllanCurve& c, std::size_t lowest, double white_density,
                                                    const FitOptions& o) {
  const std::size_t end = c.tau.size();
  std::size_t begin = lowest;
  while (begin < end && white_density * white_density / c.tau[begin] > 0.1 * c.adev[begin] * c.adev[begin]) ++begin;
  const auto min_points = static_cast<std::size_t>(std::max(2, o.min_points));
  if (end - begin < min_points || std::abs(free_slope(c, begin, end) - 0.5) > 2.0 * o.slope_tolerance) return {0, 0};
  return {begin, end};
}

}  // namespace

double SlopeFit::line_at(double tau, double slope) const {
  // value is the line at τ = 1 (slope -½) or τ = 3 (slope +½).
  const double at = slope < 0 ? 1.0 : 3.0;
  return value * std::pow(tau / at, slope);
}

AllanCurve allan_deviation(const std::vector<double>& y, double rate_hz, const AllanOptions& options) {
  AllanCurve curve;
  curve.samples = y.size();
  if (y.size() < 4 || !(rate_hz > 0)) return curve;
  const double tau0 = 1.0 / rate_hz;
  const std::vector<double> theta = integrated(y, tau0);
  const auto by_fraction = static_cast<std::size_t>(options.max_tau_fraction * static_cast<double>(y.size()));
  const std::size_t m_max = std::clamp<std::size_t>(by_fraction, 1, (y.size() - 1) / 2);
  for (const std::size_t m : cluster_sizes(m_max, options.points_per_decade)) {
    const double tau = static_cast<double>(m) * tau0;
    curve.tau.push_back(tau);
    curve.adev.push_back(std::sqrt(allan_variance(theta, m, tau)));
    curve.cluster.push_back(m);
  }
  return curve;
}

std::vector<double> local_slopes(const AllanCurve& c, int half_width) {
  const std::size_t n = c.tau.size();
  std::vector<double> slopes(n, 0.0);
  if (n < 2) return slopes;
  const auto h = static_cast<std::size_t>(std::max(1, half_width));
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t a = i >= h ? i - h : 0, b = std::min(n - 1, i + h);
    const std::size_t lo = a == b ? (a > 0 ? a - 1 : a) : a, hi = a == b ? std::min(n - 1, b + 1) : b;
    slopes[i] = (std::log(c.adev[hi]) - std::log(c.adev[lo])) / (std::log(c.tau[hi]) - std::log(c.tau[lo]));
  }
  return slopes;
}

NoiseFit fit_noise(const AllanCurve& c, const FitOptions& options) {
  NoiseFit fit;
  if (c.tau.size() < 2) {
    fit.note = "too few cluster sizes for an Allan curve";
    return fit;
  }
  const std::vector<double> slopes = local_slopes(c, options.half_width);
  const auto lowest = static_cast<std::size_t>(std::min_element(c.adev.begin(), c.adev.end()) - c.adev.begin());
  fit.minimum_adev = c.adev[lowest];
  fit.minimum_tau = c.tau[lowest];

  fit.white = fit_region(c, longest_run(slopes, 0, -0.5, options.slope_tolerance), -0.5, 1.0, options.min_points);
  // The +½ slope lies beyond the curve's minimum. Its long clusters are too
  // noisy for point-to-point slopes, so the range is found from levels:
  // from the first cluster past the minimum where the fitted white noise is
  // at most a tenth of the variance (local slope ≥ 0.41 for white + random
  // walk) to the end, accepted when the range's own fitted slope is within
  // twice the tolerance of +½ (a flat bias-instability stretch of a real
  // IMU is refused: no K then, only the bound).
  if (fit.white.found)
    fit.random_walk = fit_region(c, random_walk_run(c, lowest, fit.white.value, options), 0.5, 3.0, options.min_points);

  // σ² = N²/τ + K²τ/3 + ... ≥ K²τ/3 at every τ: an upper bound on K. Each
  // point is raised by three times its relative scatter (about 1/√(N/m)),
  // else the noisiest long clusters would give a "bound" below the true K
  // (with twice, a 4 h log of table 2's gyro gave 1.39e-6 for a true 1.54e-6).
  fit.random_walk_bound = HUGE_VAL;
  for (std::size_t i = 0; i < c.tau.size(); ++i) {
    const double clusters = static_cast<double>(c.samples) / static_cast<double>(c.cluster[i]);
    const double bound = c.adev[i] * std::sqrt(3.0 / c.tau[i]) * (1.0 + 3.0 / std::sqrt(clusters));
    if (bound < fit.random_walk_bound) {
      fit.random_walk_bound = bound;
      fit.bound_tau = c.tau[i];
    }
  }
  if (!fit.white.found)
    fit.note = "no -1/2 slope found: no white-noise region (quantisation or filtering dominates short clusters?)";
  if (!fit.random_walk.found) {
    if (!fit.note.empty()) fit.note += "; ";
    char buf[400];
    std::snprintf(buf, sizeof buf,
                  "no clear +1/2 slope up to tau = %.4g s (past the minimum at %.4g s the curve does not rise as "
                  "sqrt(tau)): the log is too short for this axis's rate random walk; record at least ~%.0f min "
                  "(a decade past the minimum in a quarter of the log); K is only bounded",
                  c.tau.back(), fit.minimum_tau, std::ceil(fit.minimum_tau * 40.0 / 60.0));
    fit.note += buf;
  }
  return fit;
}

std::vector<DefectFinding> find_defects(const std::array<ChannelNoise, 6>& channels,
                                        const std::optional<std::array<SensorSpec, 2>>& specs, double factor) {
  std::vector<DefectFinding> found;
  auto ratio_text = [](double v, double ref) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.3g (%.1fx %.3g)", v, v / ref, ref);
    return std::string(buf);
  };
  for (std::size_t sensor = 0; sensor < 2; ++sensor) {
    const std::size_t base = 3 * sensor;
    for (std::size_t a = 0; a < 3; ++a) {
      const ChannelNoise& ch = channels[base + a];
      std::vector<std::string> reasons;
      // Median of the other two axes = their mean.
      auto others = [&](auto get) { return 0.5 * (get(channels[base + (a + 1) % 3]) + get(channels[base + (a + 2) % 3])); };
      const auto n_of = [](const ChannelNoise& c) { return c.fit.white.value; };
      const auto k_of = [](const ChannelNoise& c) { return c.fit.random_walk.value; };
      const bool all_n = std::all_of(channels.begin() + base, channels.begin() + base + 3,
                                     [](const ChannelNoise& c) { return c.fit.white.found; });
      const bool all_k = std::all_of(channels.begin() + base, channels.begin() + base + 3,
                                     [](const ChannelNoise& c) { return c.fit.random_walk.found; });
      if (all_n && n_of(ch) > factor * others(n_of))
        reasons.push_back("noise density " + ratio_text(n_of(ch), others(n_of)) + " of the other axes' median");
      if (all_k && k_of(ch) > factor * others(k_of))
        reasons.push_back("random walk " + ratio_text(k_of(ch), others(k_of)) + " of the other axes' median");
      if (specs) {
        const SensorSpec& s = (*specs)[sensor];
        if (ch.fit.white.found && s.noise_density > 0 && n_of(ch) > factor * s.noise_density)
          reasons.push_back("noise density " + ratio_text(n_of(ch), s.noise_density) + " of the datasheet");
        if (ch.fit.random_walk.found && s.random_walk > 0 && k_of(ch) > factor * s.random_walk)
          reasons.push_back("random walk " + ratio_text(k_of(ch), s.random_walk) + " of the datasheet");
      }
      if (reasons.empty()) continue;
      std::string reason = ch.name + ":";
      for (std::size_t i = 0; i < reasons.size(); ++i) reason += (i ? "; " : " ") + reasons[i];
      char limit[64];
      std::snprintf(limit, sizeof limit, " (limit %gx: defective?)", factor);
      found.push_back({base + a, reason + limit});
    }
  }
  return found;
}

}  // namespace firebot::calib
