#include "features/l2_match.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#endif

#include "core/cpu_features.h"
#include "features/nearest_rows.h"
#include "core/error.h"

namespace firebot::l2 {
namespace {

constexpr int kLanes = 8;  // independent partial sums per row: one AVX register, two SSE ones
constexpr int kBlock = 8;  // query rows compared with each train row at once

// The partial sums in a fixed order, so that every path gives the same bits.
[[gnu::always_inline]] inline float reduce(const float* acc) {
  return ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7]));
}

[[gnu::always_inline]] inline float tail_sum(const float* a, const float* b, int from, int size) {
  float sum = 0.0f;
  for (int k = from; k < size; ++k) {
    const float d = a[k] - b[k];
    sum += d * d;
  }
  return sum;
}

[[gnu::always_inline]] inline float ssd(const float* a, const float* b, int size) {
  float acc[kLanes] = {};
  int k = 0;
  for (; k + kLanes <= size; k += kLanes)
    for (int l = 0; l < kLanes; ++l) {
      const float d = a[k + l] - b[k + l];
      acc[l] += d * d;
    }
  return reduce(acc) + tail_sum(a, b, k, size);
}

// Squared distances of kBlock query rows to every train row, out[r * n + t];
// each train row is read once for the whole block. Per (row, train row) the
// additions are those of ssd(), in the same order, on every path below.
#if defined(__x86_64__) && defined(__GNUC__)
// SSE2 (every x86-64): the eight lanes as two 4-float registers per row.
void block_distances_sse2(const float* const* q, const cv::Mat& train, float* out) {
  const int n = train.rows, size = train.cols;
  for (int t = 0; t < n; ++t) {
    const float* b = train.ptr<float>(t);
    __m128 lo[kBlock], hi[kBlock];
    for (int r = 0; r < kBlock; ++r) lo[r] = hi[r] = _mm_setzero_ps();
    int k = 0;
    for (; k + kLanes <= size; k += kLanes) {
      const __m128 b_lo = _mm_loadu_ps(b + k), b_hi = _mm_loadu_ps(b + k + 4);
      for (int r = 0; r < kBlock; ++r) {
        const __m128 d_lo = _mm_sub_ps(_mm_loadu_ps(q[r] + k), b_lo);
        const __m128 d_hi = _mm_sub_ps(_mm_loadu_ps(q[r] + k + 4), b_hi);
        lo[r] = _mm_add_ps(lo[r], _mm_mul_ps(d_lo, d_lo));
        hi[r] = _mm_add_ps(hi[r], _mm_mul_ps(d_hi, d_hi));
      }
    }
    for (int r = 0; r < kBlock; ++r) {
      alignas(16) float acc[kLanes];
      _mm_store_ps(acc, lo[r]);
      _mm_store_ps(acc + 4, hi[r]);
      out[r * n + t] = reduce(acc) + tail_sum(q[r], b, k, size);
    }
  }
}

// AVX2: the eight lanes in one register per row.
__attribute__((target("avx2"))) void block_distances_avx2(const float* const* q, const cv::Mat& train, float* out) {
  const int n = train.rows, size = train.cols;
  for (int t = 0; t < n; ++t) {
    const float* b = train.ptr<float>(t);
    __m256 acc8[kBlock];
    for (int r = 0; r < kBlock; ++r) acc8[r] = _mm256_setzero_ps();
    int k = 0;
    for (; k + kLanes <= size; k += kLanes) {
      const __m256 vb = _mm256_loadu_ps(b + k);
      for (int r = 0; r < kBlock; ++r) {
        const __m256 d = _mm256_sub_ps(_mm256_loadu_ps(q[r] + k), vb);
        acc8[r] = _mm256_add_ps(acc8[r], _mm256_mul_ps(d, d));  // no FMA: same bits as SSE2
      }
    }
    for (int r = 0; r < kBlock; ++r) {
      alignas(32) float acc[kLanes];
      _mm256_store_ps(acc, acc8[r]);
      out[r * n + t] = reduce(acc) + tail_sum(q[r], b, k, size);
    }
  }
}

void block_distances(const float* const* q, const cv::Mat& train, float* out) {
  if (cpu_has_avx2())
    block_distances_avx2(q, train, out);
  else
    block_distances_sse2(q, train, out);
}
#else
// Other CPUs: eight partial sums in an array, which compilers vectorise.
void block_distances(const float* const* q, const cv::Mat& train, float* out) {
  const int n = train.rows, size = train.cols;
  for (int t = 0; t < n; ++t) {
    const float* b = train.ptr<float>(t);
    float acc[kBlock][kLanes] = {};
    int k = 0;
    for (; k + kLanes <= size; k += kLanes)
      for (int r = 0; r < kBlock; ++r)
        for (int l = 0; l < kLanes; ++l) {
          const float d = q[r][k + l] - b[k + l];
          acc[r][l] += d * d;
        }
    for (int r = 0; r < kBlock; ++r) out[r * n + t] = reduce(acc[r]) + tail_sum(q[r], b, k, size);
  }
}

#endif

struct Best {
  float distance = std::numeric_limits<float>::infinity();  // squared
  int index = -1;
};

// Squared distances of every query row to all train rows, computed for
// kBlock query rows at a time: calls row_done(q, d) with d[t] = |query_q - train_t|^2.
template <class RowDone>
void for_each_distance_row(const cv::Mat& query, const cv::Mat& train, RowDone row_done) {
  const int n = train.rows;
  std::vector<float> distances(static_cast<std::size_t>(kBlock) * n);
  for (int q0 = 0; q0 < query.rows; q0 += kBlock) {
    const int rows = std::min(kBlock, query.rows - q0);
    const float* q[kBlock];
    for (int r = 0; r < kBlock; ++r) q[r] = query.ptr<float>(q0 + std::min(r, rows - 1));  // pad with the last row
    block_distances(q, train, distances.data());
    for (int r = 0; r < rows; ++r) row_done(q0 + r, distances.data() + static_cast<std::size_t>(r) * n);
  }
}

// One pass over all (query, train) pairs, keeping the best train row of each
// query row and the best query row of each train row; ties keep the first
// index, as OpenCV does. The bookkeeping loops are branch-free (vectorised).
void scan_all_pairs(const cv::Mat& query, const cv::Mat& train, std::vector<Best>& best_train,
                    std::vector<Best>& best_query) {
  const int n = train.rows;
  std::vector<float> column_best(static_cast<std::size_t>(n), std::numeric_limits<float>::infinity());
  std::vector<int> column_arg(static_cast<std::size_t>(n), -1);
  float* cb = column_best.data();
  int* ca = column_arg.data();
  for_each_distance_row(query, train, [&](int index, const float* d) {
    float row_min = std::numeric_limits<float>::infinity();
    for (int t = 0; t < n; ++t) row_min = std::min(row_min, d[t]);
    int row_arg = 0;
    while (row_arg < n - 1 && !(d[row_arg] == row_min)) ++row_arg;  // first index of the minimum
    best_train[static_cast<std::size_t>(index)] = {row_min, row_arg};
    for (int t = 0; t < n; ++t) {
      const bool better = d[t] < cb[t];
      cb[t] = better ? d[t] : cb[t];
      ca[t] = better ? index : ca[t];
    }
  });
  for (int t = 0; t < n; ++t) best_query[static_cast<std::size_t>(t)] = {cb[t], ca[t]};
}

using Nearest = NearestRows<float>;  // distances offered must not be NaN

// Ordering and output use the Euclidean distance itself: two different
// squared sums can round to the same float root, and then the lower row must
// come first, as the interface promises for equal distances.
void offer_squared(Nearest& nearest, float squared, int row) {
  const float distance = std::sqrt(squared);
  if (std::isfinite(distance)) nearest.offer(distance, row);
}

// Offers rows 0..n-1 of squared distances in order. Once k rows are kept,
// most chunks hold none nearer: their smallest root (sqrt is monotonic, the
// minimum loop vectorises and skips NaN) rules them out at once.
void offer_in_order(const float* squared, int n, Nearest& nearest) {
  constexpr int kChunk = 16;
  for (int t0 = 0; t0 < n; t0 += kChunk) {
    const int end = std::min(n, t0 + kChunk);
    float chunk_min = std::numeric_limits<float>::infinity();
    for (int t = t0; t < end; ++t) chunk_min = std::min(chunk_min, squared[t]);
    if (std::sqrt(chunk_min) >= nearest.limit()) continue;
    for (int t = t0; t < end; ++t) offer_squared(nearest, squared[t], t);
  }
}

void check_rows(const cv::Mat& query, const cv::Mat& train, const char* who) {
  if (query.type() != CV_32FC1 || train.type() != CV_32FC1 || query.cols != train.cols)
    throw Error(std::string(who) + ": descriptors must be CV_32FC1 rows of equal width");
}

}  // namespace

float squared_distance(const float* a, const float* b, int size) { return ssd(a, b, size); }

std::vector<cv::DMatch> match_l2(const cv::Mat& query, const cv::Mat& train, bool cross_check) {
  if (query.empty() || train.empty()) return {};
  check_rows(query, train, "match_l2");
  std::vector<Best> best_train(static_cast<std::size_t>(query.rows));
  std::vector<Best> best_query(static_cast<std::size_t>(train.rows));
  scan_all_pairs(query, train, best_train, best_query);

  std::vector<cv::DMatch> matches;
  matches.reserve(best_train.size());
  for (int q = 0; q < query.rows; ++q) {
    const Best& best = best_train[static_cast<std::size_t>(q)];
    if (!std::isfinite(best.distance)) continue;  // NaN or infinite descriptors match nothing
    if (cross_check && best_query[static_cast<std::size_t>(best.index)].index != q) continue;
    matches.emplace_back(q, best.index, std::sqrt(best.distance));
  }
  return matches;
}

std::vector<std::vector<cv::DMatch>> knn_l2(const cv::Mat& query, const cv::Mat& train, int k,
                                            const CandidateRows& candidates) {
  if (k < 1) throw Error("knn_l2: k must be at least 1");
  std::vector<std::vector<cv::DMatch>> result(static_cast<std::size_t>(std::max(query.rows, 0)));
  if (query.empty() || train.empty()) return result;
  check_rows(query, train, "knn_l2");
  Nearest nearest(std::min(k, train.rows));  // no more can be found, and the buffer is sized by k
  const int n = train.rows;
  if (!candidates) {
    // Blocks of query rows against all train rows, as match_l2 does.
    for_each_distance_row(query, train, [&](int row, const float* d) {
      nearest.clear();
      offer_in_order(d, n, nearest);
      nearest.emit(row, result[static_cast<std::size_t>(row)]);
    });
    return result;
  }
  std::vector<int> rows;
  for (int q = 0; q < query.rows; ++q) {
    nearest.clear();
    rows.clear();
    candidates(q, rows);
    const float* query_row = query.ptr<float>(q);
    for (const int t : rows) {
      if (t < 0 || t >= n) throw Error("knn_l2: candidate train row out of range");
      offer_squared(nearest, ssd(query_row, train.ptr<float>(t), train.cols), t);
    }
    nearest.emit(q, result[static_cast<std::size_t>(q)]);
  }
  return result;
}

}  // namespace firebot::l2
