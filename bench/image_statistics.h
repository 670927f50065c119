#pragma once
// Statistics of one thermal image (or a pair of consecutive ones) that say
// how "real" it looks: spectrum slope and periodic peaks, gradient
// magnitudes, temporal noise, column and row noise, saturation. Pure
// functions on cv::Mat, so a real recording and a simulated one are measured
// the same way (bench/image_stats_survey.h runs them over sequences).
//
// Images are single-channel, any depth (8-bit AGC output, raw 16-bit counts,
// or float in tests); values are in the image's own units (grey levels for
// the AGC output). A mask is CV_8UC1, non-zero = usable pixel, empty = all.

#include <opencv2/core.hpp>

namespace firebot {

// The band of the power-spectrum fit. Below 4 cycles per image the spectrum
// is a handful of samples shaped by the window; above 0.35 cycles/px it
// reaches the corners of the frequency square (only partly covered) and the
// optics' and interpolation's roll-off.
struct SpectrumBand {
  double low_cycles_per_image = 4.0;  // of the shorter image side
  double high_cycles_per_px = 0.35;
  int bins = 16;  // log-spaced radial bins, so each octave weighs the same in the fit
};

struct SpectrumFit {
  // d log P / d log f of the radially averaged power: natural images about
  // -2, white noise 0. NaN when fewer than 3 bins hold samples.
  double slope = 0.0;
  double intercept = 0.0;  // log P at f = 1 cycle/px (units of the DFT, unnormalised)
  // The largest ratio of one spectral sample in the band to the fitted power
  // law at its frequency. A Gaussian random field gives about ln(samples in
  // the band) (the maximum of that many exponentials): roughly 10-15 for a
  // 640 x 512 image. A lattice (checkerboard, tiles, a repeated texture)
  // gives hundreds to millions.
  double peak_ratio = 0.0;
  double peak_cycles_per_px = 0.0;  // radial frequency of that sample
  int bins_used = 0;
  double band_low_cycles_per_px = 0.0;  // the band actually fitted
  double band_high_cycles_per_px = 0.0;
};

// 2-D DFT (cv::dft) of the image with the mean of the usable pixels removed
// (masked pixels set to that mean first, so a hot region adds no edge of its
// own beyond its outline), times a Hann window; the power |F|^2 averaged in
// log-spaced radial bins over `band` and fitted as log P = a + slope log f by
// least squares, every bin weighted the same.
SpectrumFit power_spectrum_slope(const cv::Mat& image, const cv::Mat& mask = {}, const SpectrumBand& band = {});

// Sobel 3 x 3 derivatives divided by 8, so a ramp of slope s gives exactly s
// (units per pixel); CV_32F magnitude sqrt(gx^2 + gy^2). The Sobel kernels
// give the centre pixel weight 0, so the magnitude at a pixel does not
// depend on that pixel's own noise.
cv::Mat sobel_magnitude(const cv::Mat& image);

struct GradientPercentiles {
  double p50 = 0.0, p90 = 0.0, p99 = 0.0;  // units per pixel; NaN without usable pixels
};

// Percentiles (linear between order statistics) of the Sobel magnitude over
// usable pixels, leaving out the one-pixel image border (its derivative sees
// a replicated edge).
GradientPercentiles gradient_percentiles(const cv::Mat& image, const cv::Mat& mask = {});

// Usable pixels (in both masks' intersection `mask`) where the larger of the
// two frames' gradient magnitudes is at or below its `percentile` over the
// usable pixels: where motion between the frames changes the value least.
cv::Mat low_gradient_pixels(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask, double percentile = 50.0);

// Temporal noise of one frame, sigma, from two consecutive frames over
// `pixels` (non-zero = use). With d = b - a, level = (a + b) / 2, m = median d:
//   c = 3.5 x 1.4826 x median |d - m|   (3.5 robust sigmas: MAD of a Gaussian = 0.6745 sigma)
//   least-squares line d = alpha + beta level over the d within c of m, refitted
//   over the d within c of that line;
//   sigma = rms residual of that fit / sqrt(2)
// (sqrt(2): d holds two frames' noise). The line takes out what the AGC
// changes between the frames: its gain moves by about 1 % from frame to
// frame on the garage drives, which at mid-grey is a grey level, more than
// the noise itself. The clip drops the pixels that motion or a moving object
// changed, which would inflate any estimate (10 % of such pixels raise the
// MAD by about a fifth), and costs Gaussian noise 0.3 %. For integer images
// the median of |d - m| is interpolated within its integer value (grouped
// median), so the clip does not collapse to a whole grey level; the result
// includes the rounding noise of the images themselves (variance 1/12 per
// frame when the noise spans several levels). NaN with fewer than 3 pixels.
double temporal_noise(const cv::Mat& a, const cv::Mat& b, const cv::Mat& pixels = {});

// Column noise amplitude: the RMS of fixed offsets of whole columns.
//   h = image - (9-px horizontal quadratic Savitzky-Golay fit of the image)
//   c_x = mean of the middle half (interquartile mean) of h(x, y) over the usable rows
//   amplitude = std over columns of c_x / sqrt(1 - 59/231)
// The local quadratic fit removes the scene's slow variation, its slopes
// and its curvature (a box mean leaves the curvature of a smoke layer's
// profile behind); the interquartile mean ignores edges that cross a column
// in up to a quarter of its rows and, unlike a median of 8-bit values, stays
// linear for offsets below one grey level; sqrt(1 - 59/231) undoes what the
// fit takes from independent column offsets (59/231 is its centre weight),
// so offsets of RMS a give a. A pixel is used when its whole 9-px window is
// usable, a column when at least 8 of its pixels are. Edges that span the
// whole image along the columns (pillars) still add to it. NaN when fewer
// than 2 columns are usable.
double column_noise(const cv::Mat& image, const cv::Mat& mask = {});
// The same for rows (vertical fit, interquartile mean over the columns).
double row_noise(const cv::Mat& image, const cv::Mat& mask = {});

struct IntensityStats {
  double saturated_fraction = 0.0;  // pixels at 255 (or at the type's maximum)
  double zero_fraction = 0.0;
  double mean = 0.0;
  double stddev = 0.0;
};

// Over the whole image: the hot region is where the AGC saturates, so
// leaving masked pixels out would hide exactly what the fraction measures.
// `image` is CV_8UC1 or CV_16UC1.
IntensityStats intensity_stats(const cv::Mat& image);

}  // namespace firebot
