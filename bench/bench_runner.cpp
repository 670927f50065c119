#include "bench/bench_runner.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <opencv2/core/utility.hpp>
#include <optional>
#include <thread>

#include "bench/frame_records.h"
#include "bench/ground_truth.h"
#include "core/error.h"
#include "core/run_environment.h"
#include "core/progress.h"
#include "features/frame_preparation.h"

namespace firebot {
namespace fs = std::filesystem;
namespace {

// ---- environment ----------------------------------------------------------

// ---- one prepared stereo pair ----------------------------------------------

struct PreparedPair {
  StereoFrame frames;
  cv::Mat depth_m;  // ground-truth depth of the left camera, empty when none
};

// ---- per-frame measurements of one pipeline --------------------------------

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
  r.keypoints = f.detected_left;
  r.keypoints_right = f.detected_right;
  r.described = f.left.size();
  r.described_right = f.right.size();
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

// Runs the given pipelines (positions in `pipelines`) over a chunk: one
// thread, or `jobs` threads each taking every jobs-th of them.
void measure_chunk(const std::vector<std::unique_ptr<Pipeline>>& pipelines, const std::vector<std::size_t>& which,
                   const std::vector<PreparedPair>& chunk, const BenchOptions& options,
                   const StereoGroundTruth* truth, std::vector<std::vector<FrameRecord>>& records) {
  auto work = [&](std::size_t first, std::size_t step) {
    for (std::size_t k = first; k < which.size(); k += step)
      for (const PreparedPair& pair : chunk) {
        if (stop_requested(options)) return;  // the caller keeps the pairs every pipeline finished
        records[which[k]].push_back(measure(*pipelines[which[k]], pair, options, truth));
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

// Consecutive selected pairs [begin, end) and the pipelines to run on them.
struct Block {
  std::size_t begin = 0, end = 0;
  std::vector<std::size_t> pipelines;
  std::size_t frozen_skipped = 0;
};

// An unsharded run: every pipeline on chunks of chunk_pairs. A shard: its
// items of dataset `d` (shard_plan.h), one block per begin.
std::vector<Block> blocks_of(std::size_t d, std::size_t pairs, std::size_t pipeline_count,
                             const std::vector<WorkItem>* items, std::size_t chunk_pairs) {
  std::vector<Block> blocks;
  if (items == nullptr) {
    std::vector<std::size_t> all(pipeline_count);
    for (std::size_t p = 0; p < pipeline_count; ++p) all[p] = p;
    for (std::size_t begin = 0; begin < pairs; begin += chunk_pairs)
      blocks.push_back({begin, std::min(pairs, begin + chunk_pairs), all});
    return blocks;
  }
  for (const WorkItem& item : *items) {  // ordered by (dataset, begin, pipeline)
    if (item.dataset != d) continue;
    if (blocks.empty() || blocks.back().begin != item.begin) blocks.push_back({item.begin, item.end, {}});
    blocks.back().pipelines.push_back(item.pipeline);
  }
  return blocks;
}


std::vector<std::size_t> selected_pairs(const AslDataset& dataset, const fs::path& root, const BenchOptions& options) {
  std::vector<std::size_t> indices;
  try {
    indices = dataset.select(options.selection);
  } catch (const ConfigError& e) {
    throw DataError(root, e.what());  // name the sequence the selection does not fit
  }
  if (indices.empty()) throw DataError(root, "no stereo pairs to benchmark (none paired, or the selection is empty)");
  return indices;
}

Json blocks_json(const std::vector<Block>& blocks, std::size_t done_blocks) {
  Json j = Json::array();
  for (std::size_t b = 0; b < done_blocks; ++b)
    j.push_back({{"begin", blocks[b].begin}, {"end", blocks[b].end}, {"frozen_skipped", blocks[b].frozen_skipped}});
  return j;
}

// Returns the signal that stopped it (BenchOptions::stop_signal), 0 when it
// ran through. `items`: the shard's work (null: the whole run).
int run_dataset(std::size_t d, const BenchOptions& options, const std::vector<std::unique_ptr<Pipeline>>& pipelines,
                const std::vector<WorkItem>* items, Json& run) {
  const fs::path& root = options.datasets[d];
  const AslDataset dataset(root);
  if (!dataset.calibration())
    throw DataError(root, "no camera calibration (mav0/cam0/sensor.yaml, cam1/sensor.yaml): the benchmark needs "
                          "rectified pairs");
  const std::vector<std::size_t> indices = selected_pairs(dataset, root, options);
  const Rectification rect = build_rectification(*dataset.calibration(), options.rectification_alpha);
  const StereoGroundTruth truth(root, *dataset.calibration(), rect);
  FramePreparation preparation(options.thermal, rect);
  std::vector<Block> blocks = blocks_of(d, indices.size(), pipelines.size(), items, options.chunk_pairs);

  const std::string name = dataset_name(root);
  std::vector<std::vector<FrameRecord>> records(pipelines.size());
  std::size_t frozen_skipped = 0, done_blocks = 0, done = 0;
  // Writes the dataset's block from what was measured; `error` marks a
  // dataset cut short (a corrupt frame), whose means cover the pairs before it.
  const auto wall_start = std::chrono::steady_clock::now();
  auto record_results = [&](const char* error) {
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
                               {"pairs_done", done},
                               {"pairs_used", used},
                               {"frozen_skipped", frozen_skipped},
                               {"ground_truth", truth.available() ? "depth" : "none"},
                               {"error", error ? Json(error) : Json()},
                               {"wall_s", wall_s},
                               {"timed_s", timed_s},
                               {"overhead_share", wall_s > 0 && options.jobs == 1 ? Json(1.0 - timed_s / wall_s) : Json()}});
    // A shard keeps every pair's record, for the merge; its pairs_used is
    // then the merge's to compute.
    if (options.shard.sharded()) run["datasets"].back()["shard_blocks"] = blocks_json(blocks, done_blocks);
    const std::size_t first = run["results"].size();
    for (std::size_t p = 0; p < pipelines.size(); ++p) {
      const Pipeline& pipeline = *pipelines[p];
      const PipelineNames names{pipeline.name(), pipeline.extractor_type(), pipeline.descriptor_type(),
                                pipeline.matcher_type()};
      run["results"].push_back(summarise(names, name, records[p], options.per_frame || options.shard.sharded()));
    }
    add_speed_ratios(run["results"], first, options.reference_pipeline);
  };
  std::size_t work_pairs = 0;
  for (const Block& b : blocks) work_pairs += b.end - b.begin;
  Progress progress("bench " + name, work_pairs, options.progress);
  std::size_t prepared_up_to = 0;  // frozen detection has seen the pairs before this position
  try {
    for (Block& block : blocks) {
      // Frozen detection compares a frame with the one before it: a block
      // that does not follow the last prepared pair starts from that pair.
      if (block.begin > 0 && block.begin != prepared_up_to) {
        StereoFrame previous = dataset.load_pair(indices[block.begin - 1]);
        preparation.prepare(previous);
      }
      for (std::size_t begin = block.begin; begin < block.end; begin += options.chunk_pairs) {
        const std::size_t end = std::min(block.end, begin + options.chunk_pairs);
        const auto chunk =
            prepare_chunk(dataset, indices, begin, end, options, preparation, truth, block.frozen_skipped);
        measure_chunk(pipelines, block.pipelines, chunk, options, truth.available() ? &truth : nullptr, records);
        prepared_up_to = end;
        if (stop_requested(options)) {
          progress.finish();
          if (!options.shard.sharded()) keep_common_pairs(records);
          const int signal = options.stop_signal->load();
          record_results(("stopped by signal " + std::to_string(signal)).c_str());
          return signal;
        }
        done += end - begin;
        progress.advance(end - begin);
      }
      frozen_skipped += block.frozen_skipped;
      ++done_blocks;
    }
  } catch (const std::exception& e) {
    // Any exception, a plugin's own included: what was measured is kept.
    progress.finish();
    if (!options.shard.sharded()) keep_common_pairs(records);
    record_results(e.what());
    throw;
  }
  progress.finish();
  record_results(nullptr);
  return 0;
}

// The shard's items (shard_plan.h), planned over every dataset's selection.
std::vector<WorkItem> shard_items(const BenchOptions& options, const std::vector<std::unique_ptr<Pipeline>>& pipelines,
                                  Json& shard) {
  std::vector<std::size_t> pairs;
  for (const fs::path& root : options.datasets) pairs.push_back(selected_pairs(AslDataset(root), root, options).size());
  std::vector<double> costs = options.pipeline_costs;
  if (costs.size() != pipelines.size()) costs.assign(pipelines.size(), 10.0);
  const auto items = plan_shard(pairs, costs, options.shard_block_pairs, options.shard);
  Json names = Json::array(), item_list = Json::array();
  for (const auto& p : pipelines) names.push_back(p->name());
  for (const WorkItem& i : items)
    item_list.push_back({{"dataset", i.dataset}, {"pipeline", i.pipeline}, {"begin", i.begin}, {"end", i.end}});
  shard = {{"index", options.shard.index},
           {"count", options.shard.count},
           {"block_pairs", options.shard_block_pairs},
           {"pipelines", names},
           {"pipeline_costs_ms", costs},
           {"pipeline_costs_source", options.pipeline_costs_source},
           {"estimated_cost", shard_costs(pairs, costs, options.shard_block_pairs, options.shard.count)},
           {"per_frame_requested", options.per_frame},
           {"host", host_name()},
           {"items", item_list}};
  return items;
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
    std::vector<WorkItem> items;
    if (options.shard.sharded()) items = shard_items(options, pipelines, run["shard"]);
    for (std::size_t d = 0; d < options.datasets.size(); ++d) {
      signal = run_dataset(d, options, pipelines, options.shard.sharded() ? &items : nullptr, run);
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
