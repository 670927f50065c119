#include "places/loop_benchmark.h"

#include <algorithm>
#include <chrono>

#include "core/error.h"

namespace firebot::places {
namespace {

void check_options(const LoopBenchmarkOptions& o) {
  auto fail = [](const std::string& what) { throw ConfigError("loop benchmark: " + what); };
  if (o.every == 0) fail("--every must be >= 1");
  if (!(o.min_gap_s >= 0)) fail("--min-gap must be >= 0 s");
  if (!(o.score_threshold >= 0 && o.score_threshold <= 1)) fail("--score must be in [0, 1]");
  if (!(o.verification.max_rms_px > 0)) fail("--rms must be > 0 px");
  if (o.verification.min_matches < 1) fail("the minimum number of matches must be >= 1");
  if (o.levels_up < 0) fail("--levels-up must be >= 0");
  if (!(o.match.ratio > 0 && o.match.ratio <= 1)) fail("the ratio test's ratio must be in (0, 1]");
  if (!(o.same_place.distance_m > 0)) fail("--true-distance must be > 0 m");
  if (!(o.same_place.heading_deg > 0 && o.same_place.heading_deg <= 180))
    fail("--true-heading must be in (0, 180] deg");
  if (!(o.revisit_gap_s >= 0)) fail("--revisit-gap must be >= 0 s");
  if (o.curve_steps < 2) fail("the curve needs at least 2 thresholds");
}

void check_vocabulary(const Vocabulary& vocabulary, const Pipeline& pipeline, const Json& pipeline_json,
                      const LoopBenchmarkOptions& options, std::vector<std::string>& warnings) {
  if (vocabulary.empty()) throw ConfigError(options.vocabulary_name + ": the vocabulary is empty");
  const VocabularyInfo wanted = vocabulary_info(pipeline, pipeline_json);
  std::string warning;
  vocabulary.check_compatible(wanted.pipeline_name, wanted.pipeline_hash, wanted.descriptor_type,
                              wanted.descriptor_cols, wanted.descriptor_cv_type, wanted.norm, options.vocabulary_name,
                              &warning);
  if (!warning.empty()) warnings.push_back(warning);
}

// An image's features with its bag of words and direct index.
struct DescribedImage {
  PlaceImage features;
  BowVector bow;
  FeatureVector direct;
};

std::vector<DescribedImage> describe_images(const AslDataset& dataset, const Pipeline& pipeline,
                                            const Vocabulary& vocabulary, const LoopBenchmarkOptions& options,
                                            std::size_t& frozen_skipped) {
  FrameSelection selection;
  selection.stride = options.every;
  PlaceFeatureOptions features = options.features;
  features.progress_label = "loops " + dataset.root().filename().string();
  std::vector<DescribedImage> images;
  frozen_skipped = for_each_place_image(dataset, dataset.select(selection), pipeline, features, [&](PlaceImage&& f) {
    DescribedImage d;
    d.bow = vocabulary.transform(f.descriptors, d.direct, options.levels_up);
    d.features = std::move(f);
    images.push_back(std::move(d));
  });
  return images;
}

cv::Mat similarity_matrix(const Vocabulary& vocabulary, const std::vector<DescribedImage>& images) {
  const int n = static_cast<int>(images.size());
  cv::Mat s(n, n, CV_64F, cv::Scalar(0));
  // Rows in parallel: row j fills (j, i) and (i, j) for i < j only, so no
  // two rows write the same cell.
  cv::parallel_for_(cv::Range(0, n), [&](const cv::Range& rows) {
    for (int j = rows.start; j < rows.end; ++j) {
      s.at<double>(j, j) = 1.0;
      for (int i = 0; i < j; ++i)
        s.at<double>(j, i) = s.at<double>(i, j) = vocabulary.score(images[j].bow, images[i].bow);
    }
  });
  return s;
}

double seconds_between(TimestampNs earlier, TimestampNs later) { return ns_to_seconds(later - earlier); }

std::vector<LoopImage> loop_images(const std::vector<DescribedImage>& described, const CameraTrack& track) {
  std::vector<LoopImage> images;
  for (std::size_t k = 0; k < described.size(); ++k) {
    LoopImage image;
    image.number = static_cast<int>(k);
    image.pair_index = described[k].features.pair_index;
    image.t_ns = described[k].features.t_ns;
    image.keypoints = static_cast<int>(described[k].features.keypoints.size());
    image.place = track.at(image.t_ns);
    images.push_back(image);
  }
  return images;
}

// A revisit: an earlier image shows the same place and is more than
// revisit_gap_s older, so seeing the place again is a loop, not the view
// the robot still has.
std::size_t mark_revisits(std::vector<LoopImage>& images, const LoopBenchmarkOptions& options) {
  std::size_t revisits = 0;
  for (LoopImage& query : images) {
    if (!query.place) continue;
    for (const LoopImage& old : images) {
      if (old.number >= query.number) break;
      if (old.place && seconds_between(old.t_ns, query.t_ns) > options.revisit_gap_s &&
          same_place(*old.place, *query.place, options.same_place)) {
        query.revisit = true;
        ++revisits;
        break;
      }
    }
  }
  return revisits;
}

// The best-scoring image at least min_gap_s older than `query` (ties: the
// older one); -1 when there is none.
int best_earlier(const cv::Mat& similarity, const std::vector<LoopImage>& images, int query, double min_gap_s) {
  int best = -1;
  for (int i = 0; i < query; ++i) {
    if (seconds_between(images[i].t_ns, images[query].t_ns) < min_gap_s) break;  // later ones are closer still
    if (best < 0 || similarity.at<double>(query, i) > similarity.at<double>(query, best)) best = i;
  }
  return best;
}

Verification check_features(const DescribedImage& query, const DescribedImage& match, const Vocabulary& vocabulary,
                            const LoopBenchmarkOptions& options) {
  const std::vector<cv::DMatch> matches =
      match_within_nodes(query.features.descriptors, query.direct, match.features.descriptors, match.direct,
                         vocabulary.info().norm, options.match);
  const std::vector<cv::DMatch> kept =
      epipolar_inliers(query.features.keypoints, match.features.keypoints, matches, options.epipolar);
  const double rms = rms_error(query.features.keypoints, match.features.keypoints, kept);
  Verification v = verify(static_cast<int>(kept.size()), rms, options.verification);
  v.node_matches = static_cast<int>(matches.size());
  return v;
}

void judge_by_ground_truth(LoopCandidate& c, const std::vector<LoopImage>& images,
                           const LoopBenchmarkOptions& options) {
  const LoopImage& q = images[static_cast<std::size_t>(c.query)];
  const LoopImage& m = images[static_cast<std::size_t>(c.match)];
  if (!q.place || !m.place) return;
  c.distance_m = distance_m(*q.place, *m.place);
  c.heading_deg = heading_deg(*q.place, *m.place);
  c.same_place = same_place(*q.place, *m.place, options.same_place);
  c.finds_revisit = q.revisit && *c.same_place && c.time_difference_s > options.revisit_gap_s;
}

void forget_truth(PrPoint& p) {
  p.true_accepted = p.revisits_found = 0;
  p.precision.reset();
  p.recall.reset();
}

}  // namespace

std::vector<CandidateOutcome> outcomes(const std::vector<LoopCandidate>& candidates, bool score_only) {
  std::vector<CandidateOutcome> out;
  for (const LoopCandidate& c : candidates)
    out.push_back({c.score, score_only || c.verification.accepted, c.same_place.value_or(false), c.finds_revisit});
  return out;
}

LoopBenchmarkResult run_loop_benchmark(const Vocabulary& vocabulary, const Pipeline& pipeline,
                                       const Json& pipeline_json, const LoopBenchmarkOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  check_options(options);
  LoopBenchmarkResult result;
  // Before any image is read: a wrong vocabulary would waste the whole run.
  check_vocabulary(vocabulary, pipeline, pipeline_json, options, result.warnings);
  const AslDataset dataset(options.dataset);
  if (dataset.pairs().empty()) throw DataError(options.dataset, "no stereo pairs (cam0 and cam1 share no timestamps)");

  const std::vector<DescribedImage> described =
      describe_images(dataset, pipeline, vocabulary, options, result.frozen_skipped);
  const CameraTrack track = CameraTrack::of(dataset);
  result.images = loop_images(described, track);
  result.has_ground_truth = std::any_of(result.images.begin(), result.images.end(),
                                        [](const LoopImage& image) { return image.place.has_value(); });
  result.revisits = mark_revisits(result.images, options);
  result.similarity = similarity_matrix(vocabulary, described);

  for (int q = 0; q < static_cast<int>(described.size()); ++q) {
    const int m = best_earlier(result.similarity, result.images, q, options.min_gap_s);
    if (m < 0) continue;
    LoopCandidate c;
    c.query = q;
    c.match = m;
    c.score = result.similarity.at<double>(q, m);
    c.time_difference_s = seconds_between(result.images[m].t_ns, result.images[q].t_ns);
    c.verification = check_features(described[q], described[m], vocabulary, options);
    judge_by_ground_truth(c, result.images, options);
    result.candidates.push_back(c);
  }

  const std::vector<CandidateOutcome> counted = outcomes(result.candidates);
  result.at_threshold = evaluate_at(counted, result.revisits, options.score_threshold);
  result.curve = precision_recall_curve(counted, result.revisits, options.curve_steps);
  if (result.has_ground_truth) {
    const std::vector<CandidateOutcome> by_score = outcomes(result.candidates, true);
    result.score_only_curve = precision_recall_curve(by_score, result.revisits, options.curve_steps);
    // Without revisits there is no recall to maximise.
    if (result.revisits > 0) {
      result.best_at_full_precision = best_recall_at_full_precision(counted, result.revisits);
      result.score_only_best = best_recall_at_full_precision(by_score, result.revisits);
    }
  } else {
    // Without ground truth nothing is known to be true: counts only.
    forget_truth(result.at_threshold);
    for (PrPoint& p : result.curve) forget_truth(p);
  }
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace firebot::places
