#pragma once
// Detector effects of an uncooled microbolometer that need more than one
// pixel: the smear of its thermal time constant along the image motion.
//
// A bolometer pixel is a small thermal mass: its reading follows the
// irradiance through a first-order low-pass, y(t) = integral over s >= 0 of
// exp(-s / tau) / tau * E(t - s) ds. Where the image moves with the
// displacement field d (the place, in the current image, of what a pixel saw
// `span` seconds ago, relative to the pixel), the irradiance a pixel p saw s
// seconds ago is the current image at p + d(p) * s / span, so the reading is
// a weighted sum of the current image along the motion (linear motion over
// the span: 50 ms at 20 Hz).

#include <opencv2/core.hpp>
#include <vector>

namespace firebot::sim {

// Quadrature of the exponential kernel cut at span = spans * tau: the span
// split into `count` intervals of equal probability, one tap of weight
// 1 / count per interval at the kernel's mean over it (so the taps' mean is
// the kernel's mean lag whatever their number), given as fractions of the
// span. More than half of the taps lie within the first time constant; none
// is spent on the tail.
struct MotionTaps {
  std::vector<float> fraction, weight;
};
MotionTaps exponential_taps(int count, double spans);

// Rows [y0, y1) of `out` = the time-constant smear of an image (CV_32F,
// given padded by pad_for_smear()) along the displacement field `grid`
// (CV_32FC2, one vector per grid_step pixels, the last row/column at the
// image border, bilinear in between, taken per 16 pixels of a row at their
// centre). Per 16 x 16 tile the number of taps follows its largest
// displacement D: a tile with D < min_px is copied (such a smear is not
// resolved), else it gets taps_by_count[n] with
// n = clamp(ceil(reach * D / px_per_tap), 2, largest) taps, reach = the last
// tap's fraction of the span with `largest` taps (taps_by_count[n] has n
// taps; the optics' blur that follows hides the spacing of up to px_per_tap
// pixels). Displacements are limited to kSmearPad - 2 pixels (a turn of
// 1 rad/s moves the image 20 px in the 50 ms span); beyond the image the
// border pixels repeat.
struct SmearSettings {
  int grid_step = 8;
  float min_px = 0.3f;
  float px_per_tap = 1.0f;
  std::vector<MotionTaps> taps_by_count;  // index = tap count (0 and 1 unused)
};
SmearSettings smear_settings(int grid_step, int largest_count, double spans, float min_px, float px_per_tap);
constexpr int kSmearPad = 32;
void pad_for_smear(const cv::Mat& in, cv::Mat& padded);
void smear_rows(const cv::Mat& padded, const cv::Mat& grid, const SmearSettings& settings, cv::Mat& out, int y0,
                int y1);

}  // namespace firebot::sim
