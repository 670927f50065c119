#include "places/bow_database.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace firebot::places {

EntryId BowDatabase::add(const BowVector& v) {
  const auto id = static_cast<EntryId>(vectors_.size());
  for (const auto& [word, weight] : v) {
    if (word >= postings_.size()) throw Error("bow database: word " + std::to_string(word) + " outside the vocabulary");
    postings_[word].push_back({id, weight});
  }
  vectors_.push_back(v);
  erased_.push_back(0);
  return id;
}

void BowDatabase::erase(EntryId entry) {
  if (entry >= vectors_.size() || erased_[entry]) return;
  erased_[entry] = 1;
  for (const auto& [word, weight] : vectors_[entry]) {
    auto& list = postings_[word];
    list.erase(std::remove_if(list.begin(), list.end(), [&](const Posting& p) { return p.entry == entry; }), list.end());
  }
}

std::vector<QueryResult> BowDatabase::query(const BowVector& v, std::size_t top, double min_score,
                                            const std::function<bool(EntryId)>& filter) const {
  const bool l2 = vocabulary_->info().scoring == Scoring::L2;
  // Accumulates, per entry, the sum over common words of the score's terms
  // (products for eq. 45, |x| + |y| - |x - y| for L1); the vectors are unit
  // length from the transform, so these sums give the scores directly.
  std::vector<double> sum(vectors_.size(), 0.0);
  std::vector<int> common(vectors_.size(), 0);
  std::vector<EntryId> touched;
  for (const auto& [word, x] : v) {
    if (word >= postings_.size()) continue;
    for (const Posting& p : postings_[word]) {
      if (common[p.entry] == 0) touched.push_back(p.entry);
      ++common[p.entry];
      sum[p.entry] += l2 ? x * p.weight : std::abs(x) + std::abs(p.weight) - std::abs(x - p.weight);
    }
  }
  std::vector<QueryResult> results;
  for (const EntryId e : touched) {
    if (filter && !filter(e)) continue;
    const double s = l2 ? (sum[e] >= 1 ? 1.0 : 1.0 - std::sqrt(1.0 - sum[e])) : 0.5 * sum[e];
    if (s >= min_score) results.push_back({e, s, common[e]});
  }
  std::sort(results.begin(), results.end(), [](const QueryResult& a, const QueryResult& b) {
    return a.score != b.score ? a.score > b.score : a.entry < b.entry;
  });
  if (top && results.size() > top) results.resize(top);
  return results;
}

}  // namespace firebot::places
