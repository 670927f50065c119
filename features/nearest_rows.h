#pragma once
// The k nearest of the rows offered to it, by (distance, row): an unsorted
// buffer of up to 2k, cut back to the best k with nth_element when full, so
// that a row farther than the k-th kept one costs one comparison and any k
// stays linear in the number of rows. Shared by the Hamming (int distances)
// and L2 (float distances, never NaN) knn searches.

#include <algorithm>
#include <cstddef>
#include <limits>
#include <opencv2/core.hpp>
#include <vector>

namespace firebot {

template <class Distance>
class NearestRows {
 public:
  explicit NearestRows(int k) : k_(static_cast<std::size_t>(k)) { kept_.reserve(2 * k_); }

  void clear() {
    kept_.clear();
    bounded_ = false;
  }

  void offer(Distance distance, int row) {
    const Item item{distance, row};
    if (bounded_ && !(item < bound_)) return;
    kept_.push_back(item);
    if (kept_.size() == 2 * k_) {
      std::nth_element(kept_.begin(), kept_.begin() + static_cast<std::ptrdiff_t>(k_ - 1), kept_.end());
      kept_.resize(k_);
      bound_ = kept_.back();
      bounded_ = true;
    }
  }

  // A distance from which on no row visited after all kept ones can enter:
  // equal distances lose on the row.
  Distance limit() const {
    if (bounded_) return bound_.distance;
    return std::numeric_limits<Distance>::has_infinity ? std::numeric_limits<Distance>::infinity()
                                                       : std::numeric_limits<Distance>::max();
  }

  // The kept rows, nearest first, as matches of query row `q`.
  void emit(int q, std::vector<cv::DMatch>& out) {
    const std::size_t n = std::min(k_, kept_.size());
    std::partial_sort(kept_.begin(), kept_.begin() + static_cast<std::ptrdiff_t>(n), kept_.end());
    out.clear();
    out.reserve(n);
    for (std::size_t i = 0; i < n; ++i) out.emplace_back(q, kept_[i].row, static_cast<float>(kept_[i].distance));
  }

 private:
  struct Item {
    Distance distance;
    int row;
    bool operator<(const Item& o) const { return distance != o.distance ? distance < o.distance : row < o.row; }
  };
  std::size_t k_;
  std::vector<Item> kept_;
  Item bound_{Distance{}, 0};
  bool bounded_ = false;
};

}  // namespace firebot
