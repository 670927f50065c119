#include "places/loop_outputs.h"

#include <cstdio>
#include <fstream>
#include <sstream>
#include <system_error>

#include "core/error.h"
#include "core/run_environment.h"
#include "places/similarity_image.h"
#include "places/vocabulary_header.h"

namespace firebot::places {
namespace fs = std::filesystem;
namespace {

template <typename T>
Json optional_json(const std::optional<T>& v) {
  return v ? Json(*v) : Json();
}

Json settings_json(const LoopBenchmarkOptions& o) {
  return {{"every", o.every},
          {"min_gap_s", o.min_gap_s},
          {"score_threshold", o.score_threshold},
          {"max_rms_px", o.verification.max_rms_px},
          {"min_matches", o.verification.min_matches},
          {"levels_up", o.levels_up},
          {"ratio", o.match.ratio},
          {"hamming_fraction", o.match.hamming_fraction},
          {"l2_max", o.match.l2_max},
          {"cross_check", o.match.cross_check},
          {"epipolar_check", o.epipolar.enabled},
          {"epipolar_threshold_px", o.epipolar.threshold_px},
          {"epipolar_confidence", o.epipolar.confidence},
          {"true_distance_m", o.same_place.distance_m},
          {"true_heading_deg", o.same_place.heading_deg},
          {"revisit_gap_s", o.revisit_gap_s},
          {"max_keypoints", o.features.max_keypoints},
          {"grid", {o.features.grid.width, o.features.grid.height}},
          {"skip_frozen", o.features.skip_frozen},
          {"rectification_alpha", o.features.rectification_alpha},
          {"thermal", to_json(o.features.thermal)}};
}

bool over_threshold(const LoopCandidate& c, const LoopBenchmarkOptions& o) { return c.score >= o.score_threshold; }

// Table 15's rows (every candidate over the score threshold), loop numbers
// for the accepted ones, plus the ground truth's verdict.
Json table_json(const LoopBenchmarkResult& r, const LoopBenchmarkOptions& o) {
  Json rows = Json::array();
  int loop = 0;
  for (const LoopCandidate& c : r.candidates) {
    if (!over_threshold(c, o)) continue;
    const bool accepted = c.verification.accepted;
    rows.push_back({{"loop", accepted ? Json(++loop) : Json()},
                    {"query_image", c.query},
                    {"match_image", c.match},
                    {"query_pair", r.images[c.query].pair_index},
                    {"match_pair", r.images[c.match].pair_index},
                    {"score", c.score},
                    {"rms_px", c.verification.rms_px},
                    {"matches", c.verification.matches},
                    {"node_matches", c.verification.node_matches},
                    {"time_difference_s", c.time_difference_s},
                    {"accepted", accepted},
                    {"rejected_by", accepted ? Json() : Json(c.verification.rejected_by)},
                    {"distance_m", optional_json(c.distance_m)},
                    {"heading_deg", optional_json(c.heading_deg)},
                    {"true", optional_json(c.same_place)}});
  }
  return rows;
}

// Every query's best match, over the threshold or not: what the curve is made of.
Json queries_json(const LoopBenchmarkResult& r) {
  Json rows = Json::array();
  for (const LoopCandidate& c : r.candidates)
    rows.push_back({{"query_image", c.query},
                    {"match_image", c.match},
                    {"score", c.score},
                    {"rms_px", c.verification.rms_px},
                    {"matches", c.verification.matches},
                    {"node_matches", c.verification.node_matches},
                    {"verified", c.verification.accepted},
                    {"revisit", r.images[c.query].revisit},
                    {"true", optional_json(c.same_place)},
                    {"finds_revisit", c.finds_revisit}});
  return rows;
}

Json point_json(const PrPoint& p) {
  return {{"threshold", p.threshold},
          {"accepted", p.accepted},
          {"true", p.true_accepted},
          {"revisits_found", p.revisits_found},
          {"precision", optional_json(p.precision)},
          {"recall", optional_json(p.recall)}};
}

Json summary_json(const LoopBenchmarkResult& r) {
  const PrPoint& p = r.at_threshold;
  const bool truth = r.has_ground_truth;
  return {{"images", r.images.size()},
          {"queries", r.candidates.size()},
          {"candidates", p.accepted},
          {"true", truth ? Json(p.true_accepted) : Json()},
          {"false", truth ? Json(p.accepted - p.true_accepted) : Json()},
          {"precision", optional_json(p.precision)},
          {"revisits", truth ? Json(r.revisits) : Json()},
          {"revisits_found", truth ? Json(p.revisits_found) : Json()},
          {"recall", optional_json(p.recall)}};
}

std::string fixed(double v, int digits) {
  char text[32];
  std::snprintf(text, sizeof text, "%.*f", digits, v);
  return text;
}

template <typename T>
std::string fixed(const std::optional<T>& v, int digits) {
  return v ? fixed(static_cast<double>(*v), digits) : "-";
}

void write_text(const fs::path& file, const std::string& text) {
  std::ofstream out(file);
  out << text;
  if (!out) throw DataError(file, "cannot write");
}

}  // namespace

Json loops_json(const LoopBenchmarkResult& r, const LoopBenchmarkOptions& o, const Vocabulary& vocabulary,
                const Json& pipeline_json, const std::string& pipeline_source) {
  Json best, score_only_best;
  if (r.best_at_full_precision) best = point_json(*r.best_at_full_precision);
  if (r.score_only_best) score_only_best = point_json(*r.score_only_best);
  Json curve = Json::array(), score_only_curve = Json::array();
  for (const PrPoint& p : r.curve) curve.push_back(point_json(p));
  for (const PrPoint& p : r.score_only_curve) score_only_curve.push_back(point_json(p));
  return {{"schema", "firebot.loops/1"},
          {"dataset", o.dataset.string()},
          {"vocabulary_file", o.vocabulary_name},
          {"settings", settings_json(o)},
          {"vocabulary", vocabulary_header(vocabulary)},
          {"pipeline", pipeline_json},
          {"pipeline_source", pipeline_source},
          {"images", r.images.size()},
          {"frozen_skipped", r.frozen_skipped},
          {"ground_truth", r.has_ground_truth},
          {"loops", table_json(r, o)},
          {"queries", queries_json(r)},
          {"summary", summary_json(r)},
          {"precision_recall", curve},
          {"best_recall_at_precision_1", best},
          {"precision_recall_score_only", score_only_curve},
          {"best_recall_at_precision_1_score_only", score_only_best},
          {"warnings", r.warnings},
          {"seconds", r.seconds},
          {"environment", {{"cpu", cpu_model()}, {"commit", git_commit()}, {"utc", utc_now()}}}};
}

std::string loops_markdown(const LoopBenchmarkResult& r, const LoopBenchmarkOptions& o, const Vocabulary& vocabulary) {
  const VocabularyInfo& v = vocabulary.info();
  const PrPoint& p = r.at_threshold;
  std::ostringstream md;
  md << "# Loop candidates: " << o.dataset.filename().string() << "\n\n";
  md << "Vocabulary " << o.vocabulary_name << " (" << v.pipeline_name << ", descriptor " << v.descriptor_type
     << ", k = " << v.branching << ", L = " << v.levels << ", " << vocabulary.words() << " words, "
     << to_string(v.scoring) << " score). One pair in " << o.every << ": " << r.images.size() << " images ("
     << r.frozen_skipped << " frozen skipped); each query against earlier images at least " << fixed(o.min_gap_s, 1)
     << " s older; score >= " << fixed(o.score_threshold, 3) << ", RMS <= " << fixed(o.verification.max_rms_px, 1)
     << " px, >= " << o.verification.min_matches << " matches"
     << (o.epipolar.enabled ? " (those of the direct-index nodes that fit one epipolar geometry)" : "") << ".\n\n";
  md << "Candidates: " << p.accepted;
  if (r.has_ground_truth) {
    md << " (" << p.true_accepted << " true, " << p.accepted - p.true_accepted << " false; precision "
       << fixed(p.precision, 3) << "). Revisits: " << r.revisits << ", found " << p.revisits_found << " (recall "
       << fixed(p.recall, 3) << "). Best recall at precision 1.0: ";
    if (r.best_at_full_precision)
      md << fixed(r.best_at_full_precision->recall, 3)
         << " at score >= " << fixed(r.best_at_full_precision->threshold, 4);
    else
      md << "none (no threshold accepts only true candidates)";
    md << "; by the score alone (no feature check): ";
    if (r.score_only_best)
      md << fixed(r.score_only_best->recall, 3) << " at score >= " << fixed(r.score_only_best->threshold, 4);
    else
      md << "none";
    md << ". True: camera centres within " << fixed(o.same_place.distance_m, 2) << " m and optical axes within "
       << fixed(o.same_place.heading_deg, 0) << " deg; a revisit: such an image more than " << fixed(o.revisit_gap_s, 1)
       << " s earlier.";
  } else {
    md << " (no ground truth: not judged).";
  }
  md << "\n\n| Loop | Query image | Match image | Score | RMS error | Matches | Time difference | Distance | Heading | "
        "True |\n"
     << "|---|---|---|---|---|---|---|---|---|---|\n";
  int loop = 0;
  std::size_t rejected = 0;
  for (const LoopCandidate& c : r.candidates) {
    if (!over_threshold(c, o)) continue;
    if (!c.verification.accepted) {
      ++rejected;
      continue;
    }
    md << "| " << ++loop << " | " << c.query << " | " << c.match << " | " << fixed(c.score, 4) << " | "
       << fixed(c.verification.rms_px, 2) << " | " << c.verification.matches << " | " << fixed(c.time_difference_s, 1)
       << " s | " << fixed(c.distance_m, 2) << " m | " << fixed(c.heading_deg, 1) << " deg | "
       << (c.same_place ? (*c.same_place ? "yes" : "no") : "-") << " |\n";
  }
  md << "\n" << rejected << " more queries scored over the threshold but failed the feature check (loops.json).\n";
  return md.str();
}

void write_loop_outputs(const fs::path& out, const LoopBenchmarkResult& r, const LoopBenchmarkOptions& o,
                        const Vocabulary& vocabulary, const Json& pipeline_json, const std::string& pipeline_source) {
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec || !fs::is_directory(out))
    throw DataError(out, "cannot create the output folder" + (ec ? ": " + ec.message() : std::string()));
  write_text(out / "loops.json", loops_json(r, o, vocabulary, pipeline_json, pipeline_source).dump(1) + "\n");
  write_text(out / "loops.md", loops_markdown(r, o, vocabulary));
  std::vector<std::pair<int, int>> accepted;
  for (const LoopCandidate& c : r.candidates)
    if (over_threshold(c, o) && c.verification.accepted) accepted.emplace_back(c.query, c.match);
  write_image_png(out / "similarity.png", similarity_heatmap(r.similarity, accepted));
}

}  // namespace firebot::places
