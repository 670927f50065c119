#pragma once
// The time offset between two sensors from one signal both see (thesis sec.
// 4.1.5: |omega| of the camera and of the IMU, whose norms agree whatever
// the rotation between them): the lag that maximises their normalised
// cross-correlation, computed for every lag at once with FFTs (cv::dft), then
// refined below one sample by a parabola through the peak and its
// neighbours.
//
// The correlation is masked (Padfield's normalised cross-correlation): a
// sample can be missing (a frame lost by tracking, an FFC freeze), and at
// each lag the Pearson coefficient is taken over the samples both signals
// have there, so gaps and the ends neither add nor remove correlation.

#include <cstdint>
#include <vector>

namespace firebot::calib {

// Samples on a uniform grid t_i = t0_s + i * step_s; valid[i] == 0: missing.
struct UniformSeries {
  double t0_s = 0;
  double step_s = 0;
  std::vector<double> values;
  std::vector<std::uint8_t> valid;
};

struct CorrelationPeak {
  bool found = false;
  double lag_s = 0;        // b(t) = a(t - lag_s): b lags a by lag_s (refined)
  double lag_samples = 0;  // the same in grid steps
  double correlation = 0;  // Pearson coefficient at the best whole lag (1: identical shape)
  // The best other local maximum at least min_separation_s from the peak:
  // close to `correlation` means another alignment fits almost as well
  // (motion too regular, e.g. one periodic swing). -1 when there is none.
  double second_correlation = -1;
  int overlap = 0;         // samples both have at the best lag
  // The curve over the lags searched, for plots and the JSON.
  std::vector<double> lags_s, correlations;
};

// a and b on the same grid (t0_s and step_s equal; ConfigError otherwise).
// Lags within +-max_lag_s are searched, each needing at least min_overlap
// of the samples of the sparser signal in common (lags with fewer are not
// searched). found is false when no lag qualifies or a signal is constant.
CorrelationPeak correlate_fft(const UniformSeries& a, const UniformSeries& b, double max_lag_s,
                              double min_overlap = 0.5, double min_separation_s = 0.25);

// Sub-sample position of a maximum at index 0 from the values at -1, 0, +1:
// the vertex of the parabola through them, within [-0.5, 0.5].
double parabola_vertex(double left, double centre, double right);

}  // namespace firebot::calib
