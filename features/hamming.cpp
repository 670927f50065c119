#include "features/hamming.h"

#include <algorithm>
#include <cstring>
#include <limits>
#include <string>

#include "core/cpu_features.h"
#include "features/nearest_rows.h"
#include "core/error.h"

namespace firebot::binary {

namespace {

std::uint64_t load_word(const std::uint8_t* bytes) {
  std::uint64_t word = 0;
  std::memcpy(&word, bytes, sizeof word);  // rows need not be 8-byte aligned
  return word;
}

// Distance of two rows: whole 64-bit words, then the remaining bytes.
[[gnu::always_inline]] inline int row_distance(const std::uint8_t* a, const std::uint8_t* b, int bytes) {
  int distance = 0;
  int i = 0;
  for (; i + 8 <= bytes; i += 8) distance += __builtin_popcountll(load_word(a + i) ^ load_word(b + i));
  for (; i < bytes; ++i) distance += __builtin_popcount(static_cast<unsigned>(a[i] ^ b[i]));
  return distance;
}

// Distances of one query row to every train row. 64-byte rows (BRIEF-64,
// FREAK, ORB is 32) get the query in registers and four independent sums.
[[gnu::always_inline]] inline void distances_to_all(const std::uint8_t* query_row, const cv::Mat& train,
                                                    std::int32_t* out) {
  if (train.cols != 64) {
    for (int t = 0; t < train.rows; ++t) out[t] = row_distance(query_row, train.ptr<std::uint8_t>(t), train.cols);
    return;
  }
  std::uint64_t q[8];
  for (int w = 0; w < 8; ++w) q[w] = load_word(query_row + 8 * w);
  for (int t = 0; t < train.rows; ++t) {
    const std::uint8_t* r = train.ptr<std::uint8_t>(t);
    const int d0 = __builtin_popcountll(q[0] ^ load_word(r)) + __builtin_popcountll(q[1] ^ load_word(r + 8));
    const int d1 = __builtin_popcountll(q[2] ^ load_word(r + 16)) + __builtin_popcountll(q[3] ^ load_word(r + 24));
    const int d2 = __builtin_popcountll(q[4] ^ load_word(r + 32)) + __builtin_popcountll(q[5] ^ load_word(r + 40));
    const int d3 = __builtin_popcountll(q[6] ^ load_word(r + 48)) + __builtin_popcountll(q[7] ^ load_word(r + 56));
    out[t] = (d0 + d1) + (d2 + d3);
  }
}

struct Best {
  int distance = std::numeric_limits<int>::max();
  int index = -1;
};

// One pass over all (query, train) pairs, keeping the best train row of each
// query row and the best query row of each train row. Ties keep the first
// index, as OpenCV does. The bookkeeping loops are branch-free so that the
// compiler vectorises them.
[[gnu::always_inline]] inline void scan_all_pairs(const cv::Mat& query, const cv::Mat& train,
                                                  std::vector<Best>& best_train, std::vector<Best>& best_query) {
  const int n = train.rows;
  std::vector<std::int32_t> distances(static_cast<std::size_t>(n));
  std::vector<std::int32_t> column_best(static_cast<std::size_t>(n), std::numeric_limits<std::int32_t>::max());
  std::vector<std::int32_t> column_arg(static_cast<std::size_t>(n), -1);
  std::int32_t* d = distances.data();
  std::int32_t* cb = column_best.data();
  std::int32_t* ca = column_arg.data();
  for (int q = 0; q < query.rows; ++q) {
    distances_to_all(query.ptr<std::uint8_t>(q), train, d);
    std::int32_t row_min = std::numeric_limits<std::int32_t>::max();
    for (int t = 0; t < n; ++t) row_min = std::min(row_min, d[t]);
    int row_arg = 0;
    while (d[row_arg] != row_min) ++row_arg;  // first index of the minimum
    best_train[static_cast<std::size_t>(q)] = {row_min, row_arg};
    for (int t = 0; t < n; ++t) {
      const bool better = d[t] < cb[t];
      cb[t] = better ? d[t] : cb[t];
      ca[t] = better ? q : ca[t];
    }
  }
  for (int t = 0; t < n; ++t) best_query[static_cast<std::size_t>(t)] = {cb[t], ca[t]};
}

// The same code compiled with the popcount instruction and AVX2 (x86-64
// without -march assumes neither), used when the CPU has both. On the AMD EPYC
// of the project machine the scalar popcount beat an AVX2 nibble-lookup
// popcount (9.2 vs 10.7 ms for 1500 x 1500); the vector unit still does the
// bookkeeping loops.
#if defined(__x86_64__) && defined(__GNUC__)
__attribute__((target("popcnt,avx2"))) void scan_all_pairs_fast(const cv::Mat& query, const cv::Mat& train,
                                                                std::vector<Best>& best_train,
                                                                std::vector<Best>& best_query) {
  scan_all_pairs(query, train, best_train, best_query);
}
bool cpu_has_fast_path() { return cpu_has_popcnt() && cpu_has_avx2(); }
#else
void scan_all_pairs_fast(const cv::Mat& query, const cv::Mat& train, std::vector<Best>& best_train,
                         std::vector<Best>& best_query) {
  scan_all_pairs(query, train, best_train, best_query);
}
bool cpu_has_fast_path() { return false; }
#endif

using Nearest = NearestRows<int>;

// Offers rows 0..n-1 in order. Once k rows are kept, most chunks hold none
// nearer: their minimum (a vectorised loop) rules them out at once.
[[gnu::always_inline]] inline void offer_in_order(const std::int32_t* d, int n, Nearest& nearest) {
  constexpr int kChunk = 16;
  for (int t0 = 0; t0 < n; t0 += kChunk) {
    const int end = std::min(n, t0 + kChunk);
    std::int32_t chunk_min = std::numeric_limits<std::int32_t>::max();
    for (int t = t0; t < end; ++t) chunk_min = std::min(chunk_min, d[t]);
    if (chunk_min >= nearest.limit()) continue;
    for (int t = t0; t < end; ++t) nearest.offer(d[t], t);
  }
}

[[gnu::always_inline]] inline void knn_rows(const cv::Mat& query, const cv::Mat& train, int k,
                                            const CandidateRows& candidates,
                                            std::vector<std::vector<cv::DMatch>>& result) {
  Nearest nearest(k);
  std::vector<std::int32_t> distances(candidates ? 0 : static_cast<std::size_t>(train.rows));
  std::vector<int> rows;
  for (int q = 0; q < query.rows; ++q) {
    nearest.clear();
    const std::uint8_t* query_row = query.ptr<std::uint8_t>(q);
    if (!candidates) {
      distances_to_all(query_row, train, distances.data());
      offer_in_order(distances.data(), train.rows, nearest);
    } else {
      rows.clear();
      candidates(q, rows);
      for (const int t : rows) {
        if (t < 0 || t >= train.rows) throw Error("knn_hamming: candidate train row out of range");
        nearest.offer(row_distance(query_row, train.ptr<std::uint8_t>(t), train.cols), t);
      }
    }
    nearest.emit(q, result[static_cast<std::size_t>(q)]);
  }
}

// The same code with the popcount instruction, as for scan_all_pairs.
#if defined(__x86_64__) && defined(__GNUC__)
__attribute__((target("popcnt,avx2"))) void knn_rows_fast(const cv::Mat& query, const cv::Mat& train, int k,
                                                          const CandidateRows& candidates,
                                                          std::vector<std::vector<cv::DMatch>>& result) {
  knn_rows(query, train, k, candidates, result);
}
#else
void knn_rows_fast(const cv::Mat& query, const cv::Mat& train, int k, const CandidateRows& candidates,
                   std::vector<std::vector<cv::DMatch>>& result) {
  knn_rows(query, train, k, candidates, result);
}
#endif

void check_rows(const cv::Mat& query, const cv::Mat& train, const char* who) {
  if (query.type() != CV_8UC1 || train.type() != CV_8UC1 || query.cols != train.cols)
    throw Error(std::string(who) + ": descriptors must be CV_8UC1 rows of equal width");
}

}  // namespace

#if defined(__x86_64__) && defined(__GNUC__)
// One pair with the popcount instruction: the vocabulary's descent and the
// SLAM's single comparisons call this once per pair.
__attribute__((target("popcnt"))) int row_distance_popcnt(const std::uint8_t* a, const std::uint8_t* b, int bytes) {
  return row_distance(a, b, bytes);
}
#endif

int hamming_distance(const std::uint8_t* a, const std::uint8_t* b, int bytes) {
#if defined(__x86_64__) && defined(__GNUC__)
  static const bool popcnt = cpu_has_popcnt();
  if (popcnt) return row_distance_popcnt(a, b, bytes);
#endif
  return row_distance(a, b, bytes);
}

std::vector<cv::DMatch> match_hamming(const cv::Mat& query, const cv::Mat& train, bool cross_check) {
  if (query.empty() || train.empty()) return {};
  check_rows(query, train, "match_hamming");
  std::vector<Best> best_train(static_cast<std::size_t>(query.rows));
  std::vector<Best> best_query(static_cast<std::size_t>(train.rows));
  static const bool fast = cpu_has_fast_path();
  if (fast)
    scan_all_pairs_fast(query, train, best_train, best_query);
  else
    scan_all_pairs(query, train, best_train, best_query);

  std::vector<cv::DMatch> matches;
  matches.reserve(best_train.size());
  for (int q = 0; q < query.rows; ++q) {
    const Best& best = best_train[static_cast<std::size_t>(q)];
    if (cross_check && best_query[static_cast<std::size_t>(best.index)].index != q) continue;
    matches.emplace_back(q, best.index, static_cast<float>(best.distance));
  }
  return matches;
}

std::vector<std::vector<cv::DMatch>> knn_hamming(const cv::Mat& query, const cv::Mat& train, int k,
                                                 const CandidateRows& candidates) {
  if (k < 1) throw Error("knn_hamming: k must be at least 1");
  std::vector<std::vector<cv::DMatch>> result(static_cast<std::size_t>(std::max(query.rows, 0)));
  if (query.empty() || train.empty()) return result;
  check_rows(query, train, "knn_hamming");
  k = std::min(k, train.rows);  // no more can be found, and the buffer is sized by k
  static const bool fast = cpu_has_fast_path();
  if (fast)
    knn_rows_fast(query, train, k, candidates, result);
  else
    knn_rows(query, train, k, candidates, result);
  return result;
}

}  // namespace firebot::binary
