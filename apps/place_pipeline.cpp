#include "apps/place_pipeline.h"

#include <filesystem>
#include <system_error>

#include "core/data_paths.h"
#include "core/error.h"
#include "core/suggest.h"
#include "slam/slam_config.h"

namespace firebot::cli {
namespace {

// The row `name` of a benchmark config, refused here when it has no
// descriptor, so the message speaks of vocabularies rather than the SLAM.
Json benchmark_row(const std::string& config_file, const std::string& name) {
  const Json config = read_json_file(config_file);
  if (!config.is_object() || !config.contains("pipelines") || !config["pipelines"].is_array())
    throw ConfigError(config_file + ": not a pipeline config (no \"pipelines\" array)");
  std::string valid;
  std::vector<std::string> names;
  for (const Json& row : config["pipelines"]) {
    const std::string row_name = row.is_object() ? row.value("name", "") : "";
    valid += (valid.empty() ? "" : ", ") + row_name;
    names.push_back(row_name);
    if (row_name != name) continue;
    const std::string where = config_file + " pipeline \"" + name + "\"";
    places::require_descriptor(Pipeline(row, where), where);
    return row;
  }
  throw ConfigError(config_file + ": no pipeline named \"" + name + "\"" + did_you_mean(name, names) +
                    " (valid: " + valid + ")");
}

}  // namespace

void prepare_output_folder(const std::filesystem::path& folder) {
  if (folder.empty()) return;
  std::error_code ec;
  std::filesystem::create_directories(folder, ec);
  if (ec || !std::filesystem::is_directory(folder))
    throw DataError(folder, "cannot create the output folder" + (ec ? ": " + ec.message() : std::string()));
}

void add_pipeline_options(CLI::App& cmd, PipelineArgs& args) {
  cmd.add_option("--config", args.config,
                 "SLAM config JSON: its pipeline, thermal settings and rectification (default: "
                 "configs/slam/default.json, SURF-BRIEF)");
  cmd.add_option("--pipeline-config", args.pipeline_config, "A benchmark config (e.g. configs/thesis.json) ...");
  cmd.add_option("--pipeline", args.pipeline, "... and the name of its row to use");
}

PlacePipeline resolve_place_pipeline(const PipelineArgs& args) {
  const std::string file =
      args.config.empty() ? find_data_file("configs/slam/default.json").string() : args.config;
  Json json = read_json_file(file);
  if (!json.is_object()) throw ConfigError(file + ": a SLAM config must be a JSON object");
  std::string source = file;
  if (!args.pipeline_config.empty() || !args.pipeline.empty()) {
    if (args.pipeline_config.empty() || args.pipeline.empty())
      throw ConfigError("--pipeline-config and --pipeline go together (a benchmark config and one of its rows)");
    json.erase("pipeline_config");
    json.erase("pipeline_name");
    json["pipeline"] = benchmark_row(args.pipeline_config, args.pipeline);
    source = args.pipeline_config + "#" + args.pipeline;
  }
  if (json.contains("pipeline") && json["pipeline"].is_object()) {
    const std::string where = file + ": \"pipeline\"";
    places::require_descriptor(Pipeline(json["pipeline"], where), where);
  }
  const slam::SlamConfig config = slam::slam_config_from_json(json, file);
  PlacePipeline p;
  p.json = config.pipeline;
  // A SLAM config naming a benchmark row reports that row; an embedded
  // pipeline (or one given on the command line) its source as given.
  const bool named_row =
      source == file && config.pipeline_source != "embedded" && config.pipeline_source != "built-in default";
  p.source = named_row ? config.pipeline_source : source;
  p.pipeline = std::make_unique<Pipeline>(p.json, p.source);
  places::require_descriptor(*p.pipeline, p.source);
  p.thermal = config.thermal;
  p.rectification_alpha = config.rectification_alpha;
  p.max_keypoints = config.frontend.max_keypoints;
  p.grid = cv::Size(config.frontend.grid_columns, config.frontend.grid_rows);
  return p;
}

places::PlaceFeatureOptions place_feature_options(const PlacePipeline& p, bool quiet) {
  places::PlaceFeatureOptions options;
  options.thermal = p.thermal;
  options.rectification_alpha = p.rectification_alpha;
  options.max_keypoints = p.max_keypoints;
  options.grid = p.grid;
  options.progress = quiet ? 0 : -1;
  return options;
}

}  // namespace firebot::cli
