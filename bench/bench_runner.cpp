#include "bench/bench_runner.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <opencv2/core/utility.hpp>
#include <optional>
#include <thread>

#include "bench/ground_truth.h"
#include "core/error.h"
#include "core/run_environment.h"
#include "core/progress.h"
#include "features/frame_preparation.h"

namespace firebot {
namespace fs = std::filesystem;
namespace {

// ---- environment ----------------------------------------------------------

Json to_json(const MeanStd& s) { return {{"mean", s.mean}, {"std", s.std}}; }

// ---- one prepared stereo pair ----------------------------------------------

struct PreparedPair {
  StereoFrame frames;
  cv::Mat depth_m;  // ground-truth depth of the left camera, empty when none
};

// ---- per-frame measurements of one pipeline --------------------------------

struct FrameRecord {
  std::size_t index = 0;
  TimestampNs t_ns = 0;
  std::size_t keypoints = 0, keypoints_right = 0, matches = 0, inliers = 0;
  double seconds = 0.0;
  std::optional<double> entropy;  // of the inliers' left positions
  bool has_ground_truth = false;
  std::size_t gt_evaluable = 0, gt_correct = 0;                  // matches with a trustworthy true position
  std::size_t gt_evaluable_inliers = 0, gt_correct_inliers = 0;  // the same among RANSAC inliers
};

FrameRecord measure(const Pipeline& pipeline, const PreparedPair& pair, const BenchOptions& options,
                    const StereoGroundTruth* truth) {
  // The timed part of the protocol (sec. 4.4.2): detection, description and
  // matching; a steady clock, single-threaded only if the caller set
  // cv::setNumThreads(1).
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  const PairFeatures f = pipeline.run(pair.frames.left, pair.frames.right);
  const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
  FrameRecord r;
  r.index = pair.frames.index;
  r.t_ns = pair.frames.t_ns;
  r.keypoints = f.left.size();
  r.keypoints_right = f.right.size();
  r.matches = f.matches.size();
  r.seconds = seconds;
  std::vector<cv::Point2f> left, right;
  for (const cv::DMatch& m : f.matches) {
    left.push_back(f.left[static_cast<std::size_t>(m.queryIdx)].pt);
    right.push_back(f.right[static_cast<std::size_t>(m.trainIdx)].pt);
  }
  const std::vector<bool> inlier = ransac_fundamental_inliers(left, right, options.ransac);
  std::vector<cv::Point2f> inlier_points;
  for (std::size_t i = 0; i < inlier.size(); ++i)
    if (inlier[i]) inlier_points.push_back(left[i]);
  r.inliers = inlier_points.size();
  r.entropy = distribution_entropy(inlier_points, pair.frames.left.img8.size(), options.grid);
  if (truth != nullptr && !pair.depth_m.empty()) {
    r.has_ground_truth = true;
    for (std::size_t i = 0; i < left.size(); ++i) {
      const auto true_right = truth->right_position(pair.depth_m, left[i]);
      if (!true_right) continue;
      const cv::Point2f d = *true_right - right[i];
      const bool correct = std::hypot(d.x, d.y) <= options.ground_truth_tolerance_px;
      ++r.gt_evaluable;
      r.gt_correct += correct;
      if (inlier[i]) {
        ++r.gt_evaluable_inliers;
        r.gt_correct_inliers += correct;
      }
    }
  }
  return r;
}

Json frame_json(const FrameRecord& r) {
  Json j = {{"index", r.index},         {"t_ns", r.t_ns},       {"keypoints", r.keypoints},
            {"keypoints_right", r.keypoints_right}, {"matches", r.matches}, {"inliers", r.inliers},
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
Json summarise(const Pipeline& pipeline, const std::string& dataset, const std::vector<FrameRecord>& records,
               bool per_frame) {
  std::vector<double> kps, kps_r, rate, matches, rec, inliers, ent, ent_counts, ms;
  std::vector<double> precision, inlier_precision, wrong;
  std::size_t no_matches = 0, below_ransac = 0, no_inliers = 0, gt_frames = 0;
  double seconds = 0.0;
  for (const FrameRecord& r : records) {
    kps.push_back(static_cast<double>(r.keypoints));
    kps_r.push_back(static_cast<double>(r.keypoints_right));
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
                 {"pipeline", pipeline.name()},
                 {"extractor", pipeline.extractor_type()},
                 {"descriptor", pipeline.descriptor_type().empty() ? Json() : Json(pipeline.descriptor_type())},
                 {"matcher", pipeline.matcher_type()},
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

// ---- one dataset -------------------------------------------------------------

std::optional<std::string> heat_level(const fs::path& root) {
  const fs::path scene = root / "scene.json";
  std::error_code ec;
  if (!fs::exists(scene, ec)) return std::nullopt;
  const Json j = read_json_file(scene.string());
  if (j.contains("heat_level") && j["heat_level"].is_string()) return j["heat_level"].get<std::string>();
  return std::nullopt;
}

std::string dataset_name(const fs::path& root) {
  const fs::path clean = root.lexically_normal();
  const std::string name = (clean.has_filename() ? clean : clean.parent_path()).filename().string();
  return name.empty() ? root.string() : name;
}

bool stop_requested(const BenchOptions& options) { return options.stop_signal && options.stop_signal->load() != 0; }

// Keeps the pairs that every pipeline finished, so all means cover the same pairs.
void keep_common_pairs(std::vector<std::vector<FrameRecord>>& records) {
  std::size_t common = records[0].size();
  for (const auto& r : records) common = std::min(common, r.size());
  for (auto& r : records) r.resize(common);
}

// Loads, preprocesses and rectifies pairs [begin, end) of `indices`; frozen
// pairs are skipped (and counted) when asked. Never timed.
std::vector<PreparedPair> prepare_chunk(const AslDataset& dataset, const std::vector<std::size_t>& indices,
                                        std::size_t begin, std::size_t end, const BenchOptions& options,
                                        FramePreparation& preparation, const StereoGroundTruth& truth,
                                        std::size_t& frozen_skipped) {
  std::vector<PreparedPair> chunk;
  for (std::size_t k = begin; k < end; ++k) {
    PreparedPair p;
    p.frames = dataset.load_pair(indices[k]);
    if (!preparation.prepare(p.frames) && options.skip_frozen) {
      ++frozen_skipped;
      continue;
    }
    p.depth_m = truth.depth_for(p.frames.t_ns);
    chunk.push_back(std::move(p));
  }
  return chunk;
}

// Runs the pipelines over a chunk: one thread, or `jobs` threads each taking
// every jobs-th pipeline.
void measure_chunk(const std::vector<std::unique_ptr<Pipeline>>& pipelines, const std::vector<PreparedPair>& chunk,
                   const BenchOptions& options, const StereoGroundTruth* truth,
                   std::vector<std::vector<FrameRecord>>& records) {
  auto work = [&](std::size_t first, std::size_t step) {
    for (std::size_t p = first; p < pipelines.size(); p += step)
      for (const PreparedPair& pair : chunk) {
        if (stop_requested(options)) return;  // the caller keeps the pairs every pipeline finished
        records[p].push_back(measure(*pipelines[p], pair, options, truth));
      }
  };
  const auto jobs = static_cast<std::size_t>(std::max(1, options.jobs));
  if (jobs == 1) {
    work(0, 1);
    return;
  }
  std::vector<std::thread> threads;
  std::vector<std::exception_ptr> errors(jobs);
  for (std::size_t j = 0; j < jobs; ++j)
    threads.emplace_back([&, j] {
      try {
        work(j, jobs);
      } catch (...) {
        errors[j] = std::current_exception();
      }
    });
  for (auto& t : threads) t.join();
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
}

void add_speed_ratios(Json& results, std::size_t first, const std::string& reference) {
  double reference_ms = 0.0;
  for (std::size_t i = first; i < results.size(); ++i)
    if (results[i]["pipeline"] == reference) reference_ms = results[i]["metrics"]["time_ms"]["mean"].get<double>();
  if (reference_ms <= 0.0) return;
  for (std::size_t i = first; i < results.size(); ++i)
    results[i]["metrics"]["speed_ratio"] = results[i]["metrics"]["time_ms"]["mean"].get<double>() / reference_ms;
}

// Returns the signal that stopped it (BenchOptions::stop_signal), 0 when it ran through.
int run_dataset(const fs::path& root, const BenchOptions& options, const std::vector<std::unique_ptr<Pipeline>>& pipelines,
                Json& run) {
  const AslDataset dataset(root);
  if (!dataset.calibration())
    throw DataError(root, "no camera calibration (mav0/cam0/sensor.yaml, cam1/sensor.yaml): the benchmark needs "
                          "rectified pairs");
  std::vector<std::size_t> indices;
  try {
    indices = dataset.select(options.selection);
  } catch (const ConfigError& e) {
    throw DataError(root, e.what());  // name the sequence the selection does not fit
  }
  if (indices.empty()) throw DataError(root, "no stereo pairs to benchmark (none paired, or the selection is empty)");
  const Rectification rect = build_rectification(*dataset.calibration(), options.rectification_alpha);
  const StereoGroundTruth truth(root, *dataset.calibration(), rect);
  FramePreparation preparation(options.thermal, rect);

  const std::string name = dataset_name(root);
  std::vector<std::vector<FrameRecord>> records(pipelines.size());
  std::size_t frozen_skipped = 0;
  // Writes the dataset's block from what was measured; `error` marks a
  // dataset cut short (a corrupt frame), whose means cover the pairs before it.
  const auto wall_start = std::chrono::steady_clock::now();
  auto record_results = [&](std::size_t pairs_done, const char* error) {
    std::size_t used = records.empty() ? 0 : records[0].size();
    // The runner's own overhead: wall time of the dataset minus the timed part.
    double timed_s = 0.0;
    for (const auto& per_pipeline : records)
      for (const FrameRecord& r : per_pipeline) timed_s += r.seconds;
    const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
    const auto heat = heat_level(root);
    run["datasets"].push_back({{"name", name},
                               {"path", root.string()},
                               {"heat_level", heat ? Json(*heat) : Json()},
                               {"pairs_selected", indices.size()},
                               {"pairs_done", pairs_done},
                               {"pairs_used", used},
                               {"frozen_skipped", frozen_skipped},
                               {"ground_truth", truth.available() ? "depth" : "none"},
                               {"error", error ? Json(error) : Json()},
                               {"wall_s", wall_s},
                               {"timed_s", timed_s},
                               {"overhead_share", wall_s > 0 && options.jobs == 1 ? Json(1.0 - timed_s / wall_s) : Json()}});
    const std::size_t first = run["results"].size();
    for (std::size_t p = 0; p < pipelines.size(); ++p)
      run["results"].push_back(summarise(*pipelines[p], name, records[p], options.per_frame));
    add_speed_ratios(run["results"], first, options.reference_pipeline);
  };
  Progress progress("bench " + name, indices.size(), options.progress);
  std::size_t done = 0;
  try {
    for (std::size_t begin = 0; begin < indices.size(); begin += options.chunk_pairs) {
      const std::size_t end = std::min(indices.size(), begin + options.chunk_pairs);
      const auto chunk =
          prepare_chunk(dataset, indices, begin, end, options, preparation, truth, frozen_skipped);
      measure_chunk(pipelines, chunk, options, truth.available() ? &truth : nullptr, records);
      if (stop_requested(options)) {
        progress.finish();
        keep_common_pairs(records);
        const int signal = options.stop_signal->load();
        record_results(done, ("stopped by signal " + std::to_string(signal)).c_str());
        return signal;
      }
      done = end;
      progress.advance(end - begin);
    }
  } catch (const std::exception& e) {
    // Any exception, a plugin's own included: what was measured is kept.
    progress.finish();
    keep_common_pairs(records);
    record_results(done, e.what());
    throw;
  }
  progress.finish();
  record_results(done, nullptr);
  return 0;
}

}  // namespace

std::string fnv1a64_hex(const std::string& text) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (const unsigned char c : text) {
    h ^= c;
    h *= 0x100000001b3ULL;
  }
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(h));
  return hex;
}

Json run_header(const BenchOptions& options) {
  Json environment = build_environment();
  environment.update(Json{
      {"config_file", options.config_file.string()},
      {"config_hash", "fnv1a64:" + fnv1a64_hex(options.config_text)},
      {"jobs", options.jobs},
      {"timing_under_load", options.jobs > 1},
      {"opencv_threads", 1},
  });
  const Json protocol = {
      {"ransac",
       {{"model", "fundamental"},
        {"threshold_px", options.ransac.threshold_px},
        {"confidence", options.ransac.confidence},
        {"min_matches", options.ransac.min_matches}}},
      {"entropy_bins", {options.grid.columns, options.grid.rows}},
      {"ground_truth_tolerance_px", options.ground_truth_tolerance_px},
      {"rectification_alpha", options.rectification_alpha},
      {"selection",
       {{"first", options.selection.first},
        {"count", options.selection.count ? Json(*options.selection.count) : Json(0)},
        {"stride", options.selection.stride}}},
      {"skip_frozen", options.skip_frozen},
      {"thermal", to_json(options.thermal)},
  };
  return {{"schema", "firebot.bench/1"},
          {"created_utc", utc_now()},
          {"completed", false},
          {"error", Json()},
          {"environment", environment},
          {"protocol", protocol},
          {"reference_pipeline", Json()},
          {"datasets", Json::array()},
          {"results", Json::array()}};
}

void run_benchmark(const BenchOptions& options, const std::vector<std::unique_ptr<Pipeline>>& pipelines, Json& run) {
  if (pipelines.empty()) throw ConfigError("bench: no pipelines to run");
  if (options.datasets.empty()) throw ConfigError("bench: no dataset given (--dataset DIR)");
  if (options.chunk_pairs == 0) throw ConfigError("bench: chunk_pairs must be at least 1");
  run = run_header(options);
  for (const auto& p : pipelines)
    if (p->name() == options.reference_pipeline) run["reference_pipeline"] = p->name();
  // The timed part is single-threaded (sec. 4.4.2); restore the setting after.
  const int threads_before = cv::getNumThreads();
  cv::setNumThreads(1);
  int signal = 0;
  try {
    for (const fs::path& root : options.datasets) {
      signal = run_dataset(root, options, pipelines, run);
      if (signal) break;
    }
  } catch (const std::exception& e) {
    cv::setNumThreads(threads_before);
    run["error"] = e.what();
    throw;
  }
  cv::setNumThreads(threads_before);
  run["interrupted_by_signal"] = signal;
  if (signal) {
    run["error"] = "stopped by signal " + std::to_string(signal) + " (partial: the datasets listed)";
    return;
  }
  run["completed"] = true;
}

}  // namespace firebot
