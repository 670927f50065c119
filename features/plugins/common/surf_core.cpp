#include "features/plugins/common/surf_core.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>

#include "core/cpu_features.h"
#include "core/error.h"

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace firebot::surf {

// ---------------------------------------------------------------------------
// Integral image

namespace {

// 8-bit boxes fit the 32-bit table's 31 bits below this side (2899^2 * 255 < 2^31).
constexpr int kMax32BitSide = 2900;

// Summed-area table of `image` into `table` ((rows+1) x (cols+1), row-major).
template <typename Pixel, typename Sum>
void build_table(const cv::Mat& image, Sum* table) {
  const int w = image.cols + 1;
  std::fill(table, table + w, Sum{0});
  for (int y = 0; y < image.rows; ++y) {
    const Pixel* in = image.ptr<Pixel>(y);
    const Sum* above = table + y * w;
    Sum* out = table + (y + 1) * w;
    Sum row_sum = 0;  // wraps on purpose in the 32-bit table (see data32())
    out[0] = 0;
    for (int x = 0; x < image.cols; ++x) {
      row_sum += in[x];
      out[x + 1] = above[x + 1] + row_sum;
    }
  }
}

}  // namespace

IntegralImage::IntegralImage(const cv::Mat& image) {
  if (image.empty()) throw ConfigError("surf: empty image");
  if (image.type() != CV_8UC1 && image.type() != CV_16UC1)
    throw ConfigError("surf: image must be CV_8UC1 or CV_16UC1 (got " + std::to_string(image.channels()) +
                      " channel(s), depth code " + std::to_string(image.depth()) + ")");
  width_ = image.cols;
  height_ = image.rows;
  const bool eight_bit = image.depth() == CV_8U;
  unit_ = eight_bit ? 1.0 : 255.0 / 65535.0;
  if (eight_bit) {
    sum32_.create(height_ + 1, width_ + 1, CV_32S);
    data32_ = sum32_.ptr<std::uint32_t>();
    build_table<std::uint8_t>(image, sum32_.ptr<std::uint32_t>());
  }
  if (!eight_bit || std::max(width_, height_) >= kMax32BitSide) {
    sum_.create(height_ + 1, width_ + 1, CV_64F);
    if (eight_bit)
      build_table<std::uint8_t>(image, sum_.ptr<double>());
    else
      build_table<std::uint16_t>(image, sum_.ptr<double>());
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

// Weighted box sums of a filter whose top-left corner is at `corner` in the
// double table, or in the 32-bit table (each box difference exact as a 32-bit
// integer, then the same double arithmetic: both give the same value).
template <std::size_t N>
inline double apply_filter(const Filter<N>& filter, const double* corner) {
  double response = 0.0;
  for (const FlatBox& box : filter)
    response += box.weight *
                (corner[box.bottom_right] - corner[box.top_right] - corner[box.bottom_left] + corner[box.top_left]);
  return response;
}
template <std::size_t N>
inline double apply_filter(const Filter<N>& filter, const std::uint32_t* corner) {
  double response = 0.0;
  for (const FlatBox& box : filter)
    response += box.weight * static_cast<std::int32_t>(corner[box.bottom_right] - corner[box.top_right] -
                                                       corner[box.bottom_left] + corner[box.top_left]);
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

struct HessianFilters {
  Filter<2> dxx, dyy;
  Filter<4> dxy;
  HessianFilters(int size, int stride)
      : dxx(merge_lobes(kDxxPattern, size, stride)),
        dyy(merge_lobes(kDyyPattern, size, stride)),
        dxy(scale_pattern(kDxyPattern, size, stride)) {}
};

}  // namespace

namespace {

BoxHessian apply_filters(const IntegralImage& integral, const HessianFilters& filters, int left, int top) {
  const int offset = top * integral.stride() + left;
  if (const double* table = integral.data()) {
    const double* corner = table + offset;
    return {apply_filter(filters.dxx, corner) * integral.unit(), apply_filter(filters.dyy, corner) * integral.unit(),
            apply_filter(filters.dxy, corner) * integral.unit()};
  }
  const std::uint32_t* corner = integral.data32() + offset;
  return {apply_filter(filters.dxx, corner) * integral.unit(), apply_filter(filters.dyy, corner) * integral.unit(),
          apply_filter(filters.dxy, corner) * integral.unit()};
}

}  // namespace

BoxHessian box_hessian(const IntegralImage& integral, int left, int top, int size) {
  return apply_filters(integral, HessianFilters(size, integral.stride()), left, top);
}

// ---------------------------------------------------------------------------
// Fast-Hessian detector

namespace {

// Where one filter size of an octave is evaluated on the octave's sample
// grid. Sample (i, j) is centred at pixel (j step + (step-1)/2, i step +
// (step-1)/2), so all filters of an octave share centres (odd sizes at step
// 1, even sizes at even steps); its filter's top-left pixel is
// (j step - half, i step - half).
struct LayerGeometry {
  int size = 0;
  int half = 0;                                                    // (size - step) / 2
  int first_col = 0, last_col = -1, first_row = 0, last_row = -1;  // where the filter fits (inclusive)
};

LayerGeometry layer_geometry(const IntegralImage& integral, int size, int step, cv::Size grid) {
  LayerGeometry g;
  g.size = size;
  g.half = (size - step) / 2;
  g.first_col = (g.half + step - 1) / step;
  g.first_row = g.first_col;
  g.last_col = std::min(grid.width - 1, (integral.width() - size + g.half) / step);
  g.last_row = std::min(grid.height - 1, (integral.height() - size + g.half) / step);
  return g;
}

// det(H) of one sample row of a layer on the 32-bit table of an 8-bit image,
// in float, row by row from three row-difference arrays, which read 10 table
// rows per sample row instead of 32 corners per sample. With
// p_k = round(k size / 9) the columns/rows of the 9x9 pattern and the filter
// corner at table row `top`, column c:
//   Dxx = [D(c+p9) - D(c) - 3 (D(c+p6) - D(c+p3))] / lobe,  D = A(top+p7) - A(top+p2)
//   Dyy = [C(c+p7) - C(c+p2)] / lobe,  C = A(top+p9) - A(top) - 3 (A(top+p6) - A(top+p3))
//   Dxy = [E(c+p4) - E(c+p1) - E(c+p8) + E(c+p5)] / xy_lobe,  E = (A(top+p4) - A(top+p1)) - (A(top+p8) - A(top+p5))
// (A = a row of the table). Both passes run over contiguous arrays and
// vectorise; all arithmetic wraps in 32 bits, and the final differences are
// the exact box sums (Dxx and Dyy as in merge_lobes). The rounded lobes are
// equal for every size 9 + 6k and its doublings (RowFilter checks).
struct RowFilter {
  int p[10];
  float lobe_weight, xy_weight;
};

RowFilter row_filter(int size) {
  RowFilter f{};
  const double ratio = size / 9.0;
  for (int k = 0; k < 10; ++k) f.p[k] = static_cast<int>(std::lround(ratio * k));
  const int* p = f.p;
  if (p[3] - p[0] != p[6] - p[3] || p[9] - p[6] != p[6] - p[3] || p[8] - p[5] != p[4] - p[1])
    throw std::logic_error("surf: unequal lobes for filter size " + std::to_string(size));
  f.lobe_weight = 1.f / static_cast<float>((p[6] - p[3]) * (p[7] - p[2]));
  f.xy_weight = 1.f / static_cast<float>((p[4] - p[1]) * (p[4] - p[1]));
  return f;
}

// The row pass decimated by the sampling step. Term k of the column pass of
// sample j reads its row-difference array at j step - half + p_k = (j + q_k)
// step + r_k with 0 <= r_k < step: the array's entries of residue r_k, stored
// contiguously (R[m] = D[m step + r_k]), at m = j + q_k. So the column pass
// reads contiguous arrays at every step, and the row pass computes only the
// residues some term reads (one per array at steps 1 and 2, where the layout
// of sizes 9 + 6k and doublings puts all of an array's terms on one parity),
// step times fewer entries than a full row each.
struct RowPlan {
  enum Array { kDd, kCc, kEe };
  struct Slot {
    Array array;
    int residue;
  };
  std::vector<Slot> slots;
  int columns = 0;  // entries per slot
  int slot_of_term[10] = {}, shift_of_term[10] = {};
};

RowPlan row_plan(const RowFilter& f, int step, int half, int stride) {
  RowPlan plan;
  plan.columns = (stride + step - 1) / step;
  // dd (Dxx) reads terms 0, 3, 6, 9; cc (Dyy) 2, 7; ee (Dxy) 1, 4, 5, 8.
  constexpr int kTermsUsed[10] = {0, 3, 6, 9, 2, 7, 1, 4, 5, 8};
  constexpr RowPlan::Array kArrayOfUse[10] = {RowPlan::kDd, RowPlan::kDd, RowPlan::kDd, RowPlan::kDd, RowPlan::kCc,
                                              RowPlan::kCc, RowPlan::kEe, RowPlan::kEe, RowPlan::kEe, RowPlan::kEe};
  for (int u = 0; u < 10; ++u) {
    const int k = kTermsUsed[u];
    const int offset = f.p[k] - half;
    const int residue = ((offset % step) + step) % step;
    const int shift = (offset - residue) / step;
    std::size_t slot = 0;
    while (slot < plan.slots.size() &&
           !(plan.slots[slot].array == kArrayOfUse[u] && plan.slots[slot].residue == residue))
      ++slot;
    if (slot == plan.slots.size()) plan.slots.push_back({kArrayOfUse[u], residue});
    plan.slot_of_term[k] = static_cast<int>(slot);
    plan.shift_of_term[k] = shift;
  }
  return plan;
}

// One sample row: the row pass into the plan's slots, then the column pass
// over the samples j in [first_col, last_col].
template <int kStep>
[[gnu::always_inline]] inline void det_row32_body(const std::uint32_t* top, int stride, const RowFilter& f,
                                                  const RowPlan& plan, int step, int first_col, int last_col,
                                                  std::uint32_t* __restrict scratch, float* __restrict out) {
  const int* p = f.p;
  const std::uint32_t *a0 = top, *a1 = top + p[1] * stride, *a2 = top + p[2] * stride, *a3 = top + p[3] * stride,
                      *a4 = top + p[4] * stride, *a5 = top + p[5] * stride, *a6 = top + p[6] * stride,
                      *a7 = top + p[7] * stride, *a8 = top + p[8] * stride, *a9 = top + p[9] * stride;
  const int step_m = kStep > 0 ? kStep : step;
  for (std::size_t s = 0; s < plan.slots.size(); ++s) {
    const RowPlan::Slot slot = plan.slots[s];
    std::uint32_t* __restrict r = scratch + s * static_cast<std::size_t>(plan.columns);
    const int count = (stride - slot.residue + step_m - 1) / step_m;  // entries m with m step + residue < stride
    const int base = slot.residue;
    switch (slot.array) {
      case RowPlan::kDd:
        for (int m = 0; m < count; ++m) {
          const int x = m * step_m + base;
          r[m] = a7[x] - a2[x];
        }
        break;
      case RowPlan::kCc:
        for (int m = 0; m < count; ++m) {
          const int x = m * step_m + base;
          r[m] = a9[x] - a0[x] - 3u * (a6[x] - a3[x]);
        }
        break;
      case RowPlan::kEe:
        for (int m = 0; m < count; ++m) {
          const int x = m * step_m + base;
          r[m] = (a4[x] - a1[x]) - (a8[x] - a5[x]);
        }
        break;
    }
  }
  // Term k of sample first_col + n is terms[k][n] (first_col + shift >= 0:
  // every filter that fits starts inside the row).
  const std::uint32_t* terms[10];
  for (int k = 0; k < 10; ++k)
    terms[k] = scratch + static_cast<std::size_t>(plan.slot_of_term[k]) * static_cast<std::size_t>(plan.columns) +
               (first_col + plan.shift_of_term[k]);
  const std::uint32_t *t0 = terms[0], *t1 = terms[1], *t2 = terms[2], *t3 = terms[3], *t4 = terms[4],
                      *t5 = terms[5], *t6 = terms[6], *t7 = terms[7], *t8 = terms[8], *t9 = terms[9];
  const float lobe_weight = f.lobe_weight, xy_weight = f.xy_weight;
  float* __restrict o = out + first_col;
  const int samples = last_col - first_col + 1;
  for (int n = 0; n < samples; ++n) {
    const auto sum_xx = static_cast<std::int32_t>(t9[n] - t0[n] - 3u * (t6[n] - t3[n]));
    const auto sum_yy = static_cast<std::int32_t>(t7[n] - t2[n]);
    const auto sum_xy = static_cast<std::int32_t>(t4[n] - t1[n] - t8[n] + t5[n]);
    const float dxx = static_cast<float>(sum_xx) * lobe_weight;
    const float dyy = static_cast<float>(sum_yy) * lobe_weight;
    const float dxy = static_cast<float>(sum_xy) * xy_weight;
    o[n] = dxx * dyy - 0.81f * dxy * dxy;  // unit is 1 for 8-bit images
  }
}

using DetRow32 = void (*)(const std::uint32_t*, int, const RowFilter&, const RowPlan&, int, int, int, std::uint32_t*,
                          float*);

template <int kStep>
void det_row32_default(const std::uint32_t* top, int stride, const RowFilter& f, const RowPlan& plan, int step,
                       int first_col, int last_col, std::uint32_t* scratch, float* out) {
  det_row32_body<kStep>(top, stride, f, plan, step, first_col, last_col, scratch, out);
}

// The same code compiled for AVX2 (twice the vector width of the SSE2
// baseline), used when the CPU has it. AVX2 only, no FMA: the compiler may
// not contract a * b - c into one rounding, so both give identical floats.
#if defined(__x86_64__) && defined(__GNUC__)
template <int kStep>
__attribute__((target("avx2"))) void det_row32_avx2(const std::uint32_t* top, int stride, const RowFilter& f,
                                                    const RowPlan& plan, int step, int first_col, int last_col,
                                                    std::uint32_t* scratch, float* out) {
  det_row32_body<kStep>(top, stride, f, plan, step, first_col, last_col, scratch, out);
}
template <int kStep>
DetRow32 pick_det_row32() {
  return cpu_has_avx2() ? &det_row32_avx2<kStep> : &det_row32_default<kStep>;
}
#else
template <int kStep>
DetRow32 pick_det_row32() {
  return &det_row32_default<kStep>;
}
#endif

// One layer's det(H), computed row by row into a ring of three rows: the
// non-maximum suppression at sample row i reads rows i-1, i, i+1 of three
// adjacent layers, so an octave needs 3 rows per layer (in cache) instead of
// whole layers (megabytes of fresh memory per frame).
class LayerRows {
 public:
  LayerRows(const IntegralImage& integral, int size, int step, cv::Size grid)
      : integral_(&integral),
        geometry_(layer_geometry(integral, size, step, grid)),
        filters_(size, integral.stride()),
        step_(step),
        width_(grid.width),
        ring_(3 * static_cast<std::size_t>(grid.width), 0.f) {
    if (integral.data32() != nullptr && size < kMax32BitSide) {
      row_filter_ = row_filter(size);
      plan_ = row_plan(row_filter_, step, geometry_.half, integral.stride());
      scratch_.resize(plan_.slots.size() * static_cast<std::size_t>(plan_.columns));
      det_row32_ = step == 1 ? pick_det_row32<1>() : step == 2 ? pick_det_row32<2>() : pick_det_row32<0>();
    }
  }

  const LayerGeometry& geometry() const { return geometry_; }
  // box_hessian of this layer's filter with its top-left pixel at (left, top).
  BoxHessian hessian_at(int left, int top) const { return apply_filters(*integral_, filters_, left, top); }
  // Row i, valid for the last three rows computed.
  const float* row(int i) const { return ring_.data() + static_cast<std::size_t>(i % 3) * width_; }
  float at(int i, int j) const { return row(i)[j]; }

  // Computes the rows up to `i` (at most last_row) not computed yet, from `first` on.
  void compute_up_to(int i, int first) {
    if (next_row_ < 0) next_row_ = std::max(first, geometry_.first_row);
    for (; next_row_ <= std::min(i, geometry_.last_row); ++next_row_) compute(next_row_);
  }

 private:
  void compute(int i) {
    float* out = ring_.data() + static_cast<std::size_t>(i % 3) * width_;
    const LayerGeometry& g = geometry_;
    const int stride = integral_->stride();
    const int table_row = i * step_ - g.half;
    if (det_row32_ != nullptr) {
      det_row32_(integral_->data32() + table_row * stride, stride, row_filter_, plan_, step_, g.first_col, g.last_col,
                 scratch_.data(), out);
      return;
    }
    // The double table (16-bit images, very large 8-bit ones): fixed
    // offsets from the filter corner, no bounds checks in the inner loop.
    const HessianFilters& filters = filters_;
    const double unit2 = integral_->unit() * integral_->unit();
    const double* row_corner = integral_->data() + table_row * stride - g.half;
    for (int j = g.first_col; j <= g.last_col; ++j) {
      const double* corner = row_corner + j * step_;
      const double dxx = apply_filter(filters.dxx, corner);
      const double dyy = apply_filter(filters.dyy, corner);
      const double dxy = apply_filter(filters.dxy, corner);
      out[j] = static_cast<float>((dxx * dyy - 0.81 * dxy * dxy) * unit2);
    }
  }

  const IntegralImage* integral_;
  LayerGeometry geometry_;
  HessianFilters filters_;
  int step_;
  std::size_t width_;
  std::vector<float> ring_;
  int next_row_ = -1;
  RowFilter row_filter_{};
  RowPlan plan_;
  std::vector<std::uint32_t> scratch_;  // the plan's row-difference arrays
  DetRow32 det_row32_ = nullptr;
};

bool is_strict_maximum(const std::vector<LayerRows>& layers, int layer, int i, int j) {
  const float value = layers[static_cast<std::size_t>(layer)].at(i, j);
  // Own layer first: its 8 neighbours reject most candidates (the result does
  // not depend on the order).
  for (const int l : {layer, layer - 1, layer + 1})
    for (int di = -1; di <= 1; ++di) {
      const float* row = layers[static_cast<std::size_t>(l)].row(i + di);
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
bool fit_quadratic(const std::vector<LayerRows>& layers, int layer, int i, int j, cv::Vec3d& offset,
                   double& response) {
  auto at = [&](int dl, int di, int dj) {
    return static_cast<double>(layers[static_cast<std::size_t>(layer + dl)].at(i + di, j + dj));
  };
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

// What the search of one octave needs besides its layers.
struct OctaveSearch {
  const IntegralImage& integral;
  const DetectorParams& params;
  const cv::Mat& mask;
  int octave, step;
  float threshold_below;  // the threshold as a float no larger than it, for the pre-test
};

// The exact tests, the interpolation and the keypoint of a pre-tested sample.
void examine_candidate(const OctaveSearch& search, const std::vector<LayerRows>& layers, int l, int i, int j,
                       std::vector<cv::KeyPoint>& keypoints) {
  const LayerRows& layer = layers[static_cast<std::size_t>(l)];
  const float* row = layer.row(i);
  const int step = search.step;
  const double centre_offset = (step - 1) / 2.0;
  const double size_increment = 6.0 * step;
  if (!(row[j] > search.params.hessian_threshold)) return;
  if (!is_strict_maximum(layers, l, i, j)) return;
  cv::Vec3d offset;
  double response = 0;
  if (!fit_quadratic(layers, l, i, j, offset, response)) return;
  // The paper keeps the fit only if the extremum stays within half a
  // sample of the maximum (OpenCV accepts up to one sample).
  if (std::abs(offset[0]) > 0.5 || std::abs(offset[1]) > 0.5 || std::abs(offset[2]) > 0.5) return;
  const float x = static_cast<float>((j + offset[0]) * step + centre_offset);
  const float y = static_cast<float>((i + offset[1]) * step + centre_offset);
  if (!search.mask.empty()) {
    const int mx = std::clamp(static_cast<int>(std::lround(x)), 0, search.mask.cols - 1);
    const int my = std::clamp(static_cast<int>(std::lround(y)), 0, search.mask.rows - 1);
    if (search.mask.at<std::uint8_t>(my, mx) == 0) return;
  }
  const LayerGeometry& g = layer.geometry();
  const BoxHessian h = layer.hessian_at(j * step - g.half, i * step - g.half);
  const double trace = h.dxx + h.dyy;
  const int laplacian_sign = (trace > 0) - (trace < 0);
  keypoints.emplace_back(x, y, static_cast<float>(g.size + offset[2] * size_increment), -1.f,
                         static_cast<float>(response), search.octave, laplacian_sign);
}

// The keypoints of middle layer l at sample row i (appended in column order).
void search_row(const OctaveSearch& search, const std::vector<LayerRows>& layers, int l, int i,
                std::vector<cv::KeyPoint>& keypoints) {
  const LayerGeometry& above = layers[static_cast<std::size_t>(l) + 1].geometry();
  const LayerRows& layer = layers[static_cast<std::size_t>(l)];
  const float* row = layer.row(i);
  const float* up = layer.row(i - 1);
  const float* down = layer.row(i + 1);
  // A pre-test of every sample against the threshold and its 4 neighbours in
  // the layer (vectorised, four samples per comparison) leaves few
  // candidates for the exact tests; it only ever lets more through. The
  // largest neighbour layer fits least: search where its 3x3 fits.
  // Candidates are examined in increasing column order.
  const int first = above.first_col + 1, last = above.last_col - 1;
  const float threshold_below = search.threshold_below;
  int j = first;
#if defined(__SSE2__)
  const __m128 threshold = _mm_set1_ps(threshold_below);
  for (; j + 4 <= last + 1; j += 4) {
    const __m128 v = _mm_loadu_ps(row + j);
    __m128 pass = _mm_and_ps(_mm_cmpge_ps(v, threshold), _mm_cmpgt_ps(v, _mm_loadu_ps(row + j - 1)));
    pass = _mm_and_ps(pass, _mm_cmpgt_ps(v, _mm_loadu_ps(row + j + 1)));
    pass = _mm_and_ps(pass, _mm_cmpgt_ps(v, _mm_loadu_ps(up + j)));
    pass = _mm_and_ps(pass, _mm_cmpgt_ps(v, _mm_loadu_ps(down + j)));
    for (unsigned bits = static_cast<unsigned>(_mm_movemask_ps(pass)); bits != 0; bits &= bits - 1)
      examine_candidate(search, layers, l, i, j + std::countr_zero(bits), keypoints);
  }
#endif
  for (; j <= last; ++j) {
    const float v = row[j];
    if ((v >= threshold_below) & (v > row[j - 1]) & (v > row[j + 1]) & (v > up[j]) & (v > down[j]))
      examine_candidate(search, layers, l, i, j, keypoints);
  }
}

}  // namespace

std::vector<cv::KeyPoint> detect_fast_hessian(const IntegralImage& integral, const DetectorParams& params,
                                              const cv::Mat& mask) {
  std::vector<cv::KeyPoint> keypoints;
  const int filters_per_octave = params.octave_layers + 2;
  auto threshold_below = static_cast<float>(params.hessian_threshold);
  if (static_cast<double>(threshold_below) > params.hessian_threshold)
    threshold_below = std::nextafter(threshold_below, -std::numeric_limits<float>::infinity());
  for (int octave = 0; octave < params.octaves; ++octave) {
    const int step = 1 << octave;
    const cv::Size grid(integral.width() / step + 1, integral.height() / step + 1);
    std::vector<LayerRows> layers;
    layers.reserve(static_cast<std::size_t>(filters_per_octave));
    for (int l = 0; l < filters_per_octave; ++l) layers.emplace_back(integral, (9 + 6 * l) << octave, step, grid);
    const LayerGeometry& largest = layers.back().geometry();
    if (largest.last_col - largest.first_col < 2 || largest.last_row - largest.first_row < 2) break;

    // Middle layer l is searched on the rows where layer l + 1 (larger, so it
    // fits least) has a row above and below; layer 2 fits best of those.
    const LayerGeometry& widest = layers[2].geometry();
    const int first_row = widest.first_row + 1, last_row = widest.last_row - 1;
    const OctaveSearch search{integral, params, mask, octave, step, threshold_below};
    // Keypoints per middle layer, each in row order, concatenated layer by
    // layer at the end (the order of the whole-layer search this replaced,
    // which the stable sort by response keeps for equal responses).
    std::vector<std::vector<cv::KeyPoint>> found(static_cast<std::size_t>(filters_per_octave));
    for (int i = first_row; i <= last_row; ++i) {
      for (LayerRows& layer : layers) layer.compute_up_to(i + 1, first_row - 1);
      for (int l = 1; l + 1 < filters_per_octave; ++l) {
        const LayerGeometry& above = layers[static_cast<std::size_t>(l) + 1].geometry();
        if (i > above.first_row && i < above.last_row)
          search_row(search, layers, l, i, found[static_cast<std::size_t>(l)]);
      }
    }
    for (const auto& layer_keypoints : found) keypoints.insert(keypoints.end(), layer_keypoints.begin(), layer_keypoints.end());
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

// Haar responses of the 400 wavelets on the 32-bit table, all inside the
// image: a loop of loads at fixed offsets from each wavelet's corner.
// Haar responses of `count` wavelets of one side on the 32-bit table, all
// inside the image, given by their top-left offsets in the table, as the
// exact integer differences of haar_inside32: a loop of loads at fixed
// offsets from each corner; the conversion to float (a loop that vectorises)
// is left to the caller. AVX2 gathers of the eight corners were slower on the
// project machine (9.4 vs 7.5 ms for 2065 descriptors).
void haar_many32(const std::uint32_t* table, int stride, const int* corners, std::size_t count, int side,
                 std::int32_t* __restrict dx, std::int32_t* __restrict dy) {
  const std::ptrdiff_t half = side / 2, full = side;
  const std::ptrdiff_t middle_row = half * stride, bottom_row = full * stride;
  for (std::size_t k = 0; k < count; ++k) {
    const std::uint32_t* t = table + corners[k];
    const std::uint32_t* m = t + middle_row;
    const std::uint32_t* b = t + bottom_row;
    const std::uint32_t t0 = t[0], t1 = t[half], t2 = t[full];
    const std::uint32_t m0 = m[0], m2 = m[full];
    const std::uint32_t b0 = b[0], b1 = b[half], b2 = b[full];
    dx[k] = static_cast<std::int32_t>(b2 - t2 - 2 * b1 + 2 * t1 + b0 - t0);
    dy[k] = static_cast<std::int32_t>(b2 - 2 * m2 + t2 - b0 + 2 * m0 - t0);
  }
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

// Their weights alone, for loops that vectorise.
const std::array<float, kOrientationSamples>& orientation_weights() {
  static const std::array<float, kOrientationSamples> weights = [] {
    std::array<float, kOrientationSamples> out{};
    for (std::size_t k = 0; k < out.size(); ++k) out[k] = orientation_samples()[k].weight;
    return out;
  }();
  return weights;
}

constexpr double kPi = 3.14159265358979323846;

// cond ? if_true : if_false on the bit patterns, without a branch. Written
// as a ?: the compiler moves an operand computed for one side only into a
// branch, and a floating-point operation there could raise an exception the
// other side would not, so the loop would keep the branch and not vectorise.
inline float pick(bool cond, float if_true, float if_false) {
  const std::int32_t mask = -static_cast<std::int32_t>(cond);
  return std::bit_cast<float>((std::bit_cast<std::int32_t>(if_true) & mask) |
                              (std::bit_cast<std::int32_t>(if_false) & ~mask));
}

// atan2 in degrees [0, 360) by a polynomial in t = min/max of |x|, |y|
// (the odd minimax fit of atan on [0, 1], error < 1e-5 rad), in float and
// without branches, so that the loop over a keypoint's 113 samples
// vectorises. (0, 0) gives 0.
inline float fast_atan2_degrees(float y, float x) {
  const float ax = std::abs(x), ay = std::abs(y);
  const float big = std::max(ax, ay), small = std::min(ax, ay);
  // small / max(big, denorm_min) is small / big for every big > 0 and 0 for
  // (0, 0), without a conditional division.
  const float t = small / std::max(big, std::numeric_limits<float>::denorm_min()), t2 = t * t;
  float a = t * (0.99997726f +
                 t2 * (-0.33262347f + t2 * (0.19354346f + t2 * (-0.11643287f + t2 * (0.05265332f + t2 * -0.01172120f)))));
  constexpr auto kPiF = static_cast<float>(kPi);
  a = pick(ay > ax, kPiF / 2 - a, a);
  a = pick(x < 0, kPiF - a, a);
  a = pick(y < 0, 2 * kPiF - a, a);
  const float degrees = a * static_cast<float>(180.0 / kPi);
  return pick(degrees >= 360.f, degrees - 360.f, degrees);
}

}  // namespace

namespace {

constexpr int kOrientationBins = 72;  // 5-degree bins

// The direction bin of every response: a loop of selects and arithmetic only,
// compiled for SSE2 and for AVX2 (no FMA, so both give the same bins).
[[gnu::always_inline]] inline void orientation_bins_body(const float* __restrict x, const float* __restrict y,
                                                         int count, int* __restrict bins) {
  constexpr float kBinsPerDegree = kOrientationBins / 360.f;
  for (int k = 0; k < count; ++k)
    bins[k] = std::min(kOrientationBins - 1, static_cast<int>(fast_atan2_degrees(y[k], x[k]) * kBinsPerDegree));
}
void orientation_bins_default(const float* x, const float* y, int count, int* bins) {
  orientation_bins_body(x, y, count, bins);
}
#if defined(__x86_64__) && defined(__GNUC__)
__attribute__((target("avx2"))) void orientation_bins_avx2(const float* x, const float* y, int count, int* bins) {
  orientation_bins_body(x, y, count, bins);
}
void orientation_bins(const float* x, const float* y, int count, int* bins) {
  cpu_has_avx2() ? orientation_bins_avx2(x, y, count, bins) : orientation_bins_default(x, y, count, bins);
}
#else
void orientation_bins(const float* x, const float* y, int count, int* bins) {
  orientation_bins_default(x, y, count, bins);
}
#endif

}  // namespace

float dominant_orientation(const IntegralImage& integral, const cv::KeyPoint& keypoint) {
  const double s = scale_of_size(keypoint.size);
  const int side = wavelet_side(4 * s);
  // Votes binned by direction in 5-degree bins: the pi/3 window then slides
  // bin by bin (OpenCV also steps by 5 degrees) with a running sum, instead
  // of sorting exact angles per keypoint (which cost 4x more). The angle
  // returned is that of the exact sum of the best window.
  constexpr int kBins = kOrientationBins, kWindow = 12;
  // Three passes, so that the middle one (the arctangents) vectorises:
  // weighted responses of the samples whose wavelet lies inside the image,
  // their direction bins, then the votes. Samples of zero response vote
  // nothing, as before.
  std::array<float, kOrientationSamples> response_x, response_y;
  std::array<int, kOrientationSamples> bins;
  int count = 0;
  const double shift = (side - 1) / 2.0;
  const float inv_area = 1.f / static_cast<float>((side / 2) * side);
  // The grid is separable: a wavelet's left column depends only on the
  // sample's column offset, its top row only on the row offset.
  std::array<int, 13> lefts, tops;
  std::array<bool, 13> column_inside, row_inside;
  for (int k = -6; k <= 6; ++k) {
    const auto n = static_cast<std::size_t>(k + 6);
    lefts[n] = cvRound(keypoint.pt.x + k * s - shift);
    tops[n] = cvRound(keypoint.pt.y + k * s - shift);
    column_inside[n] = lefts[n] >= 0 && lefts[n] + side <= integral.width();
    row_inside[n] = tops[n] >= 0 && tops[n] + side <= integral.height();
  }
  const bool table32 = integral.data32() != nullptr && side < kMax32BitSide;
  const bool all_inside = std::all_of(column_inside.begin(), column_inside.end(), [](bool b) { return b; }) &&
                          std::all_of(row_inside.begin(), row_inside.end(), [](bool b) { return b; });
  const bool corners_fit = static_cast<std::int64_t>(integral.height() + 1) * integral.stride() <
                           std::numeric_limits<std::int32_t>::max();
  if (table32 && all_inside && corners_fit) {
    // The usual case, in three short loops: corners, integer responses,
    // float responses (as haar_inside32, then times the weight).
    const auto& samples = orientation_samples();
    const auto& weights = orientation_weights();
    const int stride = integral.stride();
    std::array<int, kOrientationSamples> corners;
    for (std::size_t k = 0; k < kOrientationSamples; ++k)
      corners[k] = tops[static_cast<std::size_t>(samples[k].i + 6)] * stride +
                   lefts[static_cast<std::size_t>(samples[k].j + 6)];
    std::array<std::int32_t, kOrientationSamples> dx, dy;
    haar_many32(integral.data32(), stride, corners.data(), kOrientationSamples, side, dx.data(), dy.data());
    for (std::size_t k = 0; k < kOrientationSamples; ++k) {
      response_x[k] = static_cast<float>(dx[k]) * inv_area * weights[k];
      response_y[k] = static_cast<float>(dy[k]) * inv_area * weights[k];
    }
    count = kOrientationSamples;
  } else {
    for (const OrientationSample& sample : orientation_samples()) {
      const auto column = static_cast<std::size_t>(sample.j + 6), row = static_cast<std::size_t>(sample.i + 6);
      if (!column_inside[column] || !row_inside[row]) continue;
      const HaarResponseF r = table32
                                  ? haar_inside32(integral.data32(), integral.stride(), lefts[column], tops[row], side, inv_area)
                                  : haar_inside_fast(integral, lefts[column], tops[row], side, inv_area);
      response_x[static_cast<std::size_t>(count)] = r.dx * sample.weight;
      response_y[static_cast<std::size_t>(count)] = r.dy * sample.weight;
      ++count;
    }
  }
  orientation_bins(response_x.data(), response_y.data(), count, bins.data());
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
    const bool longer = magnitude > best;  // branch-free: which window wins is data, not a pattern
    best = pick(longer, magnitude, best);
    best_x = pick(longer, sum_x, best_x);
    best_y = pick(longer, sum_y, best_y);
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
  // dx split by the sign of dy, dy by the sign of dx, without branches (the
  // signs are random, so branches would be mispredicted half the time):
  // the other half adds +0, which changes no sum (the bins start at +0 and a
  // sum of them is never -0).
  const bool dy_positive = ry >= 0, dx_positive = rx >= 0;
  const float ax = std::abs(rx), ay = std::abs(ry);
  bins[0] += pick(dy_positive, rx, 0.f);
  bins[1] += pick(dy_positive, ax, 0.f);
  bins[2] += pick(dy_positive, 0.f, rx);
  bins[3] += pick(dy_positive, 0.f, ax);
  bins[4] += pick(dx_positive, ry, 0.f);
  bins[5] += pick(dx_positive, ay, 0.f);
  bins[6] += pick(dx_positive, 0.f, ry);
  bins[7] += pick(dx_positive, 0.f, ay);
}

// The descriptor's sample grid: keypoint centre, scale, rotation, and the
// shift from a wavelet's centre to its top-left pixel.
struct SampleGrid {
  double x, y, s, c, sn, corner_shift;
};
constexpr std::size_t kGridSamples = kSamples * kSamples;

// cvRound (nearest, ties to even: the SSE conversion in the default rounding
// mode). The AVX2 build uses nearbyint, which gives the same integers and
// compiles to vector rounding there (a library call without SSE4.1).
template <bool kVector>
inline int round_to_int(double value) {
  if constexpr (kVector)
    return static_cast<int>(std::nearbyint(value));
  else
    return cvRound(value);
}

// The top-left pixels of the 400 wavelets; true when all lie inside the
// image (left <= last_left, top <= last_top).
template <bool kVector>
[[gnu::always_inline]] inline bool sample_positions_body(const SampleGrid& g, int last_left, int last_top, int stride,
                                                         int* __restrict lefts, int* __restrict tops,
                                                         int* __restrict corners) {
  // u runs along the dominant direction (cos, sin), v across it (-sin, cos);
  // the products depend on one index each.
  double u_c[kSamples], u_sn[kSamples];
  for (int j = 0; j < kSamples; ++j) {
    const double u = (j - 9.5) * g.s;
    u_c[j] = u * g.c;
    u_sn[j] = u * g.sn;
  }
  int inside = 1;
  for (int i = 0; i < kSamples; ++i) {
    const double v = (i - 9.5) * g.s;
    const double v_sn = v * g.sn, v_c = v * g.c;
    for (int j = 0; j < kSamples; ++j) {
      const double px = g.x + u_c[j] - v_sn;
      const double py = g.y + u_sn[j] + v_c;
      const int k = i * kSamples + j;
      lefts[k] = round_to_int<kVector>(px - g.corner_shift);
      tops[k] = round_to_int<kVector>(py - g.corner_shift);
      // Used only when inside (then exact); unsigned, so an outside one wraps harmlessly.
      corners[k] = static_cast<int>(static_cast<unsigned>(tops[k]) * static_cast<unsigned>(stride) +
                                    static_cast<unsigned>(lefts[k]));
      inside &= static_cast<int>(lefts[k] >= 0) & static_cast<int>(tops[k] >= 0) &
                static_cast<int>(lefts[k] <= last_left) & static_cast<int>(tops[k] <= last_top);
    }
  }
  return inside != 0;
}

bool sample_positions_default(const SampleGrid& g, int last_left, int last_top, int stride, int* lefts, int* tops,
                              int* corners) {
  return sample_positions_body<false>(g, last_left, last_top, stride, lefts, tops, corners);
}
#if defined(__x86_64__) && defined(__GNUC__)
__attribute__((target("avx2"))) bool sample_positions_avx2(const SampleGrid& g, int last_left, int last_top,
                                                           int stride, int* lefts, int* tops, int* corners) {
  return sample_positions_body<true>(g, last_left, last_top, stride, lefts, tops, corners);
}
#endif

// The top-left pixels of the 400 wavelets (and their offsets in the table,
// whose row length is `stride`); true when all lie inside the image.
bool sample_positions(const SampleGrid& g, int last_left, int last_top, int stride, int* lefts, int* tops,
                      int* corners) {
#if defined(__x86_64__) && defined(__GNUC__)
  if (cpu_has_avx2()) return sample_positions_avx2(g, last_left, last_top, stride, lefts, tops, corners);
#endif
  return sample_positions_default(g, last_left, last_top, stride, lefts, tops, corners);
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
  // First where the 400 wavelets lie, then their Haar responses, then (a
  // loop that vectorises) their rotation into the keypoint's frame and
  // weighting, then the sums per subregion.
  std::array<int, kGridSamples> lefts, tops, corners;
  const SampleGrid grid{keypoint.pt.x, keypoint.pt.y, s, c, sn, corner_shift};
  const bool all_inside =
      sample_positions(grid, last_left, last_top, integral.stride(), lefts.data(), tops.data(), corners.data());
  std::array<float, kGridSamples> response_x, response_y;
  const bool corners_fit = static_cast<std::int64_t>(integral.height() + 1) * integral.stride() <
                          std::numeric_limits<std::int32_t>::max();
  if (all_inside && corners_fit && integral.data32() != nullptr && side < kMax32BitSide) {
    std::array<std::int32_t, kGridSamples> dx, dy;
    haar_many32(integral.data32(), integral.stride(), corners.data(), kGridSamples, side, dx.data(), dy.data());
    for (std::size_t k = 0; k < kGridSamples; ++k) {
      response_x[k] = static_cast<float>(dx[k]) * inv_area;
      response_y[k] = static_cast<float>(dy[k]) * inv_area;
    }
  } else if (corners_fit && integral.data32() != nullptr && side < kMax32BitSide) {
    // Near the border: the wavelets inside as above (gathered into a list),
    // the others clipped.
    std::array<int, kGridSamples> inside_corners;
    std::array<std::uint16_t, kGridSamples> inside_index;
    std::size_t inside = 0;
    for (std::size_t k = 0; k < kGridSamples; ++k) {
      const int left = lefts[k], top = tops[k];
      if (left >= 0 && top >= 0 && left <= last_left && top <= last_top) {
        inside_corners[inside] = corners[k];
        inside_index[inside++] = static_cast<std::uint16_t>(k);
      } else {
        const HaarResponse r = haar_clipped(integral, left, top, side);
        response_x[k] = static_cast<float>(r.dx);
        response_y[k] = static_cast<float>(r.dy);
      }
    }
    std::array<std::int32_t, kGridSamples> dx, dy;
    haar_many32(integral.data32(), integral.stride(), inside_corners.data(), inside, side, dx.data(), dy.data());
    for (std::size_t n = 0; n < inside; ++n) {
      response_x[inside_index[n]] = static_cast<float>(dx[n]) * inv_area;
      response_y[inside_index[n]] = static_cast<float>(dy[n]) * inv_area;
    }
  } else {
    for (std::size_t k = 0; k < kGridSamples; ++k) {
      const int left = lefts[k], top = tops[k];
      if (left >= 0 && top >= 0 && left <= last_left && top <= last_top) {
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
