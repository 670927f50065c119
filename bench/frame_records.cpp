#include "bench/frame_records.h"

#include <type_traits>

#include "bench/metrics.h"
#include "core/error.h"

namespace firebot {
namespace {

Json to_json(const MeanStd& s) { return {{"mean", s.mean}, {"std", s.std}}; }

// The value at `key` as T, with its JSON type checked first: a float or a
// negative number read as a count would be undefined (or wrap around).
template <typename T>
T field(const Json& j, const char* key, const std::string& where) {
  if (!j.is_object() || !j.contains(key)) throw ConfigError(where + ": per-pair record without \"" + key + "\"");
  const Json& v = j.at(key);
  bool ok = false;
  if constexpr (std::is_floating_point_v<T>)
    ok = v.is_number();
  else if constexpr (std::is_unsigned_v<T>)
    ok = v.is_number_unsigned() || (v.is_number_integer() && v.get<long long>() >= 0);
  else
    ok = v.is_number_integer();
  if (!ok)
    throw ConfigError(where + ": per-pair record's \"" + key + "\" is not a " +
                      (std::is_floating_point_v<T> ? "number"
                       : std::is_unsigned_v<T>     ? "non-negative integer"
                                                   : "integer"));
  return v.get<T>();
}

}  // namespace

Json frame_json(const FrameRecord& r) {
  Json j = {{"index", r.index},           {"t_ns", r.t_ns},
            {"keypoints", r.keypoints},   {"keypoints_right", r.keypoints_right},
            {"described", r.described},   {"described_right", r.described_right},
            {"matches", r.matches},       {"inliers", r.inliers},
            {"time_ms", r.seconds * 1e3}, {"entropy", r.entropy ? Json(*r.entropy) : Json()}};
  if (r.has_ground_truth) {
    j["true_correct"] = r.gt_correct;
    j["true_evaluable"] = r.gt_evaluable;
    j["true_correct_inliers"] = r.gt_correct_inliers;
    j["true_evaluable_inliers"] = r.gt_evaluable_inliers;
  }
  return j;
}

// The means of DESIGN.md's table over the frames of one dataset x pipeline.
Json summarise(const PipelineNames& pipeline, const std::string& dataset, const std::vector<FrameRecord>& records,
               bool per_frame) {
  std::vector<double> kps, kps_r, described, rate, matches, rec, inliers, ent, ent_counts, ms;
  std::vector<double> precision, inlier_precision, wrong;
  std::size_t no_matches = 0, below_ransac = 0, no_inliers = 0, gt_frames = 0;
  double seconds = 0.0;
  for (const FrameRecord& r : records) {
    kps.push_back(static_cast<double>(r.keypoints));
    kps_r.push_back(static_cast<double>(r.keypoints_right));
    described.push_back(static_cast<double>(r.described));
    rate.push_back(match_rate(r.matches, r.keypoints));
    matches.push_back(static_cast<double>(r.matches));
    rec.push_back(recall(r.inliers, r.matches));
    inliers.push_back(static_cast<double>(r.inliers));
    ms.push_back(r.seconds * 1e3);
    seconds += r.seconds;
    no_matches += r.matches == 0;
    below_ransac += r.matches > 0 && r.matches < 8;
    if (r.entropy) {
      ent.push_back(*r.entropy);
      ent_counts.push_back(*r.entropy * static_cast<double>(r.inliers));
    } else {
      ++no_inliers;
    }
    if (r.has_ground_truth) {
      ++gt_frames;
      if (r.gt_evaluable > 0) precision.push_back(static_cast<double>(r.gt_correct) / r.gt_evaluable);
      if (r.gt_evaluable_inliers > 0) {
        inlier_precision.push_back(static_cast<double>(r.gt_correct_inliers) / r.gt_evaluable_inliers);
        wrong.push_back(static_cast<double>(r.gt_evaluable_inliers - r.gt_correct_inliers));
      }
    }
  }
  const MeanStd rate_s = mean_std(rate), recall_s = mean_std(rec);
  auto optional_stat = [](const std::vector<double>& v) { return v.empty() ? Json() : to_json(mean_std(v)); };
  Json metrics = {
      {"keypoints", to_json(mean_std(kps))},
      {"keypoints_right", to_json(mean_std(kps_r))},
      {"described", to_json(mean_std(described))},
      {"match_rate", to_json(rate_s)},
      {"matches", to_json(mean_std(matches))},
      {"recall", to_json(recall_s)},
      {"correct_matches", to_json(mean_std(inliers))},
      {"efficiency", efficiency(rate_s.mean, recall_s.mean)},
      {"entropy", optional_stat(ent)},
      {"entropy_counts", optional_stat(ent_counts)},
      {"time_ms", to_json(mean_std(ms))},
      {"fps", seconds > 0 ? static_cast<double>(records.size()) / seconds : 0.0},
      {"speed_ratio", Json()},
      {"true_precision", gt_frames ? optional_stat(precision) : Json()},
      {"inlier_precision", gt_frames ? optional_stat(inlier_precision) : Json()},
      {"wrong_inliers", gt_frames ? optional_stat(wrong) : Json()},
      {"ground_truth_frames", gt_frames},
  };
  Json result = {{"dataset", dataset},
                 {"pipeline", pipeline.name},
                 {"extractor", pipeline.extractor},
                 {"descriptor", pipeline.descriptor.empty() ? Json() : Json(pipeline.descriptor)},
                 {"matcher", pipeline.matcher},
                 {"frames", records.size()},
                 {"frames_without_matches", no_matches},
                 {"frames_below_ransac_minimum", below_ransac},
                 {"frames_without_inliers", no_inliers},
                 {"metrics", metrics}};
  if (per_frame) {
    Json frames = Json::array();
    for (const FrameRecord& r : records) frames.push_back(frame_json(r));
    result["per_frame"] = frames;
  }
  return result;
}

FrameRecord frame_record_from_json(const Json& j, const std::string& where) {
  FrameRecord r;
  r.index = field<std::size_t>(j, "index", where);
  r.t_ns = field<TimestampNs>(j, "t_ns", where);
  r.keypoints = field<std::size_t>(j, "keypoints", where);
  r.keypoints_right = field<std::size_t>(j, "keypoints_right", where);
  // Run files from before the detected counts were kept: "keypoints" then
  // counted the described ones, which is all that can be known.
  r.described = j.contains("described") ? field<std::size_t>(j, "described", where) : r.keypoints;
  r.described_right = j.contains("described_right") ? field<std::size_t>(j, "described_right", where) : r.keypoints_right;
  r.matches = field<std::size_t>(j, "matches", where);
  r.inliers = field<std::size_t>(j, "inliers", where);
  r.seconds = field<double>(j, "time_ms", where) / 1e3;  // timings are kept, not reproduced
  if (!j.contains("entropy")) throw ConfigError(where + ": per-pair record without \"entropy\"");
  if (!j["entropy"].is_null()) r.entropy = field<double>(j, "entropy", where);
  r.has_ground_truth = j.contains("true_correct");
  if (r.has_ground_truth) {
    r.gt_correct = field<std::size_t>(j, "true_correct", where);
    r.gt_evaluable = field<std::size_t>(j, "true_evaluable", where);
    r.gt_correct_inliers = field<std::size_t>(j, "true_correct_inliers", where);
    r.gt_evaluable_inliers = field<std::size_t>(j, "true_evaluable_inliers", where);
  }
  return r;
}

void add_speed_ratios(Json& results, std::size_t first, const std::string& reference) {
  double reference_ms = 0.0;
  for (std::size_t i = first; i < results.size(); ++i)
    if (results[i]["pipeline"] == reference) reference_ms = results[i]["metrics"]["time_ms"]["mean"].get<double>();
  if (reference_ms <= 0.0) return;
  for (std::size_t i = first; i < results.size(); ++i)
    results[i]["metrics"]["speed_ratio"] = results[i]["metrics"]["time_ms"]["mean"].get<double>() / reference_ms;
}

}  // namespace firebot
