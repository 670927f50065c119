#include "datasets/sim/sim_sensor.h"

#include <algorithm>
#include <cmath>

namespace firebot::sim {
namespace {

constexpr int kTile = 16;

// Bilinear sample of a CV_32F image, clamped to the border.
inline float sample(const cv::Mat& img, float x, float y) {
  x = std::clamp(x, 0.0f, static_cast<float>(img.cols - 1));
  y = std::clamp(y, 0.0f, static_cast<float>(img.rows - 1));
  const int i = std::min(static_cast<int>(x), img.cols - 2), j = std::min(static_cast<int>(y), img.rows - 2);
  const float fx = x - static_cast<float>(i), fy = y - static_cast<float>(j);
  const float* r0 = img.ptr<float>(j) + i;
  const float* r1 = img.ptr<float>(j + 1) + i;
  const float top = r0[0] + (r0[1] - r0[0]) * fx, bottom = r1[0] + (r1[1] - r1[0]) * fx;
  return top + (bottom - top) * fy;
}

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

// The weighted sum of `count` samples along the motion (dx, dy) from (x, y),
// clamped to the image.
inline float smear_clamped(const cv::Mat& in, const MotionTaps& taps, int count, int x, int y, float dx, float dy) {
  float value = 0.0f;
  for (int k = 0; k < count; ++k) {
    const float f = taps.fraction[static_cast<std::size_t>(k)];
    value += taps.weight[static_cast<std::size_t>(k)] *
             sample(in, static_cast<float>(x) + dx * f, static_cast<float>(y) + dy * f);
  }
  return value;
}

}  // namespace

MotionTaps exponential_taps(int count, double spans) {
  MotionTaps taps;
  double sum = 0.0;
  std::vector<double> w;
  for (int k = 0; k < count; ++k) {
    const double f = (k + 0.5) / count;  // midpoint of tap k, as a fraction of the span
    taps.fraction.push_back(static_cast<float>(f));
    w.push_back(std::exp(-f * spans));
    sum += w.back();
  }
  for (double v : w) taps.weight.push_back(static_cast<float>(v / sum));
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

void smear_rows(const cv::Mat& in, const cv::Mat& grid, const SmearSettings& settings, cv::Mat& out, int y0, int y1) {
  const int w = in.cols, h = in.rows, step = settings.grid_step;
  const int largest = static_cast<int>(settings.taps_by_count.size()) - 1;
  for (int tx = 0; tx * kTile < w; ++tx) {
    const int x0 = tx * kTile, x1 = std::min(w, x0 + kTile);
    const float motion = tile_motion(grid, step, x0, y0, x1 - 1, y1 - 1);
    if (motion < settings.min_px) {
      for (int y = y0; y < y1; ++y) std::copy(in.ptr<float>(y) + x0, in.ptr<float>(y) + x1, out.ptr<float>(y) + x0);
      continue;
    }
    const int count = std::clamp(static_cast<int>(std::ceil(motion / settings.px_per_tap)), 2, largest);
    const MotionTaps& taps = settings.taps_by_count[static_cast<std::size_t>(count)];
    // Every sample inside the image: no clamping needed.
    const bool inside = x0 - motion >= 0 && x1 - 1 + motion <= w - 2 && y0 - motion >= 0 && y1 - 1 + motion <= h - 2;
    for (int y = y0; y < y1; ++y) {
      float* dst = out.ptr<float>(y);
      // Per grid cell of a row (8 px) one displacement, that of its centre
      // (the field varies little across it): the taps' offsets and bilinear
      // weights are then the same for its pixels, and the loop over them
      // vectorises. Tiles near the border take the clamped path per pixel.
      for (int xs = x0; xs < x1; xs += step) {
        const int xe = std::min(x1, xs + step);
        const cv::Vec2f d = displacement(grid, step, (xs + xe - 1) / 2, y);
        if (!inside) {
          for (int x = xs; x < xe; ++x) dst[x] = smear_clamped(in, taps, count, x, y, d[0], d[1]);
          continue;
        }
        std::fill(dst + xs, dst + xe, 0.0f);
        for (int k = 0; k < count; ++k) {
          const float f = taps.fraction[static_cast<std::size_t>(k)], wk = taps.weight[static_cast<std::size_t>(k)];
          const float ox = d[0] * f, oy = d[1] * f;
          const int ix = static_cast<int>(std::floor(ox)), iy = static_cast<int>(std::floor(oy));
          const float fx = ox - static_cast<float>(ix), fy = oy - static_cast<float>(iy);
          const float w00 = wk * (1 - fx) * (1 - fy), w01 = wk * fx * (1 - fy), w10 = wk * (1 - fx) * fy,
                      w11 = wk * fx * fy;
          const float* r0 = in.ptr<float>(y + iy) + ix;
          const float* r1 = in.ptr<float>(y + iy + 1) + ix;
          for (int x = xs; x < xe; ++x) dst[x] += w00 * r0[x] + w01 * r0[x + 1] + w10 * r1[x] + w11 * r1[x + 1];
        }
      }
    }
  }
}

}  // namespace firebot::sim
