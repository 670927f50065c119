#include "places/vocabulary.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <deque>
#include <numeric>
#include <random>

#include "core/binary_file.h"
#include "core/error.h"
#include "features/hamming.h"

namespace firebot::places {

const char* to_string(Scoring scoring) { return scoring == Scoring::L2 ? "l2" : "l1"; }

Scoring scoring_from_string(const std::string& text, const std::string& where) {
  if (text == "l2") return Scoring::L2;
  if (text == "l1") return Scoring::L1;
  throw ConfigError(where + ": unknown scoring '" + text + "' (valid: l2, l1)");
}

std::string pipeline_hash(const Json& pipeline) {
  const std::string text = pipeline.dump();
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(fnv1a64(text.data(), text.size())));
  return std::string("fnv1a64:") + hex;
}

// ---- distances ------------------------------------------------------------------------

namespace {

bool is_binary(const VocabularyInfo& info) { return info.norm == DescriptorNorm::Hamming; }

// Hamming bits, or squared L2 (monotone in L2, which is all a descent needs).
double row_distance(bool binary, const std::uint8_t* a, const std::uint8_t* b, int cols) {
  if (binary) return binary::hamming_distance(a, b, cols);
  const auto* x = reinterpret_cast<const float*>(a);
  const auto* y = reinterpret_cast<const float*>(b);
  float sum = 0;
  for (int i = 0; i < cols; ++i) {
    const float d = x[i] - y[i];
    sum += d * d;
  }
  return sum;
}

cv::Mat unit_rows(const cv::Mat& descriptors) {
  cv::Mat out = descriptors.clone();
  for (int r = 0; r < out.rows; ++r) {
    cv::Mat row = out.row(r);
    const double n = cv::norm(row, cv::NORM_L2);
    if (n > 0) row /= n;
  }
  return out;
}

void check_rows(const cv::Mat& descriptors, const VocabularyInfo& info, const std::string& where) {
  if (descriptors.empty()) return;
  if (descriptors.depth() != info.descriptor_cv_type || descriptors.channels() != 1 ||
      descriptors.cols != info.descriptor_cols)
    throw ConfigError(where + ": descriptors of " + std::to_string(descriptors.cols) + " columns of type " +
                      std::to_string(descriptors.depth()) + ", the vocabulary is for " +
                      std::to_string(info.descriptor_cols) + " columns of type " +
                      std::to_string(info.descriptor_cv_type) + " (" + info.descriptor_type + ")");
}

}  // namespace

double Vocabulary::distance(const cv::Mat& centres, int node, const std::uint8_t* row) const {
  return row_distance(is_binary(info_), centres.ptr(node), row, info_.descriptor_cols);
}

cv::Mat Vocabulary::prepared(const cv::Mat& descriptors) const {
  check_rows(descriptors, info_, "vocabulary of " + info_.pipeline_name);
  if (is_binary(info_) || descriptors.empty()) return descriptors;
  return unit_rows(descriptors);
}

cv::Mat cluster_centre(const cv::Mat& data, const std::vector<int>& members, DescriptorNorm norm) {
  const int cols = data.cols;
  cv::Mat centre(1, cols, data.type(), cv::Scalar(0));
  if (members.empty()) return centre;
  if (norm == DescriptorNorm::Hamming) {
    std::vector<int> ones(static_cast<std::size_t>(cols) * 8, 0);
    for (const int r : members) {
      const std::uint8_t* p = data.ptr(r);
      for (int b = 0; b < cols * 8; ++b) ones[b] += (p[b / 8] >> (7 - b % 8)) & 1;
    }
    auto* out = centre.ptr<std::uint8_t>();
    for (int b = 0; b < cols * 8; ++b)
      if (2 * ones[b] > static_cast<int>(members.size())) out[b / 8] |= static_cast<std::uint8_t>(1 << (7 - b % 8));
  } else {
    auto* out = centre.ptr<float>();
    for (const int r : members) {
      const float* p = data.ptr<float>(r);
      for (int c = 0; c < cols; ++c) out[c] += p[c];
    }
    for (int c = 0; c < cols; ++c) out[c] /= static_cast<float>(members.size());
  }
  return centre;
}

// ---- training -------------------------------------------------------------------------

// Builds the tree breadth-first: every node's rows are split by k-means into
// at most k children; a child becomes a word at depth L or when it holds a
// single distinct row.
struct VocabularyBuilder {
  const cv::Mat& data;  // all training rows (float rows unit length)
  bool binary;
  int cols;
  const VocabularyParams& params;
  std::mt19937_64 rng;
  std::vector<cv::Mat> centre_rows;

  double dist(const std::uint8_t* a, const std::uint8_t* b) const { return row_distance(binary, a, b, cols); }

  // k-means++: the first centre uniformly, each next one with probability
  // proportional to the squared distance to the nearest centre chosen.
  std::vector<int> seed_centres(const std::vector<int>& rows, int k) {
    std::vector<int> chosen{rows[std::uniform_int_distribution<std::size_t>(0, rows.size() - 1)(rng)]};
    std::vector<double> nearest(rows.size(), std::numeric_limits<double>::infinity());
    while (static_cast<int>(chosen.size()) < k) {
      double total = 0;
      for (std::size_t i = 0; i < rows.size(); ++i) {
        const double d = dist(data.ptr(rows[i]), data.ptr(chosen.back()));
        nearest[i] = std::min(nearest[i], d * d);
        total += nearest[i];
      }
      if (total <= 0) break;  // every row equals a centre already
      double pick = std::uniform_real_distribution<double>(0, total)(rng);
      std::size_t i = 0;
      for (; i + 1 < rows.size(); ++i) {
        pick -= nearest[i];
        if (pick <= 0 && nearest[i] > 0) break;
      }
      chosen.push_back(rows[i]);
    }
    return chosen;
  }

  cv::Mat centre_of(const std::vector<int>& members) const {
    return cluster_centre(data, members, binary ? DescriptorNorm::Hamming : DescriptorNorm::L2);
  }

  int nearest_centre(const std::uint8_t* row, const std::vector<cv::Mat>& centres) const {
    int best = 0;
    double best_d = std::numeric_limits<double>::infinity();
    for (std::size_t c = 0; c < centres.size(); ++c) {
      const double d = dist(row, centres[c].ptr());
      if (d < best_d) best_d = d, best = static_cast<int>(c);
    }
    return best;
  }

  // Clusters of `rows` (each non-empty), with their centres.
  std::vector<std::vector<int>> split(const std::vector<int>& rows, std::vector<cv::Mat>& centres) {
    centres.clear();
    for (const int r : seed_centres(rows, params.branching)) centres.push_back(data.row(r).clone());
    std::vector<int> assignment(rows.size(), -1);
    for (int iteration = 0; iteration < std::max(1, params.kmeans_iterations); ++iteration) {
      std::atomic<bool> changed{false};
      cv::parallel_for_(cv::Range(0, static_cast<int>(rows.size())), [&](const cv::Range& range) {
        for (int i = range.start; i < range.end; ++i) {
          const int c = nearest_centre(data.ptr(rows[i]), centres);
          if (c != assignment[i]) assignment[i] = c, changed = true;
        }
      });
      if (!changed) break;
      std::vector<std::vector<int>> members(centres.size());
      for (std::size_t i = 0; i < rows.size(); ++i) members[assignment[i]].push_back(rows[i]);
      for (std::size_t c = 0; c < centres.size(); ++c)
        if (!members[c].empty()) centres[c] = centre_of(members[c]);
    }
    std::vector<std::vector<int>> clusters(centres.size());
    for (std::size_t i = 0; i < rows.size(); ++i) clusters[assignment[i]].push_back(rows[i]);
    // Empty clusters are dropped with their centres.
    std::vector<std::vector<int>> kept;
    std::vector<cv::Mat> kept_centres;
    for (std::size_t c = 0; c < clusters.size(); ++c)
      if (!clusters[c].empty()) kept.push_back(std::move(clusters[c])), kept_centres.push_back(centres[c]);
    centres = std::move(kept_centres);
    return kept;
  }

  bool single_distinct(const std::vector<int>& rows) const {
    for (std::size_t i = 1; i < rows.size(); ++i)
      if (dist(data.ptr(rows[0]), data.ptr(rows[i])) > 0) return false;
    return true;
  }

  void build(Vocabulary& v) {
    struct Pending {
      NodeId node;
      int depth;
      std::vector<int> rows;
    };
    v.parent_ = {0};
    v.first_child_ = {0};
    v.child_count_ = {0};
    centre_rows = {cv::Mat(1, cols, data.type(), cv::Scalar(0))};
    std::vector<int> all(static_cast<std::size_t>(data.rows));
    std::iota(all.begin(), all.end(), 0);
    std::deque<Pending> queue;
    queue.push_back({0, 0, std::move(all)});
    while (!queue.empty()) {
      Pending p = std::move(queue.front());
      queue.pop_front();
      if (p.depth >= params.levels || p.rows.size() < 2 || single_distinct(p.rows)) continue;  // a word
      std::vector<cv::Mat> centres;
      std::vector<std::vector<int>> clusters = split(p.rows, centres);
      if (clusters.size() < 2) continue;  // cannot be split further: a word
      v.first_child_[p.node] = static_cast<NodeId>(v.parent_.size());
      v.child_count_[p.node] = static_cast<std::uint16_t>(clusters.size());
      for (std::size_t c = 0; c < clusters.size(); ++c) {
        const auto id = static_cast<NodeId>(v.parent_.size());
        v.parent_.push_back(p.node);
        v.first_child_.push_back(0);
        v.child_count_.push_back(0);
        centre_rows.push_back(centres[c]);
        queue.push_back({id, p.depth + 1, std::move(clusters[c])});
      }
    }
    cv::vconcat(centre_rows, v.centres_);
  }
};

void Vocabulary::index_words() {
  word_nodes_.clear();
  node_word_.assign(parent_.size(), kNoWord);
  for (NodeId n = 0; n < parent_.size(); ++n)
    if (child_count_[n] == 0) {
      node_word_[n] = static_cast<WordId>(word_nodes_.size());
      word_nodes_.push_back(n);
    }
}

Vocabulary Vocabulary::train(const std::vector<cv::Mat>& images, const VocabularyInfo& info,
                             const VocabularyParams& params) {
  if (params.branching < 2 || params.branching > 1000)
    throw ConfigError("vocabulary: branching k = " + std::to_string(params.branching) + " out of range [2, 1000]");
  if (params.levels < 1 || params.levels > 12)
    throw ConfigError("vocabulary: levels L = " + std::to_string(params.levels) + " out of range [1, 12]");
  if (info.descriptor_cols <= 0) throw ConfigError("vocabulary: descriptor width must be positive");
  if ((info.norm == DescriptorNorm::Hamming) != (info.descriptor_cv_type == CV_8U))
    throw ConfigError("vocabulary: binary descriptors must be CV_8U rows and float ones CV_32F");
  Vocabulary v;
  v.info_ = info;
  v.info_.branching = params.branching;
  v.info_.levels = params.levels;
  v.info_.scoring = params.scoring;
  std::vector<cv::Mat> rows;
  for (const cv::Mat& image : images)
    if (!image.empty()) rows.push_back(v.prepared(image));
  cv::Mat data;
  if (!rows.empty()) cv::vconcat(rows, data);
  if (data.rows < params.branching)
    throw DataError("vocabulary training", std::to_string(data.rows) + " descriptors, fewer than the " +
                                               std::to_string(params.branching) + " branches: too little data");
  v.info_.training_images = images.size();
  v.info_.training_descriptors = static_cast<std::uint64_t>(data.rows);

  VocabularyBuilder builder{data, is_binary(info), info.descriptor_cols, params, std::mt19937_64(params.seed), {}};
  builder.build(v);
  v.index_words();

  // IDF of every word: log(N / n_i) with n_i the training images that contain it.
  std::vector<int> images_with(v.words(), 0);
  for (const cv::Mat& image : rows) {
    std::vector<char> seen(v.words(), 0);
    for (int r = 0; r < image.rows; ++r) seen[v.word(image, r)] = 1;
    for (std::size_t w = 0; w < seen.size(); ++w) images_with[w] += seen[w];
  }
  v.weight_.assign(v.parent_.size(), 0.0);
  const double n_images = static_cast<double>(images.size());
  for (std::size_t w = 0; w < v.words(); ++w)
    v.weight_[v.word_nodes_[w]] = std::log(n_images / std::max(1, images_with[w]));
  return v;
}

// ---- transform ------------------------------------------------------------------------

WordId Vocabulary::word(const cv::Mat& descriptors, int row) const {
  const std::uint8_t* p = descriptors.ptr(row);
  NodeId node = 0;
  while (child_count_[node] > 0) {
    NodeId best = first_child_[node];
    double best_d = std::numeric_limits<double>::infinity();
    for (NodeId c = first_child_[node]; c < first_child_[node] + child_count_[node]; ++c) {
      const double d = distance(centres_, static_cast<int>(c), p);
      if (d < best_d) best_d = d, best = c;
    }
    node = best;
  }
  return node_word_[node];
}

int Vocabulary::depth(NodeId node) const {
  int d = 0;
  for (; node != 0; node = parent_[node]) ++d;
  return d;
}

NodeId Vocabulary::ancestor(WordId word, int levels_up) const {
  // Words can sit above depth L (a small cluster stops early); the node
  // returned is at depth L - levels_up or the word itself when shallower, so
  // that all features of a subtree share one node.
  const int target = std::max(1, info_.levels - levels_up);
  NodeId node = word_nodes_[word];
  for (int d = depth(node); d > target; --d) node = parent_[node];
  return node;
}

namespace {
void normalise(BowVector& v, Scoring scoring) {
  double n = 0;
  for (const auto& [w, x] : v) n += scoring == Scoring::L2 ? x * x : std::abs(x);
  if (scoring == Scoring::L2) n = std::sqrt(n);
  if (n > 0)
    for (auto& e : v) e.second /= n;
}
}  // namespace

BowVector Vocabulary::transform(const cv::Mat& descriptors) const {
  FeatureVector unused;
  return transform(descriptors, unused, -1);
}

BowVector Vocabulary::transform(const cv::Mat& descriptors, FeatureVector& direct, int levels_up) const {
  direct.clear();
  if (empty()) throw Error("vocabulary: transform on an empty vocabulary");
  const cv::Mat rows = prepared(descriptors);
  // TF-IDF: each feature adds its word's IDF; the term frequency's
  // denominator (features in the image) cancels in the normalisation.
  std::vector<std::pair<WordId, double>> entries;
  entries.reserve(static_cast<std::size_t>(rows.rows));
  for (int r = 0; r < rows.rows; ++r) {
    const WordId w = word(rows, r);
    if (levels_up >= 0) direct[ancestor(w, levels_up)].push_back(r);
    const double weight = weight_[word_nodes_[w]];
    if (weight > 0) entries.emplace_back(w, weight);
  }
  std::sort(entries.begin(), entries.end());
  BowVector v;
  for (const auto& e : entries) {
    if (!v.empty() && v.back().first == e.first)
      v.back().second += e.second;
    else
      v.push_back(e);
  }
  normalise(v, info_.scoring);
  return v;
}

// ---- scores ---------------------------------------------------------------------------

namespace {
double norm_of(const BowVector& v, bool l2) {
  double n = 0;
  for (const auto& e : v) n += l2 ? e.second * e.second : std::abs(e.second);
  return l2 ? std::sqrt(n) : n;
}

template <typename F>
void for_common_words(const BowVector& a, const BowVector& b, F&& f) {
  auto i = a.begin(), j = b.begin();
  while (i != a.end() && j != b.end()) {
    if (i->first < j->first)
      ++i;
    else if (j->first < i->first)
      ++j;
    else
      f(i++->second, j++->second);
  }
}
}  // namespace

double score_l2(const BowVector& a, const BowVector& b) {
  const double na = norm_of(a, true), nb = norm_of(b, true);
  if (na <= 0 || nb <= 0) return 0;
  double dot = 0;
  for_common_words(a, b, [&](double x, double y) { dot += (x / na) * (y / nb); });
  // Eq. 45; rounding can push the dot product of identical vectors past 1.
  return dot >= 1 ? 1.0 : 1.0 - std::sqrt(1.0 - dot);
}

double score_l1(const BowVector& a, const BowVector& b) {
  const double na = norm_of(a, false), nb = norm_of(b, false);
  if (na <= 0 || nb <= 0) return 0;
  // 1 - |a - b|_1 / 2 on L1-unit vectors, summed over the common words only:
  // |x| + |y| - |x - y| is zero wherever one side is zero.
  double s = 0;
  for_common_words(a, b, [&](double x, double y) {
    x /= na, y /= nb;
    s += std::abs(x) + std::abs(y) - std::abs(x - y);
  });
  return 0.5 * s;
}

double Vocabulary::score(const BowVector& a, const BowVector& b) const {
  return info_.scoring == Scoring::L2 ? score_l2(a, b) : score_l1(a, b);
}

// ---- compatibility --------------------------------------------------------------------

void Vocabulary::check_compatible(const std::string& pipeline_name, const std::string& hash,
                                  const std::string& descriptor_type, int cols, int cv_type, DescriptorNorm norm,
                                  const std::string& where, std::string* warning) const {
  if (descriptor_type != info_.descriptor_type || cols != info_.descriptor_cols ||
      cv_type != info_.descriptor_cv_type || norm != info_.norm)
    throw ConfigError(where + ": the vocabulary was trained for descriptor '" + info_.descriptor_type + "' (" +
                      std::to_string(info_.descriptor_cols) + " columns, " + to_string(info_.norm) +
                      ", pipeline " + info_.pipeline_name + "), the pipeline " + pipeline_name + " gives '" +
                      descriptor_type + "' (" + std::to_string(cols) + " columns, " + to_string(norm) +
                      "); train one with `firebot vocab train --pipeline " + pipeline_name + "`");
  if (warning && (pipeline_name != info_.pipeline_name || hash != info_.pipeline_hash))
    *warning = where + ": the vocabulary was trained with pipeline " + info_.pipeline_name + " (" +
               info_.pipeline_hash + "), used here with " + pipeline_name + " (" + hash +
               "); same descriptor, so it works, but words may fit less well";
}

// ---- file -----------------------------------------------------------------------------
//
//   "FBVOCAB1" | u32 version | string header JSON (VocabularyInfo) | u64 nodes
//   | u32 parent[n] | u32 first_child[n] | u16 child_count[n] | f64 weight[n]
//   | centres: n rows x descriptor bytes | u64 FNV-1a checksum
// (core/binary_file.h). Inner nodes are checked when loading, so a file that
// passes the checksum but describes an impossible tree is refused too.

namespace {
constexpr const char* kMagic = "FBVOCAB1";
constexpr std::uint32_t kVersion = 1;

Json info_to_json(const VocabularyInfo& i) {
  return {{"descriptor_type", i.descriptor_type}, {"descriptor_cols", i.descriptor_cols},
          {"descriptor_cv_type", i.descriptor_cv_type}, {"norm", to_string(i.norm)},
          {"pipeline_name", i.pipeline_name}, {"pipeline_hash", i.pipeline_hash},
          {"branching", i.branching}, {"levels", i.levels}, {"scoring", to_string(i.scoring)},
          {"training_images", i.training_images}, {"training_descriptors", i.training_descriptors}};
}

VocabularyInfo info_from_json(const Json& j, const std::filesystem::path& file) {
  try {
    VocabularyInfo i;
    i.descriptor_type = j.at("descriptor_type").get<std::string>();
    i.descriptor_cols = j.at("descriptor_cols").get<int>();
    i.descriptor_cv_type = j.at("descriptor_cv_type").get<int>();
    const std::string norm = j.at("norm").get<std::string>();
    if (norm != "hamming" && norm != "l2") throw DataError(file, "header: unknown norm '" + norm + "'");
    i.norm = norm == "hamming" ? DescriptorNorm::Hamming : DescriptorNorm::L2;
    i.pipeline_name = j.at("pipeline_name").get<std::string>();
    i.pipeline_hash = j.at("pipeline_hash").get<std::string>();
    i.branching = j.at("branching").get<int>();
    i.levels = j.at("levels").get<int>();
    i.scoring = scoring_from_string(j.at("scoring").get<std::string>(), file.string());
    i.training_images = j.at("training_images").get<std::uint64_t>();
    i.training_descriptors = j.at("training_descriptors").get<std::uint64_t>();
    if (i.descriptor_cols <= 0 || i.descriptor_cols > 4096 ||
        (i.descriptor_cv_type != CV_8U && i.descriptor_cv_type != CV_32F) ||
        (i.norm == DescriptorNorm::Hamming) != (i.descriptor_cv_type == CV_8U))
      throw DataError(file, "header: impossible descriptor shape");
    return i;
  } catch (const Json::exception& e) {
    throw DataError(file, std::string("header: ") + e.what());
  }
}

template <typename T>
void put_array(BinaryWriter& w, const std::vector<T>& v) {
  w.put_bytes(v.data(), v.size() * sizeof(T));
}

template <typename T>
std::vector<T> get_array(BinaryReader& r, std::size_t n, const char* field) {
  r.expect(n, sizeof(T), field);
  std::vector<T> v(n);
  std::memcpy(v.data(), r.take(n * sizeof(T), field), n * sizeof(T));
  return v;
}
}  // namespace

std::string Vocabulary::fingerprint() const {
  const std::string header = info_to_json(info_).dump();
  std::uint64_t h = fnv1a64(header.data(), header.size());
  h = fnv1a64(parent_.data(), parent_.size() * sizeof(NodeId), h);
  h = fnv1a64(weight_.data(), weight_.size() * sizeof(double), h);
  for (int r = 0; r < centres_.rows; ++r) h = fnv1a64(centres_.ptr(r), centres_.cols * centres_.elemSize(), h);
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(h));
  return std::string("fnv1a64:") + hex;
}

void Vocabulary::save(const std::filesystem::path& file) const {
  BinaryWriter w(kMagic);
  w.put(kVersion);
  w.put_string(info_to_json(info_).dump());
  w.put<std::uint64_t>(parent_.size());
  put_array(w, parent_);
  put_array(w, first_child_);
  put_array(w, child_count_);
  put_array(w, weight_);
  const std::size_t row_bytes = centres_.cols * centres_.elemSize();
  for (int r = 0; r < centres_.rows; ++r) w.put_bytes(centres_.ptr(r), row_bytes);
  w.write(file);
}

Vocabulary Vocabulary::load(const std::filesystem::path& file) {
  BinaryReader r(file, kMagic, "a firebot vocabulary (`firebot vocab train` writes one)");
  const auto version = r.get<std::uint32_t>("version");
  if (version != kVersion)
    throw DataError(file, "vocabulary format version " + std::to_string(version) + ", this build reads version " +
                              std::to_string(kVersion));
  Vocabulary v;
  try {
    v.info_ = info_from_json(Json::parse(r.get_string("header")), file);
  } catch (const Json::exception& e) {
    throw DataError(file, std::string("header is not JSON: ") + e.what());
  }
  const auto n = static_cast<std::size_t>(r.get<std::uint64_t>("node count"));
  if (n == 0) throw DataError(file, "corrupt: a vocabulary without nodes");
  v.parent_ = get_array<NodeId>(r, n, "parents");
  v.first_child_ = get_array<NodeId>(r, n, "children");
  v.child_count_ = get_array<std::uint16_t>(r, n, "child counts");
  v.weight_ = get_array<double>(r, n, "weights");
  const int type = v.info_.descriptor_cv_type;
  const std::size_t row_bytes = static_cast<std::size_t>(v.info_.descriptor_cols) * CV_ELEM_SIZE(type);
  r.expect(n, row_bytes, "centres");
  v.centres_.create(static_cast<int>(n), v.info_.descriptor_cols, type);
  std::memcpy(v.centres_.data, r.take(n * row_bytes, "centres"), n * row_bytes);
  r.finish();
  // Children must lie after their parent and inside the node table, and
  // point back to it: a descent then always ends at a word.
  for (NodeId p = 0; p < n; ++p) {
    const std::size_t first = v.first_child_[p], count = v.child_count_[p];
    if (count && (first <= p || first + count > n)) throw DataError(file, "corrupt tree: node " + std::to_string(p));
    for (std::size_t c = first; c < first + count; ++c)
      if (v.parent_[c] != p) throw DataError(file, "corrupt tree: node " + std::to_string(c) + "'s parent");
  }
  v.index_words();
  return v;
}

}  // namespace firebot::places
