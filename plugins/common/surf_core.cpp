#include "plugins/common/surf_core.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "core/error.h"

namespace firebot::surf {

// ---------------------------------------------------------------------------
// Integral image

IntegralImage::IntegralImage(const cv::Mat& image) {
  if (image.empty()) throw ConfigError("surf: empty image");
  if (image.type() != CV_8UC1 && image.type() != CV_16UC1)
    throw ConfigError("surf: image must be CV_8UC1 or CV_16UC1 (got " + std::to_string(image.channels()) +
                      " channel(s), depth code " + std::to_string(image.depth()) + ")");
  width_ = image.cols;
  height_ = image.rows;
  unit_ = image.depth() == CV_8U ? 1.0 : 255.0 / 65535.0;
  sum_.create(height_ + 1, width_ + 1, CV_64F);
  double* table = sum_.ptr<double>();
  const int w = stride();
  std::fill(table, table + w, 0.0);
  if (image.depth() == CV_8U) {
    sum32_.create(height_ + 1, width_ + 1, CV_32S);  // every entry is written below
    data32_ = sum32_.ptr<std::uint32_t>();
    std::fill(sum32_.ptr<std::uint32_t>(), sum32_.ptr<std::uint32_t>() + w, 0u);
  }
  for (int y = 0; y < height_; ++y) {
    double row_sum = 0.0;
    double* out = table + (y + 1) * w;
    const double* above = table + y * w;
    out[0] = 0.0;
    if (image.depth() == CV_8U) {
      const auto* in = image.ptr<std::uint8_t>(y);
      for (int x = 0; x < width_; ++x) {
        row_sum += in[x];
        out[x + 1] = above[x + 1] + row_sum;
      }
      std::uint32_t row_sum32 = 0;  // wraps on purpose (see data32())
      auto* out32 = sum32_.ptr<std::uint32_t>(y + 1);
      const auto* above32 = sum32_.ptr<std::uint32_t>(y);
      out32[0] = 0;
      for (int x = 0; x < width_; ++x) {
        row_sum32 += in[x];
        out32[x + 1] = above32[x + 1] + row_sum32;
      }
    } else {
      const auto* in = image.ptr<std::uint16_t>(y);
      for (int x = 0; x < width_; ++x) {
        row_sum += in[x];
        out[x + 1] = above[x + 1] + row_sum;
      }
    }
  }
}

double IntegralImage::clipped_box_sum(int x0, int y0, int x1, int y1, int& area) const {
  x0 = std::clamp(x0, 0, width_);
  x1 = std::clamp(x1, 0, width_);
  y0 = std::clamp(y0, 0, height_);
  y1 = std::clamp(y1, 0, height_);
  area = std::max(0, x1 - x0) * std::max(0, y1 - y0);
  return area > 0 ? box_sum(x0, y0, x1, y1) : 0.0;
}

// ---------------------------------------------------------------------------
// Box-filter Hessian

namespace {

// The 9x9 filters of the paper's figure 1 as boxes {x0, y0, x1, y1, weight}
// (x1, y1 exclusive): Dxx has three lobes of 3x5 pixels weighted 1, -2, 1;
// Dyy is its transpose; Dxy four 3x3 lobes with a one-pixel cross between.
constexpr int kDxxPattern[3][5] = {{0, 2, 3, 7, 1}, {3, 2, 6, 7, -2}, {6, 2, 9, 7, 1}};
constexpr int kDyyPattern[3][5] = {{2, 0, 7, 3, 1}, {2, 3, 7, 6, -2}, {2, 6, 7, 9, 1}};
constexpr int kDxyPattern[4][5] = {{1, 1, 4, 4, 1}, {5, 1, 8, 4, -1}, {1, 5, 4, 8, -1}, {5, 5, 8, 8, 1}};

// One box of a filter scaled to side L, as four offsets into the integral
// table relative to the filter's top-left corner, and weight / area.
struct FlatBox {
  int top_left, top_right, bottom_left, bottom_right;
  double weight;
};

template <std::size_t N>
using Filter = std::array<FlatBox, N>;

// Scales the 9x9 pattern to side `size` by rounding every coordinate (the
// sizes 9 + 6k and their doublings keep the lobes equal and never hit .5).
template <std::size_t N>
Filter<N> scale_pattern(const int (&pattern)[N][5], int size, int stride) {
  Filter<N> filter{};
  const double ratio = size / 9.0;
  for (std::size_t k = 0; k < N; ++k) {
    const int x0 = static_cast<int>(std::lround(ratio * pattern[k][0]));
    const int y0 = static_cast<int>(std::lround(ratio * pattern[k][1]));
    const int x1 = static_cast<int>(std::lround(ratio * pattern[k][2]));
    const int y1 = static_cast<int>(std::lround(ratio * pattern[k][3]));
    filter[k] = {y0 * stride + x0, y0 * stride + x1, y1 * stride + x0, y1 * stride + x1,
                 pattern[k][4] / static_cast<double>((x1 - x0) * (y1 - y0))};
  }
  return filter;
}

// Weighted box sums of a filter whose top-left corner is at `corner` in the table.
template <std::size_t N>
inline double apply_filter(const Filter<N>& filter, const double* corner) {
  double response = 0.0;
  for (const FlatBox& box : filter)
    response += box.weight *
                (corner[box.bottom_right] - corner[box.top_right] - corner[box.bottom_left] + corner[box.top_left]);
  return response;
}

// Dxx and Dyy have three adjacent lobes of equal size (side L = 3m, lobes m
// wide) weighted 1, -2, 1: the same as the whole box weighted 1 plus the
// centre lobe weighted -3, which reads 8 corners of the table instead of 12.
Filter<2> merge_lobes(const int (&pattern)[3][5], int size, int stride) {
  const double ratio = size / 9.0;
  auto scaled = [&](int k, int c) { return static_cast<int>(std::lround(ratio * pattern[k][c])); };
  const int lobe_area = (scaled(1, 2) - scaled(1, 0)) * (scaled(1, 3) - scaled(1, 1));
  auto box = [&](int x0, int y0, int x1, int y1, double weight) {
    return FlatBox{y0 * stride + x0, y0 * stride + x1, y1 * stride + x0, y1 * stride + x1, weight / lobe_area};
  };
  return {box(scaled(0, 0), scaled(0, 1), scaled(2, 2), scaled(2, 3), 1.0),
          box(scaled(1, 0), scaled(1, 1), scaled(1, 2), scaled(1, 3), -3.0)};
}

// The same on the 32-bit table, in float: each box difference is exact in
// 32-bit integers; as a float it keeps 24 significant bits (exact for boxes
// under 65793 pixels of 8-bit data, i.e. all lobes of filters up to ~540).
template <std::size_t N>
inline float apply_filter(const Filter<N>& filter, const float (&weights)[N], const std::uint32_t* corner) {
  float response = 0.f;
  for (std::size_t k = 0; k < N; ++k) {
    const FlatBox& box = filter[k];
    const std::uint32_t sum =
        corner[box.bottom_right] - corner[box.top_right] - corner[box.bottom_left] + corner[box.top_left];
    response += weights[k] * static_cast<float>(static_cast<std::int32_t>(sum));
  }
  return response;
}

struct HessianFilters {
  Filter<2> dxx, dyy;
  Filter<4> dxy;
  HessianFilters(int size, int stride)
      : dxx(merge_lobes(kDxxPattern, size, stride)),
        dyy(merge_lobes(kDyyPattern, size, stride)),
        dxy(scale_pattern(kDxyPattern, size, stride)) {}
};

}  // namespace

BoxHessian box_hessian(const IntegralImage& integral, int left, int top, int size) {
  const HessianFilters filters(size, integral.stride());
  const double* corner = integral.data() + top * integral.stride() + left;
  return {apply_filter(filters.dxx, corner) * integral.unit(), apply_filter(filters.dyy, corner) * integral.unit(),
          apply_filter(filters.dxy, corner) * integral.unit()};
}

// ---------------------------------------------------------------------------
// Fast-Hessian detector

namespace {

// One filter size of an octave, evaluated on the octave's sample grid. Sample
// (i, j) is centred at pixel (j step + (step-1)/2, i step + (step-1)/2), so
// all filters of an octave share centres (odd sizes at step 1, even sizes at
// even steps); its filter's top-left pixel is (j step - half, i step - half).
struct ResponseLayer {
  int size = 0;
  int half = 0;  // (size - step) / 2
  int first_col = 0, last_col = -1, first_row = 0, last_row = -1;  // where the filter fits (inclusive)
  cv::Mat_<float> det;
};

// det(H) of every sample of the layer where its filter fits. kStep is the
// sampling step when known at compile time (0: use `step`).
template <int kStep>
void fill_layer(const IntegralImage& integral, int step, ResponseLayer& layer) {
  const int stride_j = kStep > 0 ? kStep : step;
  const HessianFilters filters(layer.size, integral.stride());
  const double unit2 = integral.unit() * integral.unit();
  const int stride = integral.stride();
  // Row by row with fixed offsets from the filter corner: no bounds checks
  // and no calls in the inner loop.
  for (int i = layer.first_row; i <= layer.last_row; ++i) {
    const double* row_corner = integral.data() + (i * stride_j - layer.half) * stride - layer.half;
    float* out = layer.det.ptr<float>(i);
    for (int j = layer.first_col; j <= layer.last_col; ++j) {
      const double* corner = row_corner + j * stride_j;
      const double dxx = apply_filter(filters.dxx, corner);
      const double dyy = apply_filter(filters.dyy, corner);
      const double dxy = apply_filter(filters.dxy, corner);
      out[j] = static_cast<float>((dxx * dyy - 0.81 * dxy * dxy) * unit2);
    }
  }
}

// fill_layer on the 32-bit table of an 8-bit image, in float arithmetic.
template <int kStep>
void fill_layer32(const IntegralImage& integral, int step, ResponseLayer& layer) {
  const int stride_j = kStep > 0 ? kStep : step;
  const HessianFilters filters(layer.size, integral.stride());
  float dxx_weights[2], dyy_weights[2], dxy_weights[4];
  for (int k = 0; k < 2; ++k) dxx_weights[k] = static_cast<float>(filters.dxx[static_cast<std::size_t>(k)].weight);
  for (int k = 0; k < 2; ++k) dyy_weights[k] = static_cast<float>(filters.dyy[static_cast<std::size_t>(k)].weight);
  for (int k = 0; k < 4; ++k) dxy_weights[k] = static_cast<float>(filters.dxy[static_cast<std::size_t>(k)].weight);
  const int stride = integral.stride();
  for (int i = layer.first_row; i <= layer.last_row; ++i) {
    const std::uint32_t* row_corner = integral.data32() + (i * stride_j - layer.half) * stride - layer.half;
    float* out = layer.det.ptr<float>(i);
    for (int j = layer.first_col; j <= layer.last_col; ++j) {
      const std::uint32_t* corner = row_corner + j * stride_j;
      const float dxx = apply_filter(filters.dxx, dxx_weights, corner);
      const float dyy = apply_filter(filters.dyy, dyy_weights, corner);
      const float dxy = apply_filter(filters.dxy, dxy_weights, corner);
      out[j] = dxx * dyy - 0.81f * dxy * dxy;  // unit is 1 for 8-bit images
    }
  }
}

// fill_layer32 evaluated row by row from three row-difference arrays, which
// read 10 table rows per sample row instead of 32 corners per sample. With
// p_k = round(k size / 9) the columns/rows of the 9x9 pattern and the filter
// corner at table row `top`, column c:
//   Dxx = [D(c+p9) - D(c) - 3 (D(c+p6) - D(c+p3))] / lobe,  D = A(top+p7) - A(top+p2)
//   Dyy = [C(c+p7) - C(c+p2)] / lobe,  C = A(top+p9) - A(top) - 3 (A(top+p6) - A(top+p3))
//   Dxy = [E(c+p4) - E(c+p1) - E(c+p8) + E(c+p5)] / xy_lobe,  E = (A(top+p4) - A(top+p1)) - (A(top+p8) - A(top+p5))
// (A = a row of the table). Both passes run over contiguous arrays and
// vectorise; all arithmetic wraps in 32 bits, and the final differences are
// the exact box sums (as in apply_filter). Returns false, doing nothing,
// when the rounded lobes are not all equal (never for 9 + 6k and doublings).
void hessian_row_differences(const std::uint32_t* top, int stride, const int (&p)[10], std::uint32_t* __restrict dd,
                             std::uint32_t* __restrict cc, std::uint32_t* __restrict ee) {
  const std::uint32_t *a0 = top, *a1 = top + p[1] * stride, *a2 = top + p[2] * stride, *a3 = top + p[3] * stride,
                      *a4 = top + p[4] * stride, *a5 = top + p[5] * stride, *a6 = top + p[6] * stride,
                      *a7 = top + p[7] * stride, *a8 = top + p[8] * stride, *a9 = top + p[9] * stride;
  for (int x = 0; x < stride; ++x) {
    dd[x] = a7[x] - a2[x];
    cc[x] = a9[x] - a0[x] - 3u * (a6[x] - a3[x]);
    ee[x] = (a4[x] - a1[x]) - (a8[x] - a5[x]);
  }
}

template <int kStep>
bool fill_layer32_rows(const IntegralImage& integral, int step, ResponseLayer& layer) {
  const int stride_j = kStep > 0 ? kStep : step;
  const double ratio = layer.size / 9.0;
  int p[10];
  for (int k = 0; k < 10; ++k) p[k] = static_cast<int>(std::lround(ratio * k));
  const int lobe_area = (p[6] - p[3]) * (p[7] - p[2]);
  const int xy_area = (p[4] - p[1]) * (p[4] - p[1]);
  if (p[3] - p[0] != p[6] - p[3] || p[9] - p[6] != p[6] - p[3] || p[8] - p[5] != p[4] - p[1]) return false;
  const float lobe_weight = 1.f / static_cast<float>(lobe_area), xy_weight = 1.f / static_cast<float>(xy_area);
  const int stride = integral.stride();
  std::vector<std::uint32_t> d(static_cast<std::size_t>(stride)), c(d.size()), e(d.size());
  std::uint32_t* __restrict dd = d.data();
  std::uint32_t* __restrict cc = c.data();
  std::uint32_t* __restrict ee = e.data();
  for (int i = layer.first_row; i <= layer.last_row; ++i) {
    const std::uint32_t* top = integral.data32() + (i * stride_j - layer.half) * stride;
    hessian_row_differences(top, stride, p, dd, cc, ee);
    float* out = layer.det.ptr<float>(i);
    for (int j = layer.first_col; j <= layer.last_col; ++j) {
      const int x = j * stride_j - layer.half;
      const auto sum_xx = static_cast<std::int32_t>(dd[x + p[9]] - dd[x] - 3u * (dd[x + p[6]] - dd[x + p[3]]));
      const auto sum_yy = static_cast<std::int32_t>(cc[x + p[7]] - cc[x + p[2]]);
      const auto sum_xy = static_cast<std::int32_t>(ee[x + p[4]] - ee[x + p[1]] - ee[x + p[8]] + ee[x + p[5]]);
      const float dxx = static_cast<float>(sum_xx) * lobe_weight;
      const float dyy = static_cast<float>(sum_yy) * lobe_weight;
      const float dxy = static_cast<float>(sum_xy) * xy_weight;
      out[j] = dxx * dyy - 0.81f * dxy * dxy;  // unit is 1 for 8-bit images
    }
  }
  return true;
}

ResponseLayer compute_layer(const IntegralImage& integral, int size, int step, cv::Size grid) {
  ResponseLayer layer;
  layer.size = size;
  layer.half = (size - step) / 2;
  layer.det = cv::Mat_<float>::zeros(grid);
  layer.first_col = (layer.half + step - 1) / step;
  layer.first_row = layer.first_col;
  layer.last_col = std::min(grid.width - 1, (integral.width() - size + layer.half) / step);
  layer.last_row = std::min(grid.height - 1, (integral.height() - size + layer.half) / step);
  if (layer.last_col < layer.first_col || layer.last_row < layer.first_row) return layer;

  // The sampling step as a compile-time constant for the usual octaves lets
  // the compiler vectorise the inner loop with fixed strides. 8-bit images
  // use the 32-bit table (boxes up to side 2900 cannot exceed 2^31).
  const bool use_32bit = integral.data32() != nullptr && size < 2900;
  switch (step) {
    case 1:
      if (!(use_32bit && fill_layer32_rows<1>(integral, step, layer)))
        use_32bit ? fill_layer32<1>(integral, step, layer) : fill_layer<1>(integral, step, layer);
      break;
    case 2:
      if (!(use_32bit && fill_layer32_rows<2>(integral, step, layer)))
        use_32bit ? fill_layer32<2>(integral, step, layer) : fill_layer<2>(integral, step, layer);
      break;
    default:
      if (!(use_32bit && fill_layer32_rows<0>(integral, step, layer)))
        use_32bit ? fill_layer32<0>(integral, step, layer) : fill_layer<0>(integral, step, layer);
      break;
  }
  return layer;
}

bool is_strict_maximum(const ResponseLayer* layers, int layer, int i, int j) {
  const float value = layers[layer].det(i, j);
  // Own layer first: its 8 neighbours reject most candidates (the result does
  // not depend on the order).
  for (const int l : {layer, layer - 1, layer + 1})
    for (int di = -1; di <= 1; ++di) {
      const float* row = layers[l].det.ptr<float>(i + di);
      for (int dj = -1; dj <= 1; ++dj) {
        if (l == layer && di == 0 && dj == 0) continue;
        if (!(value > row[j + dj])) return false;
      }
    }
  return true;
}

// Fits a 3D quadratic to the 3x3x3 neighbourhood (finite differences) and
// returns the offset of its extremum in (x, y, layer) sample units, and the
// interpolated response. False when the fit is singular.
bool fit_quadratic(const ResponseLayer* layers, int layer, int i, int j, cv::Vec3d& offset, double& response) {
  auto at = [&](int dl, int di, int dj) { return static_cast<double>(layers[layer + dl].det(i + di, j + dj)); };
  const double centre = at(0, 0, 0);
  const cv::Vec3d gradient((at(0, 0, 1) - at(0, 0, -1)) / 2, (at(0, 1, 0) - at(0, -1, 0)) / 2,
                           (at(1, 0, 0) - at(-1, 0, 0)) / 2);
  const double xx = at(0, 0, 1) - 2 * centre + at(0, 0, -1);
  const double yy = at(0, 1, 0) - 2 * centre + at(0, -1, 0);
  const double ss = at(1, 0, 0) - 2 * centre + at(-1, 0, 0);
  const double xy = (at(0, 1, 1) - at(0, 1, -1) - at(0, -1, 1) + at(0, -1, -1)) / 4;
  const double xs = (at(1, 0, 1) - at(1, 0, -1) - at(-1, 0, 1) + at(-1, 0, -1)) / 4;
  const double ys = (at(1, 1, 0) - at(1, -1, 0) - at(-1, 1, 0) + at(-1, -1, 0)) / 4;
  const cv::Matx33d hessian(xx, xy, xs, xy, yy, ys, xs, ys, ss);
  cv::Vec3d solution;
  if (!cv::solve(hessian, -gradient, solution, cv::DECOMP_LU)) return false;
  offset = solution;
  response = centre + 0.5 * gradient.dot(solution);
  return true;
}

}  // namespace

std::vector<cv::KeyPoint> detect_fast_hessian(const IntegralImage& integral, const DetectorParams& params,
                                              const cv::Mat& mask) {
  std::vector<cv::KeyPoint> keypoints;
  const int filters_per_octave = params.octave_layers + 2;
  // The threshold as a float no larger than it, for the float pre-test.
  auto threshold_below = static_cast<float>(params.hessian_threshold);
  if (static_cast<double>(threshold_below) > params.hessian_threshold)
    threshold_below = std::nextafter(threshold_below, -std::numeric_limits<float>::infinity());
  std::vector<std::uint8_t> candidate(static_cast<std::size_t>(integral.width() + 2));
  for (int octave = 0; octave < params.octaves; ++octave) {
    const int step = 1 << octave;
    const cv::Size grid(integral.width() / step + 1, integral.height() / step + 1);
    std::vector<ResponseLayer> layers;
    for (int l = 0; l < filters_per_octave; ++l)
      layers.push_back(compute_layer(integral, (9 + 6 * l) << octave, step, grid));
    const ResponseLayer& largest = layers.back();
    if (largest.last_col - largest.first_col < 2 || largest.last_row - largest.first_row < 2) break;

    const double centre_offset = (step - 1) / 2.0;
    const double size_increment = 6.0 * step;
    for (int l = 1; l + 1 < filters_per_octave; ++l) {
      // The largest neighbour layer fits least: search where its 3x3 fits.
      const ResponseLayer& above = layers[static_cast<std::size_t>(l) + 1];
      const cv::Mat_<float>& det = layers[static_cast<std::size_t>(l)].det;
      for (int i = above.first_row + 1; i < above.last_row; ++i) {
        const float* row = det.ptr<float>(i);
        // A branch-free (vectorising) pre-test of every sample against the
        // threshold and its 4 neighbours in the layer leaves few candidates
        // for the exact tests below; it only ever lets more through.
        const float* up = det.ptr<float>(i - 1);
        const float* down = det.ptr<float>(i + 1);
        for (int j = above.first_col + 1; j < above.last_col; ++j) {
          const float v = row[j];
          candidate[static_cast<std::size_t>(j)] = static_cast<std::uint8_t>(
              (v >= threshold_below) & (v > row[j - 1]) & (v > row[j + 1]) & (v > up[j]) & (v > down[j]));
        }
        for (int j = above.first_col + 1; j < above.last_col; ++j) {
          if (candidate[static_cast<std::size_t>(j)] == 0) continue;
          if (!(row[j] > params.hessian_threshold)) continue;
          if (!is_strict_maximum(layers.data(), l, i, j)) continue;
          cv::Vec3d offset;
          double response = 0;
          if (!fit_quadratic(layers.data(), l, i, j, offset, response)) continue;
          // The paper keeps the fit only if the extremum stays within half a
          // sample of the maximum (OpenCV accepts up to one sample).
          if (std::abs(offset[0]) > 0.5 || std::abs(offset[1]) > 0.5 || std::abs(offset[2]) > 0.5) continue;
          const float x = static_cast<float>((j + offset[0]) * step + centre_offset);
          const float y = static_cast<float>((i + offset[1]) * step + centre_offset);
          if (!mask.empty()) {
            const int mx = std::clamp(static_cast<int>(std::lround(x)), 0, mask.cols - 1);
            const int my = std::clamp(static_cast<int>(std::lround(y)), 0, mask.rows - 1);
            if (mask.at<std::uint8_t>(my, mx) == 0) continue;
          }
          const ResponseLayer& layer = layers[static_cast<std::size_t>(l)];
          const BoxHessian h = box_hessian(integral, j * step - layer.half, i * step - layer.half, layer.size);
          const double trace = h.dxx + h.dyy;
          const int laplacian_sign = (trace > 0) - (trace < 0);
          keypoints.emplace_back(x, y, static_cast<float>(layer.size + offset[2] * size_increment), -1.f,
                                 static_cast<float>(response), octave, laplacian_sign);
        }
      }
    }
  }
  std::stable_sort(keypoints.begin(), keypoints.end(),
                   [](const cv::KeyPoint& a, const cv::KeyPoint& b) { return a.response > b.response; });
  return keypoints;
}

// ---------------------------------------------------------------------------
// Haar wavelets

namespace {

// Unchecked Haar responses (the wavelet lies inside the image), raw units.
inline HaarResponse haar_inside(const IntegralImage& integral, int left, int top, int size) {
  // The two wavelets need 8 corners of the 3x3 grid (left, middle, right) x
  // (top, middle, bottom) of the table: load each once.
  const int half = size / 2;
  const int w = integral.stride();
  const double* t = integral.data() + top * w + left;
  const double* m = t + half * w;
  const double* b = t + size * w;
  const double t0 = t[0], t1 = t[half], t2 = t[size];
  const double m0 = m[0], m2 = m[size];
  const double b0 = b[0], b1 = b[half], b2 = b[size];
  const double inv_area = 1.0 / (half * size);
  const double left_half = b1 - t1 - b0 + t0, right_half = b2 - t2 - b1 + t1;
  const double top_half = m2 - t2 - m0 + t0, bottom_half = b2 - m2 - b0 + m0;
  return {(right_half - left_half) * inv_area, (bottom_half - top_half) * inv_area};
}

// The same on the 32-bit table of an 8-bit image, in float: the differences
// of half sums are exact as 32-bit integers (wrapping, see data32()) for
// wavelets up to side 2900; as float they keep 24 significant bits (exact up
// to side 512). Half the memory of the double table and twice the SIMD width.
struct HaarResponseF {
  float dx = 0, dy = 0;
};
inline HaarResponseF haar_inside32(const std::uint32_t* table, int stride, int left, int top, int size,
                                   float inv_area) {
  const int half = size / 2;
  const std::uint32_t* t = table + top * stride + left;
  const std::uint32_t* m = t + half * stride;
  const std::uint32_t* b = t + size * stride;
  const std::uint32_t t0 = t[0], t1 = t[half], t2 = t[size];
  const std::uint32_t m0 = m[0], m2 = m[size];
  const std::uint32_t b0 = b[0], b1 = b[half], b2 = b[size];
  // (right - left) = (b2 - t2 - b1 + t1) - (b1 - t1 - b0 + t0), likewise (bottom - top).
  const auto dx = static_cast<std::int32_t>(b2 - t2 - 2 * b1 + 2 * t1 + b0 - t0);
  const auto dy = static_cast<std::int32_t>(b2 - 2 * m2 + t2 - b0 + 2 * m0 - t0);
  return {static_cast<float>(dx) * inv_area, static_cast<float>(dy) * inv_area};
}

// Haar responses of a wavelet inside the image in raw units (as
// haar_clipped): the 32-bit float path for 8-bit images, the double table for
// 16-bit ones.
// inv_area = 1 / (size / 2 * size), computed once per keypoint by the caller.
inline HaarResponseF haar_inside_fast(const IntegralImage& integral, int left, int top, int size, float inv_area) {
  if (integral.data32() != nullptr && size < 2900)
    return haar_inside32(integral.data32(), integral.stride(), left, top, size, inv_area);
  const HaarResponse r = haar_inside(integral, left, top, size);
  return {static_cast<float>(r.dx), static_cast<float>(r.dy)};
}

inline double difference_or_zero(double a, double b) { return std::isnan(a) || std::isnan(b) ? 0.0 : a - b; }

// Side of a Haar wavelet of nominal side `nominal` (4s or 2s): even, >= 2.
inline int wavelet_side(double nominal) { return std::max(2, 2 * static_cast<int>(std::lround(nominal / 2))); }

}  // namespace

HaarResponse haar_clipped(const IntegralImage& integral, int left, int top, int size) {
  const int half = size / 2;
  // Mean of the part of a box inside the image, NaN when none is.
  auto clipped_mean = [&](int x0, int y0, int x1, int y1) {
    int area = 0;
    const double sum = integral.clipped_box_sum(x0, y0, x1, y1, area);
    return area > 0 ? sum / area : std::nan("");
  };
  const double left_half = clipped_mean(left, top, left + half, top + size);
  const double right_half = clipped_mean(left + half, top, left + size, top + size);
  const double top_half = clipped_mean(left, top, left + size, top + half);
  const double bottom_half = clipped_mean(left, top + half, left + size, top + size);
  return {difference_or_zero(right_half, left_half), difference_or_zero(bottom_half, top_half)};
}

// ---------------------------------------------------------------------------
// Orientation

namespace {

struct OrientationSample {
  int i, j;  // grid offsets in units of s
  float weight;
};

// The 113 grid points of spacing s inside the circle of radius 6s (i^2 + j^2
// <= 36), with the Gaussian weight of sigma 2s.
constexpr int kOrientationSamples = 113;
const std::array<OrientationSample, kOrientationSamples>& orientation_samples() {
  static const std::array<OrientationSample, kOrientationSamples> samples = [] {
    std::array<OrientationSample, kOrientationSamples> out{};
    std::size_t n = 0;
    for (int i = -6; i <= 6; ++i)
      for (int j = -6; j <= 6; ++j)
        if (i * i + j * j <= 36)
          out.at(n++) = {i, j, static_cast<float>(std::exp(-(i * i + j * j) / (2.0 * 2.0 * 2.0)))};
    if (n != out.size()) throw std::logic_error("surf: orientation sample count");
    return out;
  }();
  return samples;
}

constexpr double kPi = 3.14159265358979323846;

// atan2 in degrees [0, 360) by a polynomial in t = min/max of |x|, |y|
// (the odd minimax fit of atan on [0, 1], error < 1e-5 rad), in float and
// written with selects only, so that the loop over a keypoint's 113 samples
// vectorises. (0, 0) gives 0.
inline float fast_atan2_degrees(float y, float x) {
  const float ax = std::abs(x), ay = std::abs(y);
  const float big = std::max(ax, ay), small = std::min(ax, ay);
  const float t = big > 0.f ? small / big : 0.f, t2 = t * t;
  float a = t * (0.99997726f +
                 t2 * (-0.33262347f + t2 * (0.19354346f + t2 * (-0.11643287f + t2 * (0.05265332f + t2 * -0.01172120f)))));
  constexpr auto kPiF = static_cast<float>(kPi);
  a = ay > ax ? kPiF / 2 - a : a;
  a = x < 0 ? kPiF - a : a;
  a = y < 0 ? 2 * kPiF - a : a;
  const float degrees = a * static_cast<float>(180.0 / kPi);
  return degrees >= 360.f ? degrees - 360.f : degrees;
}

}  // namespace

float dominant_orientation(const IntegralImage& integral, const cv::KeyPoint& keypoint) {
  const double s = scale_of_size(keypoint.size);
  const int side = wavelet_side(4 * s);
  // Votes binned by direction in 5-degree bins: the pi/3 window then slides
  // bin by bin (OpenCV also steps by 5 degrees) with a running sum, instead
  // of sorting exact angles per keypoint (which cost 4x more). The angle
  // returned is that of the exact sum of the best window.
  constexpr int kBins = 72, kWindow = 12;
  constexpr float kBinsPerDegree = kBins / 360.f;
  // Three passes, so that the middle one (the arctangents) vectorises:
  // weighted responses of the samples whose wavelet lies inside the image,
  // their direction bins, then the votes. Samples of zero response vote
  // nothing, as before.
  std::array<float, kOrientationSamples> response_x, response_y;
  std::array<int, kOrientationSamples> bins;
  int count = 0;
  const double shift = (side - 1) / 2.0;
  const float inv_area = 1.f / static_cast<float>((side / 2) * side);
  for (const OrientationSample& sample : orientation_samples()) {
    const int left = cvRound(keypoint.pt.x + sample.j * s - shift);
    const int top = cvRound(keypoint.pt.y + sample.i * s - shift);
    if (left < 0 || top < 0 || left + side > integral.width() || top + side > integral.height()) continue;
    const HaarResponseF r = haar_inside_fast(integral, left, top, side, inv_area);
    response_x[static_cast<std::size_t>(count)] = r.dx * sample.weight;
    response_y[static_cast<std::size_t>(count)] = r.dy * sample.weight;
    ++count;
  }
  for (std::size_t k = 0; k < static_cast<std::size_t>(count); ++k)
    bins[k] = std::min(kBins - 1, static_cast<int>(fast_atan2_degrees(response_y[k], response_x[k]) * kBinsPerDegree));
  std::array<float, kBins> bin_x{}, bin_y{};
  for (std::size_t k = 0; k < static_cast<std::size_t>(count); ++k) {
    bin_x[static_cast<std::size_t>(bins[k])] += response_x[k];
    bin_y[static_cast<std::size_t>(bins[k])] += response_y[k];
  }
  float sum_x = 0, sum_y = 0;
  for (int b = 0; b < kWindow; ++b) {
    sum_x += bin_x[static_cast<std::size_t>(b)];
    sum_y += bin_y[static_cast<std::size_t>(b)];
  }
  float best_x = sum_x, best_y = sum_y, best = sum_x * sum_x + sum_y * sum_y;
  for (int start = 1; start < kBins; ++start) {  // window [start, start + kWindow) modulo kBins
    const auto leaving = static_cast<std::size_t>(start - 1);
    const auto entering = static_cast<std::size_t>((start + kWindow - 1) % kBins);
    sum_x += bin_x[entering] - bin_x[leaving];
    sum_y += bin_y[entering] - bin_y[leaving];
    const float magnitude = sum_x * sum_x + sum_y * sum_y;
    if (magnitude > best) {
      best = magnitude;
      best_x = sum_x;
      best_y = sum_y;
    }
  }
  if (!(best > 0.f)) return 0.f;  // no sample inside, or all responses zero
  double degrees = std::atan2(static_cast<double>(best_y), static_cast<double>(best_x)) * 180.0 / kPi;
  if (degrees < 0) degrees += 360.0;
  if (degrees >= 360.0) degrees -= 360.0;
  return static_cast<float>(degrees);
}

std::vector<std::size_t> top_to_bottom_order(const std::vector<cv::KeyPoint>& keypoints) {
  std::vector<std::size_t> order(keypoints.size());
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    const cv::Point2f& pa = keypoints[a].pt;
    const cv::Point2f& pb = keypoints[b].pt;
    return pa.y != pb.y ? pa.y < pb.y : (pa.x != pb.x ? pa.x < pb.x : a < b);
  });
  return order;
}

// ---------------------------------------------------------------------------
// Descriptor

namespace {

constexpr int kSamples = 20;  // 20 x 20 samples of spacing s: 4 x 4 subregions of 5 x 5

// Gaussian weights (sigma 3.3 s) of the 20 x 20 sample grid centred on the keypoint.
const std::array<float, kSamples * kSamples>& descriptor_weights() {
  static const std::array<float, kSamples * kSamples> weights = [] {
    std::array<float, kSamples * kSamples> out{};
    for (int i = 0; i < kSamples; ++i)
      for (int j = 0; j < kSamples; ++j) {
        const double u = j - 9.5, v = i - 9.5;
        out[static_cast<std::size_t>(i * kSamples + j)] =
            static_cast<float>(std::exp(-(u * u + v * v) / (2 * 3.3 * 3.3)));
      }
    return out;
  }();
  return weights;
}

// Adds one rotated, weighted response to its subregion's bins.
inline void accumulate(float* bins, float rx, float ry, bool extended) {
  if (!extended) {
    bins[0] += rx;
    bins[1] += ry;
    bins[2] += std::abs(rx);
    bins[3] += std::abs(ry);
    return;
  }
  float* x_bins = ry >= 0 ? bins : bins + 2;  // dx split by the sign of dy
  x_bins[0] += rx;
  x_bins[1] += std::abs(rx);
  float* y_bins = rx >= 0 ? bins + 4 : bins + 6;  // dy split by the sign of dx
  y_bins[0] += ry;
  y_bins[1] += std::abs(ry);
}

}  // namespace

void describe(const IntegralImage& integral, const cv::KeyPoint& keypoint, bool extended, bool upright, float* out) {
  const int length = descriptor_length(extended);
  const int bins_per_region = length / 16;
  const double s = scale_of_size(keypoint.size);
  const int side = wavelet_side(2 * s);
  const double theta = upright ? 0.0 : keypoint.angle * kPi / 180.0;
  const double c = std::cos(theta), sn = std::sin(theta);
  const int last_left = integral.width() - side, last_top = integral.height() - side;
  const auto& weights = descriptor_weights();
  const double corner_shift = (side - 1) / 2.0;
  const float inv_area = 1.f / static_cast<float>((side / 2) * side);
  // First the Haar responses of all 400 samples, then (a loop that
  // vectorises) their rotation into the keypoint's frame and weighting, then
  // the sums per subregion (keeps the bins out of the loop that reads the image).
  std::array<float, kSamples * kSamples> response_x, response_y;
  for (int i = 0; i < kSamples; ++i) {
    const double v = (i - 9.5) * s;
    for (int j = 0; j < kSamples; ++j) {
      const double u = (j - 9.5) * s;
      // u runs along the dominant direction (cos, sin), v across it (-sin, cos).
      const double px = keypoint.pt.x + u * c - v * sn;
      const double py = keypoint.pt.y + u * sn + v * c;
      const int left = cvRound(px - corner_shift);
      const int top = cvRound(py - corner_shift);
      const bool inside = left >= 0 && top >= 0 && left <= last_left && top <= last_top;
      const auto k = static_cast<std::size_t>(i * kSamples + j);
      if (inside) {
        const HaarResponseF r = haar_inside_fast(integral, left, top, side, inv_area);
        response_x[k] = r.dx;
        response_y[k] = r.dy;
      } else {
        const HaarResponse r = haar_clipped(integral, left, top, side);
        response_x[k] = static_cast<float>(r.dx);
        response_y[k] = static_cast<float>(r.dy);
      }
    }
  }
  const auto cf = static_cast<float>(c), sf = static_cast<float>(sn);
  for (std::size_t k = 0; k < response_x.size(); ++k) {
    const float dx = response_x[k], dy = response_y[k];
    response_x[k] = weights[k] * (dx * cf + dy * sf);
    response_y[k] = weights[k] * (-dx * sf + dy * cf);
  }
  // Subregion by subregion into local bins (kept in registers), visiting its
  // 5 x 5 samples row by row.
  for (int region = 0; region < 16; ++region) {
    std::array<float, 8> bins{};
    const int first_i = (region / 4) * 5, first_j = (region % 4) * 5;
    for (int i = first_i; i < first_i + 5; ++i)
      for (int j = first_j; j < first_j + 5; ++j) {
        const auto k = static_cast<std::size_t>(i * kSamples + j);
        accumulate(bins.data(), response_x[k], response_y[k], extended);
      }
    std::copy(bins.begin(), bins.begin() + bins_per_region, out + region * bins_per_region);
  }
  double squared = 0;
  for (int k = 0; k < length; ++k) squared += static_cast<double>(out[k]) * out[k];
  const float scale = static_cast<float>(1.0 / (std::sqrt(squared) + 1e-12));
  for (int k = 0; k < length; ++k) out[k] *= scale;
}

}  // namespace firebot::surf
