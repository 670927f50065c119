#include "datasets/sim/sim_sensor.h"

#include <algorithm>
#include <cmath>
#include <opencv2/core.hpp>

namespace firebot::sim {
namespace {

constexpr int kTile = 16;
constexpr int kSegment = 16;  // pixels of a row that share one displacement

// The displacement at pixel (x, y), bilinear between grid points.
inline cv::Vec2f displacement(const cv::Mat& grid, int step, int x, int y) {
  const int gx = std::min(x / step, grid.cols - 2), gy = std::min(y / step, grid.rows - 2);
  const float fx = std::min(1.0f, static_cast<float>(x - gx * step) / static_cast<float>(step));
  const float fy = std::min(1.0f, static_cast<float>(y - gy * step) / static_cast<float>(step));
  const cv::Vec2f a = grid.at<cv::Vec2f>(gy, gx), b = grid.at<cv::Vec2f>(gy, gx + 1);
  const cv::Vec2f c = grid.at<cv::Vec2f>(gy + 1, gx), d = grid.at<cv::Vec2f>(gy + 1, gx + 1);
  const cv::Vec2f top = a + (b - a) * fx, bottom = c + (d - c) * fx;
  return top + (bottom - top) * fy;
}

// Largest displacement over the grid points around a tile (the field is
// bilinear, so its extremes are at grid points).
float tile_motion(const cv::Mat& grid, int step, int x0, int y0, int x1, int y1) {
  float largest = 0.0f;
  for (int gy = y0 / step; gy <= std::min(grid.rows - 1, (y1 + step - 1) / step); ++gy)
    for (int gx = x0 / step; gx <= std::min(grid.cols - 1, (x1 + step - 1) / step); ++gx)
      largest = std::max(largest, static_cast<float>(cv::norm(grid.at<cv::Vec2f>(gy, gx))));
  return largest;
}

}  // namespace

MotionTaps exponential_taps(int count, double spans) {
  MotionTaps taps;
  const double kept = 1.0 - std::exp(-spans);  // the kernel's weight within the span
  // Interval k is [a, b] in units of tau; its tap at the kernel's mean over it.
  auto boundary = [&](int k) { return k == count ? spans : -std::log(1.0 - kept * k / count); };
  for (int k = 0; k < count; ++k) {
    const double a = boundary(k), b = boundary(k + 1);
    const double mean = 1.0 + (a * std::exp(-a) - b * std::exp(-b)) / (std::exp(-a) - std::exp(-b));
    taps.fraction.push_back(static_cast<float>(mean / spans));
    taps.weight.push_back(1.0f / static_cast<float>(count));
  }
  return taps;
}

SmearSettings smear_settings(int grid_step, int largest_count, double spans, float min_px, float px_per_tap) {
  SmearSettings s;
  s.grid_step = grid_step;
  s.min_px = min_px;
  s.px_per_tap = px_per_tap;
  s.taps_by_count.resize(static_cast<std::size_t>(largest_count + 1));
  for (int n = 2; n <= largest_count; ++n) s.taps_by_count[static_cast<std::size_t>(n)] = exponential_taps(n, spans);
  return s;
}

void pad_for_smear(const cv::Mat& in, cv::Mat& padded) {
  cv::copyMakeBorder(in, padded, kSmearPad, kSmearPad, kSmearPad, kSmearPad, cv::BORDER_REPLICATE);
}

void smear_rows(const cv::Mat& padded, const cv::Mat& grid, const SmearSettings& settings, cv::Mat& out, int y0,
                int y1) {
  const int w = out.cols, step = settings.grid_step;
  const int largest = static_cast<int>(settings.taps_by_count.size()) - 1;
  const float reach = settings.taps_by_count.back().fraction.back();
  constexpr float kLimit = kSmearPad - 2;  // every sample (and its bilinear neighbour) inside the padding
  for (int tx = 0; tx * kTile < w; ++tx) {
    const int x0 = tx * kTile, x1 = std::min(w, x0 + kTile);
    const float motion = std::min(tile_motion(grid, step, x0, y0, x1 - 1, y1 - 1), kLimit);
    if (motion < settings.min_px) {
      for (int y = y0; y < y1; ++y)
        std::copy(padded.ptr<float>(y + kSmearPad) + kSmearPad + x0, padded.ptr<float>(y + kSmearPad) + kSmearPad + x1,
                  out.ptr<float>(y) + x0);
      continue;
    }
    const int count = std::clamp(static_cast<int>(std::ceil(reach * motion / settings.px_per_tap)), 2, largest);
    const MotionTaps& taps = settings.taps_by_count[static_cast<std::size_t>(count)];
    for (int y = y0; y < y1; ++y) {
      float* dst = out.ptr<float>(y);
      // Per kSegment pixels of a row one displacement, that of their centre
      // (the field varies little across them): the taps' offsets and
      // bilinear weights are then the same for its pixels, and the loop over
      // them vectorises.
      for (int xs = x0; xs < x1; xs += kSegment) {
        const int xe = std::min(x1, xs + kSegment);
        const cv::Vec2f d = displacement(grid, step, (xs + xe - 1) / 2, y);
        const float dx = std::clamp(d[0], -kLimit, kLimit), dy = std::clamp(d[1], -kLimit, kLimit);
        std::fill(dst + xs, dst + xe, 0.0f);
        for (int k = 0; k < count; ++k) {
          const float f = taps.fraction[static_cast<std::size_t>(k)], wk = taps.weight[static_cast<std::size_t>(k)];
          const float ox = dx * f, oy = dy * f;
          const int ix = static_cast<int>(std::floor(ox)), iy = static_cast<int>(std::floor(oy));
          const float fx = ox - static_cast<float>(ix), fy = oy - static_cast<float>(iy);
          const float w00 = wk * (1 - fx) * (1 - fy), w01 = wk * fx * (1 - fy), w10 = wk * (1 - fx) * fy,
                      w11 = wk * fx * fy;
          const float* r0 = padded.ptr<float>(y + kSmearPad + iy) + kSmearPad + ix;
          const float* r1 = padded.ptr<float>(y + kSmearPad + iy + 1) + kSmearPad + ix;
          for (int x = xs; x < xe; ++x) dst[x] += w00 * r0[x] + w01 * r0[x + 1] + w10 * r1[x] + w11 * r1[x + 1];
        }
      }
    }
  }
}

}  // namespace firebot::sim
