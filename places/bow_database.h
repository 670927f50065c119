#pragma once
// An inverted-file database of bag-of-words vectors: for every word, the
// entries (images, keyframes) whose vector holds it, so a query touches only
// the entries that share a word with it. Scores are the vocabulary's (eq. 45
// or L1), computed exactly as Vocabulary::score would.

#include <cstdint>
#include <functional>
#include <vector>

#include "places/vocabulary.h"

namespace firebot::places {

using EntryId = std::uint32_t;

struct QueryResult {
  EntryId entry = 0;
  double score = 0;
  int common_words = 0;
};

class BowDatabase {
 public:
  explicit BowDatabase(const Vocabulary& vocabulary) : vocabulary_(&vocabulary), postings_(vocabulary.words()) {}

  // Adds a vector from vocabulary.transform(); returns its entry id (0, 1, ...).
  EntryId add(const BowVector& v);
  // Removes an entry from the postings (a culled keyframe); its id is not reused.
  void erase(EntryId entry);
  std::size_t size() const { return vectors_.size(); }
  const BowVector& vector(EntryId entry) const { return vectors_[entry]; }

  // Entries sharing a word with `v` and accepted by `filter` (all when
  // empty), best score first (ties: lower entry first), at most `top`
  // (0 = all), none below `min_score`.
  std::vector<QueryResult> query(const BowVector& v, std::size_t top, double min_score = 0,
                                 const std::function<bool(EntryId)>& filter = {}) const;

 private:
  struct Posting {
    EntryId entry;
    double weight;
  };
  const Vocabulary* vocabulary_;
  std::vector<std::vector<Posting>> postings_;  // per word
  std::vector<BowVector> vectors_;
  std::vector<char> erased_;
};

}  // namespace firebot::places
