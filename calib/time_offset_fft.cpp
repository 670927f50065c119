#include "calib/time_offset_fft.h"

#include <algorithm>
#include <cmath>
#include <opencv2/core.hpp>

#include "core/error.h"

namespace firebot::calib {
namespace {

// Spectra of a zero-padded row (CCS packed, cv::dft's real layout).
cv::Mat spectrum(const std::vector<double>& x, int size) {
  cv::Mat row = cv::Mat::zeros(1, size, CV_64F);
  std::copy(x.begin(), x.end(), row.ptr<double>());
  cv::Mat out;
  cv::dft(row, out);
  return out;
}

// c(k) = sum_t x(t) y(t + k) for every k from the spectra: IDFT(conj(X) Y).
// Index k >= 0 at k, negative k at size + k (the correlation is circular,
// and the padding to twice the length keeps the wanted lags apart).
std::vector<double> correlation(const cv::Mat& X, const cv::Mat& Y) {
  cv::Mat product, c;
  cv::mulSpectrums(Y, X, product, 0, /*conjB=*/true);
  cv::idft(product, c, cv::DFT_SCALE | cv::DFT_REAL_OUTPUT);
  return std::vector<double>(c.ptr<double>(), c.ptr<double>() + c.cols);
}

struct Masked {
  std::vector<double> mask, value, square;  // m, m x, m x^2 (mean removed)
  double count = 0;
};

Masked masked(const UniformSeries& s) {
  Masked m;
  const std::size_t n = s.values.size();
  double mean = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (s.valid[i]) {
      mean += s.values[i];
      ++m.count;
    }
  if (m.count > 0) mean /= m.count;
  // Removing the mean first keeps x^2 sums from cancelling digits.
  m.mask.resize(n);
  m.value.resize(n);
  m.square.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double w = s.valid[i] ? 1.0 : 0.0, x = s.valid[i] ? s.values[i] - mean : 0.0;
    m.mask[i] = w;
    m.value[i] = x;
    m.square[i] = x * x;
  }
  return m;
}

}  // namespace

double parabola_vertex(double left, double centre, double right) {
  const double curvature = left - 2 * centre + right;
  if (!(curvature < 0)) return 0.0;  // not a maximum: keep the sample
  return std::clamp(0.5 * (left - right) / curvature, -0.5, 0.5);
}

CorrelationPeak correlate_fft(const UniformSeries& a, const UniformSeries& b, double max_lag_s, double min_overlap,
                              double min_separation_s) {
  if (a.step_s != b.step_s || a.t0_s != b.t0_s || a.values.size() != b.values.size() ||
      a.valid.size() != a.values.size() || b.valid.size() != b.values.size() || !(a.step_s > 0))
    throw ConfigError("correlate_fft: both series must lie on one grid (same start, step and length)");
  CorrelationPeak peak;
  const int n = static_cast<int>(a.values.size());
  if (n < 3) return peak;
  const int size = cv::getOptimalDFTSize(2 * n);
  const int max_lag = std::min(n - 1, static_cast<int>(std::floor(max_lag_s / a.step_s)));
  const Masked ma = masked(a), mb = masked(b);
  const double need = min_overlap * std::min(ma.count, mb.count);
  const cv::Mat A1 = spectrum(ma.mask, size), A2 = spectrum(ma.value, size), A3 = spectrum(ma.square, size);
  const cv::Mat B1 = spectrum(mb.mask, size), B2 = spectrum(mb.value, size), B3 = spectrum(mb.square, size);
  const std::vector<double> N = correlation(A1, B1), Sa = correlation(A2, B1), Sb = correlation(A1, B2),
                            Saa = correlation(A3, B1), Sbb = correlation(A1, B3), Sab = correlation(A2, B2);
  // Pearson's coefficient over the samples both have at lag k.
  auto pearson = [&](int k, double& count) {
    const auto i = static_cast<std::size_t>(k >= 0 ? k : size + k);
    count = std::round(N[i]);
    if (count < std::max(3.0, need)) return std::nan("");
    const double va = Saa[i] - Sa[i] * Sa[i] / count, vb = Sbb[i] - Sb[i] * Sb[i] / count;
    if (!(va > 0) || !(vb > 0)) return std::nan("");
    return (Sab[i] - Sa[i] * Sb[i] / count) / std::sqrt(va * vb);
  };
  std::vector<double> r(static_cast<std::size_t>(2 * max_lag + 1));
  int best = -1;
  for (int k = -max_lag; k <= max_lag; ++k) {
    double count = 0;
    const auto j = static_cast<std::size_t>(k + max_lag);
    r[j] = pearson(k, count);
    peak.lags_s.push_back(k * a.step_s);
    peak.correlations.push_back(r[j]);
    if (std::isfinite(r[j]) && (best < 0 || r[j] > r[static_cast<std::size_t>(best)])) best = static_cast<int>(j);
  }
  if (best < 0) return peak;
  const auto at = [&](int j) { return r[static_cast<std::size_t>(j)]; };
  double count = 0;
  pearson(best - max_lag, count);
  peak.found = true;
  peak.correlation = at(best);
  peak.overlap = static_cast<int>(count);
  double refined = best - max_lag;
  if (best > 0 && best + 1 < static_cast<int>(r.size()) && std::isfinite(at(best - 1)) && std::isfinite(at(best + 1)))
    refined += parabola_vertex(at(best - 1), at(best), at(best + 1));
  peak.lag_samples = refined;
  peak.lag_s = refined * a.step_s;
  // The runner-up: interior local maxima far enough from the peak.
  const int separation = static_cast<int>(std::ceil(min_separation_s / a.step_s));
  for (int j = 1; j + 1 < static_cast<int>(r.size()); ++j) {
    if (std::abs(j - best) < separation || !std::isfinite(at(j))) continue;
    const bool local = !(at(j - 1) > at(j)) && !(at(j + 1) > at(j));
    if (local && at(j) > peak.second_correlation) peak.second_correlation = at(j);
  }
  return peak;
}

}  // namespace firebot::calib
