#include "bench/image_statistics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "core/error.h"

namespace firebot {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr int kWindow = 9;  // column/row noise high-pass
constexpr int kHalf = kWindow / 2;

// Savitzky-Golay weights of a quadratic fit over kWindow samples (the fitted
// value at the centre): c_k = (3(3m^2 + 3m - 1) - 15k^2) / ((2m + 1)(4m^2 + 4m - 3)),
// m = kHalf. They keep polynomials up to cubic, so a smooth scene's curvature
// leaves no residual; for an offset of one column alone the residual keeps
// 1 - c_0 of its variance (c_0 = 59/231 for 9 samples).
cv::Mat savitzky_golay_row() {
  cv::Mat kernel(1, kWindow, CV_64F);
  const double m = kHalf;
  for (int k = -kHalf; k <= kHalf; ++k)
    kernel.at<double>(0, k + kHalf) =
        (3 * (3 * m * m + 3 * m - 1) - 15.0 * k * k) / ((2 * m + 1) * (4 * m * m + 4 * m - 3));
  return kernel;
}

void check_single_channel(const cv::Mat& image, const char* what) {
  if (image.empty() || image.channels() != 1)
    throw Error(std::string(what) + ": needs a non-empty single-channel image");
}

cv::Mat usable_mask(const cv::Mat& mask, cv::Size size) {
  if (mask.empty()) return cv::Mat(size, CV_8UC1, cv::Scalar(255));
  if (mask.size() != size || mask.type() != CV_8UC1)
    throw Error("image statistics: the mask must be CV_8UC1 of the image's size");
  return mask;
}

cv::Mat to_double(const cv::Mat& image) {
  cv::Mat out;
  image.convertTo(out, CV_64F);
  return out;
}

bool is_integer_depth(int depth) {
  return depth == CV_8U || depth == CV_8S || depth == CV_16U || depth == CV_16S || depth == CV_32S;
}

// Linear interpolation between order statistics (R type 7); sorts `values`.
double percentile(std::vector<double>& values, double p) {
  if (values.empty()) return kNaN;
  std::sort(values.begin(), values.end());
  const double pos = p / 100.0 * static_cast<double>(values.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, values.size() - 1);
  return values[lo] + (pos - static_cast<double>(lo)) * (values[hi] - values[lo]);
}

double median(std::vector<double> values) {
  if (values.empty()) return kNaN;
  const std::size_t mid = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(mid), values.end());
  return values[mid];
}

// Median of non-negative integer values, each value k read as spread evenly
// over [k - 0.5, k + 0.5] (0 over [0, 0.5], where |d| = 0 sits).
double grouped_median(std::vector<double> values) {
  if (values.empty()) return kNaN;
  const std::size_t mid = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(mid), values.end());
  const double m = values[mid];
  std::size_t below = 0, equal = 0;
  for (double v : values) {
    below += v < m;
    equal += v == m;
  }
  const double lo = m > 0 ? m - 0.5 : 0.0;
  const double hi = m + 0.5;
  const double share =
      (0.5 * static_cast<double>(values.size()) - static_cast<double>(below)) / static_cast<double>(equal);
  return lo + std::clamp(share, 0.0, 1.0) * (hi - lo);
}

// Mean of the middle half: as robust as the median to edges that cross a
// column in a quarter of its rows, but, unlike the median of 8-bit values,
// linear in offsets below one grey level (the scene and the noise dither them).
double interquartile_mean(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  const std::size_t lo = values.size() / 4, hi = values.size() - values.size() / 4;
  double sum = 0.0;
  for (std::size_t i = lo; i < hi; ++i) sum += values[i];
  return sum / static_cast<double>(hi - lo);
}

double stddev(const std::vector<double>& values) {
  if (values.size() < 2) return kNaN;
  double mean = 0.0;
  for (double v : values) mean += v;
  mean /= static_cast<double>(values.size());
  double ss = 0.0;
  for (double v : values) ss += (v - mean) * (v - mean);
  return std::sqrt(ss / static_cast<double>(values.size() - 1));
}

// d = offset + slope x level.
struct Line {
  double offset = 0.0, slope = 0.0;
  double at(double level) const { return offset + slope * level; }
};

// Least squares of d on level, from running sums.
struct LineFit {
  std::size_t n = 0;
  double sx = 0, sy = 0, sxx = 0, sxy = 0, syy = 0;
  void add(double x, double y) {
    ++n;
    sx += x;
    sy += y;
    sxx += x * x;
    sxy += x * y;
    syy += y * y;
  }
  Line line() const {
    const double nn = static_cast<double>(n);
    const double vxx = sxx - sx * sx / nn;
    const double slope = vxx > 0 ? (sxy - sx * sy / nn) / vxx : 0.0;
    return {(sy - slope * sx) / nn, slope};
  }
  // sqrt(sum of squared residuals / (n - 2)).
  double residual_std(const Line& l) const {
    const double a = l.offset, b = l.slope, nn = static_cast<double>(n);
    const double ss = syy - 2 * a * sy - 2 * b * sxy + nn * a * a + 2 * a * b * sx + b * b * sxx;
    return std::sqrt(std::max(0.0, ss) / (nn - 2.0));
  }
};

// Signed frequency of DFT index k of n samples, in cycles per sample.
double frequency(int k, int n) { return static_cast<double>(k <= n / 2 ? k : k - n) / n; }

struct RadialBins {
  std::vector<double> power_sum, freq_sum;
  std::vector<std::size_t> count;
};

// One fitted line over (log f, log P) of the non-empty bins.
void fit_line(const RadialBins& bins, SpectrumFit& fit) {
  std::vector<double> x, y;
  for (std::size_t b = 0; b < bins.count.size(); ++b) {
    if (bins.count[b] == 0 || bins.power_sum[b] <= 0.0) continue;
    const auto n = static_cast<double>(bins.count[b]);
    x.push_back(std::log(bins.freq_sum[b] / n));
    y.push_back(std::log(bins.power_sum[b] / n));
  }
  fit.bins_used = static_cast<int>(x.size());
  if (x.size() < 3) {
    fit.slope = fit.intercept = kNaN;
    return;
  }
  const auto n = static_cast<double>(x.size());
  double mx = 0, my = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    mx += x[i] / n;
    my += y[i] / n;
  }
  double sxy = 0, sxx = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    sxy += (x[i] - mx) * (y[i] - my);
    sxx += (x[i] - mx) * (x[i] - mx);
  }
  fit.slope = sxy / sxx;
  fit.intercept = my - fit.slope * mx;
}

// Mean-removed, masked-filled, Hann-windowed image -> power |F|^2.
cv::Mat windowed_power(const cv::Mat& image, const cv::Mat& mask) {
  cv::Mat f = to_double(image);
  const cv::Mat usable = usable_mask(mask, image.size());
  const double mean = cv::countNonZero(usable) > 0 ? cv::mean(f, usable)[0] : cv::mean(f)[0];
  f.setTo(mean, usable == 0);
  f -= mean;
  cv::Mat window;
  cv::createHanningWindow(window, f.size(), CV_64F);
  cv::Mat spectrum;
  cv::dft(f.mul(window), spectrum, cv::DFT_COMPLEX_OUTPUT);
  cv::Mat planes[2];
  cv::split(spectrum, planes);
  cv::Mat power;
  cv::magnitude(planes[0], planes[1], power);
  return power.mul(power);
}

// Column profile of the high-passed image: c_x for every usable column.
std::vector<double> column_profile(const cv::Mat& image, const cv::Mat& mask) {
  const cv::Mat f = to_double(image);
  cv::Mat smooth;
  cv::filter2D(f, smooth, CV_64F, savitzky_golay_row(), cv::Point(-1, -1), 0.0, cv::BORDER_REFLECT);
  const cv::Mat high = f - smooth;
  // A pixel counts when its whole window is usable (a hot region's 255s would leak into the mean).
  cv::Mat window_usable;
  cv::erode(usable_mask(mask, image.size()), window_usable, cv::Mat::ones(1, kWindow, CV_8U), cv::Point(-1, -1), 1,
            cv::BORDER_CONSTANT, cv::Scalar(0));
  std::vector<double> profile;
  std::vector<double> column;
  for (int x = kHalf; x < image.cols - kHalf; ++x) {
    column.clear();
    for (int y = 0; y < image.rows; ++y)
      if (window_usable.at<std::uint8_t>(y, x)) column.push_back(high.at<double>(y, x));
    if (column.size() >= 8) profile.push_back(interquartile_mean(column));
  }
  return profile;
}

}  // namespace

SpectrumFit power_spectrum_slope(const cv::Mat& image, const cv::Mat& mask, const SpectrumBand& band) {
  check_single_channel(image, "power_spectrum_slope");
  if (band.bins < 3 || band.low_cycles_per_image <= 0 || band.high_cycles_per_px > 0.5)
    throw ConfigError("power spectrum band: needs bins >= 3, a low edge > 0 and a high edge <= 0.5 cycles/px");
  SpectrumFit fit;
  fit.band_low_cycles_per_px = band.low_cycles_per_image / std::min(image.rows, image.cols);
  fit.band_high_cycles_per_px = band.high_cycles_per_px;
  const double lo = fit.band_low_cycles_per_px, hi = band.high_cycles_per_px;
  if (lo >= hi) throw ConfigError("power spectrum band: the image is too small for the band's low edge");
  const cv::Mat power = windowed_power(image, mask);

  const double log_span = std::log(hi / lo);
  RadialBins bins{std::vector<double>(band.bins), std::vector<double>(band.bins), std::vector<std::size_t>(band.bins)};
  for (int v = 0; v < power.rows; ++v)
    for (int u = 0; u < power.cols; ++u) {
      const double f = std::hypot(frequency(u, power.cols), frequency(v, power.rows));
      if (f < lo || f >= hi) continue;
      const auto b = std::min(band.bins - 1, static_cast<int>(band.bins * std::log(f / lo) / log_span));
      bins.power_sum[b] += power.at<double>(v, u);
      bins.freq_sum[b] += f;
      ++bins.count[b];
    }
  fit_line(bins, fit);
  if (std::isnan(fit.slope)) return fit;

  for (int v = 0; v < power.rows; ++v)
    for (int u = 0; u < power.cols; ++u) {
      const double f = std::hypot(frequency(u, power.cols), frequency(v, power.rows));
      if (f < lo || f >= hi) continue;
      const double ratio = power.at<double>(v, u) / std::exp(fit.intercept + fit.slope * std::log(f));
      if (ratio > fit.peak_ratio) {
        fit.peak_ratio = ratio;
        fit.peak_cycles_per_px = f;
      }
    }
  return fit;
}

cv::Mat sobel_magnitude(const cv::Mat& image) {
  check_single_channel(image, "sobel_magnitude");
  cv::Mat f, gx, gy, magnitude;
  image.convertTo(f, CV_32F);
  cv::Sobel(f, gx, CV_32F, 1, 0, 3, 1.0 / 8.0, 0.0, cv::BORDER_REPLICATE);
  cv::Sobel(f, gy, CV_32F, 0, 1, 3, 1.0 / 8.0, 0.0, cv::BORDER_REPLICATE);
  cv::magnitude(gx, gy, magnitude);
  return magnitude;
}

GradientPercentiles gradient_percentiles(const cv::Mat& image, const cv::Mat& mask) {
  const cv::Mat magnitude = sobel_magnitude(image);
  const cv::Mat usable = usable_mask(mask, image.size());
  std::vector<double> values;
  for (int y = 1; y < image.rows - 1; ++y)
    for (int x = 1; x < image.cols - 1; ++x)
      if (usable.at<std::uint8_t>(y, x)) values.push_back(magnitude.at<float>(y, x));
  GradientPercentiles p;
  p.p50 = percentile(values, 50.0);
  p.p90 = percentile(values, 90.0);
  p.p99 = percentile(values, 99.0);
  return p;
}

cv::Mat low_gradient_pixels(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask, double percentile_level) {
  if (a.size() != b.size()) throw Error("low_gradient_pixels: the two frames differ in size");
  cv::Mat larger;
  cv::max(sobel_magnitude(a), sobel_magnitude(b), larger);
  const cv::Mat usable = usable_mask(mask, a.size());
  std::vector<double> values;
  for (int y = 0; y < a.rows; ++y)
    for (int x = 0; x < a.cols; ++x)
      if (usable.at<std::uint8_t>(y, x)) values.push_back(larger.at<float>(y, x));
  cv::Mat out(a.size(), CV_8UC1, cv::Scalar(0));
  if (values.empty()) return out;
  const double threshold = percentile(values, percentile_level);
  for (int y = 0; y < a.rows; ++y)
    for (int x = 0; x < a.cols; ++x)
      if (usable.at<std::uint8_t>(y, x) && larger.at<float>(y, x) <= threshold) out.at<std::uint8_t>(y, x) = 255;
  return out;
}

double temporal_noise(const cv::Mat& a, const cv::Mat& b, const cv::Mat& pixels) {
  check_single_channel(a, "temporal_noise");
  if (a.size() != b.size() || a.type() != b.type())
    throw Error("temporal_noise: the two frames differ in size or type");
  const cv::Mat use = usable_mask(pixels, a.size());
  const cv::Mat fa = to_double(a), fb = to_double(b);
  std::vector<double> level, d;  // (a + b) / 2 and b - a per pixel
  for (int y = 0; y < a.rows; ++y)
    for (int x = 0; x < a.cols; ++x)
      if (use.at<std::uint8_t>(y, x)) {
        level.push_back(0.5 * (fa.at<double>(y, x) + fb.at<double>(y, x)));
        d.push_back(fb.at<double>(y, x) - fa.at<double>(y, x));
      }
  if (d.size() < 3) return kNaN;
  // For integer data the median of d is one of its (integer) values, so |d - m| stays integer.
  const double m = median(d);
  std::vector<double> deviation(d.size());
  for (std::size_t i = 0; i < d.size(); ++i) deviation[i] = std::abs(d[i] - m);
  const double mad = is_integer_depth(a.depth()) ? grouped_median(std::move(deviation)) : median(std::move(deviation));
  const double clip = 3.5 * 1.4826 * mad;

  Line line{m, 0.0};
  double sigma_d = kNaN;
  for (int pass = 0; pass < 2; ++pass) {  // the second pass clips around the fitted line
    LineFit fit;
    for (std::size_t i = 0; i < d.size(); ++i)
      if (std::abs(d[i] - line.at(level[i])) <= clip) fit.add(level[i], d[i]);
    if (fit.n < 3) return kNaN;
    line = fit.line();
    sigma_d = fit.residual_std(line);
  }
  return sigma_d / std::sqrt(2.0);
}

double column_noise(const cv::Mat& image, const cv::Mat& mask) {
  check_single_channel(image, "column_noise");
  const double centre = savitzky_golay_row().at<double>(0, kHalf);
  return stddev(column_profile(image, mask)) / std::sqrt(1.0 - centre);
}

double row_noise(const cv::Mat& image, const cv::Mat& mask) {
  check_single_channel(image, "row_noise");
  return column_noise(image.t(), mask.empty() ? mask : cv::Mat(mask.t()));
}

IntensityStats intensity_stats(const cv::Mat& image) {
  if (image.empty() || (image.type() != CV_8UC1 && image.type() != CV_16UC1))
    throw Error("intensity_stats: needs a CV_8UC1 or CV_16UC1 image");
  const double top = image.depth() == CV_8U ? 255.0 : 65535.0;
  const auto total = static_cast<double>(image.total());
  IntensityStats s;
  s.saturated_fraction = cv::countNonZero(image == top) / total;
  s.zero_fraction = cv::countNonZero(image == 0) / total;
  cv::Scalar mean, sd;
  cv::meanStdDev(image, mean, sd);
  s.mean = mean[0];
  s.stddev = sd[0];
  return s;
}

}  // namespace firebot
