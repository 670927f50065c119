#pragma once
// A vocabulary tree of visual words for any descriptor of the factory
// (Nistér & Stewénius 2006; DBoW2's scheme, thesis sec. 4.5.1), written
// from the papers, not from DBoW2's code:
//
//   hierarchical k-means (k branches, L levels, k-means++ seeding from a
//   fixed seed) -> leaves are the words -> TF-IDF weights -> an image's
//   descriptors become a sparse, normalised bag-of-words vector, plus a
//   direct index (features grouped by their ancestor node a few levels
//   above the words, for matching only within one node)
//
// Binary descriptors (CV_8U rows, Hamming) are clustered with bitwise-
// majority centres; float ones (CV_32F, L2) with means. Float rows are
// normalised to unit length first, as the SLAM's frontend does, so a
// vocabulary trained on the benchmark's descriptors serves the SLAM too.

#include <cstdint>
#include <filesystem>
#include <map>
#include <opencv2/core.hpp>
#include <string>
#include <utility>
#include <vector>

#include "core/params.h"
#include "features/features.h"

namespace firebot::places {

using WordId = std::uint32_t;
using NodeId = std::uint32_t;

// Sparse bag-of-words vector: (word, weight) sorted by word, each word once.
using BowVector = std::vector<std::pair<WordId, double>>;
// Direct index: node (at the chosen level) -> indices of the features below it, increasing.
using FeatureVector = std::map<NodeId, std::vector<int>>;

enum class Scoring { L2, L1 };
const char* to_string(Scoring scoring);
// "l2" or "l1"; ConfigError naming `where` otherwise.
Scoring scoring_from_string(const std::string& text, const std::string& where);

struct VocabularyParams {
  int branching = 10;        // k
  int levels = 6;            // L: words are at depth L below the root
  int kmeans_iterations = 10;  // per node, at most (stops earlier when stable)
  std::uint64_t seed = 1;
  Scoring scoring = Scoring::L2;
};

// What a vocabulary was trained for; a pipeline that does not fit is refused.
struct VocabularyInfo {
  std::string descriptor_type;  // the plugin ("brief", "surf", ...)
  int descriptor_cols = 0;      // columns of a descriptor row
  int descriptor_cv_type = CV_8U;
  DescriptorNorm norm = DescriptorNorm::Hamming;
  std::string pipeline_name;
  std::string pipeline_hash;    // FNV-1a of the pipeline JSON (see pipeline_hash())
  int branching = 0, levels = 0;
  Scoring scoring = Scoring::L2;
  std::uint64_t training_images = 0, training_descriptors = 0;
};

// Hash of a pipeline's JSON object, as vocabularies and map files record it.
std::string pipeline_hash(const Json& pipeline);

class Vocabulary {
 public:
  Vocabulary() = default;

  // Trains on one descriptor matrix per image (all of one type and width,
  // rows as the pipeline gives them). `info` names the pipeline; its
  // descriptor fields are checked against the data. Error when there are
  // fewer descriptors than branches, or the parameters are out of range.
  static Vocabulary train(const std::vector<cv::Mat>& images, const VocabularyInfo& info,
                          const VocabularyParams& params);

  const VocabularyInfo& info() const { return info_; }
  std::size_t words() const { return word_nodes_.size(); }
  std::size_t nodes() const { return parent_.size(); }
  bool empty() const { return parent_.empty(); }
  double word_weight(WordId w) const { return weight_[word_nodes_[w]]; }
  // The word of one descriptor row.
  WordId word(const cv::Mat& descriptors, int row) const;
  // The ancestor of a word `levels_up` levels above it (0: the word's node).
  NodeId ancestor(WordId word, int levels_up) const;
  const cv::Mat centre(NodeId node) const { return centres_.row(static_cast<int>(node)); }
  // Depth of a node below the root (root = 0, words = levels).
  int depth(NodeId node) const;

  // Bag-of-words vector of an image's descriptors (TF-IDF, normalised for
  // the vocabulary's scoring: unit L2 or unit L1 length).
  BowVector transform(const cv::Mat& descriptors) const;
  // The same plus the direct index at `levels_up` levels above the words.
  BowVector transform(const cv::Mat& descriptors, FeatureVector& direct, int levels_up) const;

  // Similarity in [0, 1] of two vectors from transform(): eq. 45 (L2) or
  // DBoW's L1 score, by the vocabulary's scoring.
  double score(const BowVector& a, const BowVector& b) const;

  // Versioned binary file (format in vocabulary.cpp); written to FILE.tmp,
  // then renamed. DataError naming the file when it cannot be read, is cut
  // short, has a foreign magic or version, or fails its checksum.
  void save(const std::filesystem::path& file) const;
  // Identifies the vocabulary's content (header and tree), for files that
  // depend on it (saved maps): "fnv1a64:<hex>".
  std::string fingerprint() const;
  static Vocabulary load(const std::filesystem::path& file);

  // ConfigError unless descriptors of this kind can be turned into words:
  // same descriptor plugin, width, element type and norm. A different
  // pipeline name or hash with the same descriptor is allowed (the extractor
  // may differ) and reported by `warning` when non-null.
  void check_compatible(const std::string& pipeline_name, const std::string& pipeline_hash,
                        const std::string& descriptor_type, int cols, int cv_type, DescriptorNorm norm,
                        const std::string& where, std::string* warning = nullptr) const;

 private:
  friend struct VocabularyBuilder;
  double distance(const cv::Mat& centres, int node, const std::uint8_t* row) const;
  cv::Mat prepared(const cv::Mat& descriptors) const;  // float rows unit length
  void index_words();

  VocabularyInfo info_;
  // The tree, nodes in breadth-first order (root = 0): children of a node are
  // contiguous, first_child_[n] .. first_child_[n] + child_count_[n].
  std::vector<NodeId> parent_;
  std::vector<NodeId> first_child_;
  std::vector<std::uint16_t> child_count_;
  std::vector<double> weight_;  // IDF of words, 0 for inner nodes
  cv::Mat centres_;             // one row per node (the root's is unused)
  std::vector<NodeId> word_nodes_;  // word id -> node
  std::vector<WordId> node_word_;   // node -> word id, or kNoWord
};

constexpr WordId kNoWord = 0xffffffffu;

// The centre of a cluster of `members` rows of `data`: bitwise majority for
// binary rows (a bit is set when more than half the members set it, ties
// unset), the mean for float rows.
cv::Mat cluster_centre(const cv::Mat& data, const std::vector<int>& members, DescriptorNorm norm);

// Eq. 45 on two L2-normalised sparse vectors, and the L1 score, exposed for tests.
double score_l2(const BowVector& a, const BowVector& b);
double score_l1(const BowVector& a, const BowVector& b);

}  // namespace firebot::places
