#include "slam/slam_config.h"

#include <fstream>
#include <set>

#include "core/data_paths.h"
#include "core/error.h"
#include "core/suggest.h"
#include "features/pipeline.h"

namespace firebot::slam {
namespace fs = std::filesystem;
namespace {

// The thesis's SURF-BRIEF (sec. 4.4.1, configs/thesis.json) with a
// bruteforce matcher: the SLAM calls the matcher's knn, not its match().
Json default_pipeline() {
  return {{"name", "SURF-BRIEF"},
          {"extractor", {{"type", "surf"}, {"params", {{"hessianThreshold", 5.0}, {"nOctaves", 4}, {"nOctaveLayers", 3}}}}},
          {"descriptor", {{"type", "brief"}, {"params", {{"descriptorSize", 64}}}}},
          {"matcher", {{"type", "bruteforce"}, {"params", {{"crossCheck", true}}}}}};
}

const ParamSchema& frontend_schema() {
  static const ParamSchema s = {
      {"max_keypoints", 1500, "keypoint budget of the left image (strongest, spread over the grid)", 50, 20000},
      {"grid_columns", 8, "grid cells across that share the budget (ORB-SLAM's spread; the entropy metric)", 1, 64},
      {"grid_rows", 6, "grid cells down", 1, 64},
      {"right_max_keypoints", 2500, "keypoint budget of the right image (more, so left points find partners)", 50, 40000},
      {"stereo_row_tolerance_px", 2.0, "row difference a stereo match may have, times the level's scale", 0.1, 20},
      {"min_disparity_px", 0.5, "smaller disparities are treated as no stereo match", 0.0, 100},
      {"max_depth_baselines", 80.0, "stereo depth kept up to this multiple of the baseline", 5, 1000},
      {"hamming_max_fraction", 0.3, "largest Hamming distance of a match, as a share of the descriptor's bits", 0.01, 1},
      {"l2_max_distance", 0.6, "largest L2 distance of a match between unit-length float descriptors", 0.01, 2},
      {"stereo_ratio", 0.9, "best stereo candidate must be closer than this times the second", 0.1, 1},
      {"subpixel_window", 5, "half size of the SAD window of the sub-pixel disparity refinement (0 = off)", 0, 15},
  };
  return s;
}

const ParamSchema& tracking_schema() {
  static const ParamSchema s = {
      {"motion_search_radius_px", 15.0, "search radius around the constant-velocity prediction, times level scale", 1, 200},
      {"local_search_radius_px", 4.0, "search radius for the local map after the first pose estimate", 1, 100},
      {"wide_search_factor", 3.0, "the motion search radius is widened by this factor once before PnP", 1, 20},
      {"match_ratio", 0.9, "ratio test of the projection search (best / second best on neighbouring levels)", 0.1, 1},
      {"min_inliers", 30, "fewer inliers after pose optimisation: tracking failed", 6, 1000},
      {"optimisation_rounds", 4, "pose-only optimisation rounds that re-classify outliers", 1, 10},
      {"local_keyframes", 20, "keyframes whose points form the local map", 1, 200},
      {"pnp_reprojection_px", 3.0, "RANSAC inlier threshold of the PnP fallback", 0.5, 50},
      {"pnp_iterations", 200, "RANSAC iterations of the PnP fallback", 10, 10000},
      {"relocalisation_keyframes", 8, "latest keyframes of the map that PnP relocalisation tries", 1, 1000},
  };
  return s;
}

const ParamSchema& keyframe_schema() {
  static const ParamSchema s = {
      {"tracked_ratio", 0.75, "new keyframe when the frame tracks fewer than this share of the reference's points", 0.05, 1},
      {"max_frames", 20, "a new keyframe at least every this many frames", 1, 10000},
      {"min_frames", 2, "no new keyframe sooner than this many frames after the last", 0, 1000},
      {"close_points_min", 100, "fewer tracked close (stereo) points than this -> new keyframe", 0, 10000},
      {"min_stereo_points_new_map", 50, "stereo points a frame needs to start a map (SIFT and ORB-FREAK/-BRISK find 60-90 on the first garage frames)", 10, 10000},
  };
  return s;
}

const ParamSchema& mapping_schema() {
  static const ParamSchema s = {
      {"covisible_keyframes", 10, "keyframes optimised by local bundle adjustment", 1, 100},
      {"ba_iterations", 10, "Levenberg-Marquardt iterations of local bundle adjustment", 1, 200},
      {"cull_found_ratio", 0.25, "new points found in fewer than this share of the frames that should see them are culled", 0, 1},
      {"cull_min_observations", 2, "new points with fewer keyframe observations after 3 keyframes are culled", 1, 10},
      {"redundant_ratio", 0.9, "a keyframe whose points are this share redundant is culled", 0.5, 1},
      {"redundant_min_observers", 3, "a point is redundant when this many other keyframes see it", 1, 20},
      {"triangulate_from_neighbours", true, "match unmapped keypoints with neighbouring keyframes and triangulate"},
      {"threaded", true, "local mapping in its own thread (--deterministic turns it off)"},
  };
  return s;
}

const ParamSchema& atlas_schema() {
  static const ParamSchema s = {
      {"lost_time_s", 1.0, "tracking lost longer than this keeps the map and starts a new one", 0, 3600},
      {"interpolate_frozen", true,
       "in the written trajectory, frozen (FFC) frames get poses interpolated between the tracked frames around "
       "the freeze instead of the motion model's (slam.json still marks them frozen)"},
  };
  return s;
}

const ParamSchema& loop_closing_schema() {
  static const ParamSchema s = {
      {"vocabulary", "", "vocabulary file (`firebot vocab train`); empty: no loop closing or map merging"},
      {"detection_period_s", 1.25, "sequence time between loop queries (thesis sec. 4.5; ORB-SLAM3 uses 5 s)", 0, 3600},
      {"min_gap_s", 10.0, "loop candidates must be at least this much older than the query", 0, 36000},
      {"min_score", 0.03, "BoW score (eq. 45) a candidate needs at least, beside beating the query's neighbours", 0, 1},
      {"candidates", 3, "best database entries verified per query", 1, 50},
      {"consistency", 2, "consecutive queries whose candidates must agree (share covisible keyframes)", 1, 10},
      {"min_matches", 20, "BoW-guided descriptor matches needed before the PnP RANSAC", 6, 10000},
      {"min_inliers", 40, "inliers a loop needs after the guided projection search and pose optimisation", 10, 10000},
      {"levels_up", 2, "guided matching within the vocabulary node this many levels above the words (sec. 4.5: level 4 of 6)", 0, 10},
      {"global_ba_iterations", 10, "iterations of the global bundle adjustment after a loop or merge (0 = none)", 0, 200},
      {"suppress_after_s", 3.0, "no new loop detection this long after a loop was closed", 0, 3600},
      {"merge_maps", true, "a recognised place of another map of the atlas merges the two maps"},
  };
  return s;
}

const ParamSchema& imu_schema() {
  static const ParamSchema s = {
      {"enabled", false, "thermal-inertial mode (also `firebot slam --imu`): needs mav0/imu0/data.csv and sensor.yaml"},
      {"estimate_time_offset", true, "estimate the camera-IMU time offset from gyro vs visual rotation (else time_offset_s)"},
      {"time_offset_s", 0.0, "IMU stamp minus camera stamp of one instant [s]: the fixed offset, or the centre of the search", -1, 1},
      {"time_offset_search_s", 0.15, "the offset is searched within time_offset_s +- this [s]", 0.001, 1},
      {"time_offset_window_s", 10.0, "tracked time the offset is estimated over at least; kept once clear, else retried every 5 s up to 12 times this [s]", 1, 600},
      {"init_window_s", 1.5, "tracked motion the moving-start initialisation solves gravity, velocities and gyro bias over [s]", 0.3, 30},
      {"stationary_min_s", 1.0, "at rest this long (IMU and images): gravity and gyro bias from the rest [s]", 0.2, 60},
      {"stationary_max_motion_m", 0.005, "visual displacement below which the robot counts as at rest [m]", 0, 1},
      {"bridge_max_s", 3.0, "tracking lost up to this long: the IMU propagates the pose and the map is kept [s]", 0, 60},
      {"velocity_window_s", 0.5, "visual span of the velocity estimate (positions + preintegration) [s]", 0.1, 5},
      {"visual_position_noise_m", 0.015,
       "position noise of a tracked pose that the health guard allows [m]: more than the frame-to-frame jitter (mm), as "
       "tracked poses step when bundle adjustment moves the local map (5 mm flagged healthy garage drives at 8-9 sigma)",
       0.0001, 1},
      {"health_window_s", 1.0, "half span of one accelerometer health test (three visual positions) [s]", 0.2, 10},
      {"health_sigma", 6.0, "an accelerometer residual beyond this many standard deviations of the model is a fault", 1, 100},
      {"health_max_accel_bias", 0.5, "an accelerometer bias beyond this is a fault [m/s^2]", 0.01, 10},
      {"health_max_gyro_bias", 0.05, "a gyroscope bias beyond this is a fault [rad/s]", 0.001, 10},
      {"health_noise_ratio", 10.0, "an axis this many times noisier than its noise density and than the other axes is a fault", 2, 1000},
      {"health_flag_after_s", 2.0, "a fault must persist this long (over consecutive tests) before the IMU is dropped [s]", 0, 60},
      {"inertial_ba", false,
       "visual-inertial local bundle adjustment: preintegrated IMU edges between the window's keyframes. Off by "
       "default: measured on the simulated garages it makes the trajectory worse (README, thermal-inertial mode); "
       "off, the IMU predicts, bridges and is guarded"},
      {"inertial_ba_sigma_scale", 1.0, "the IMU edges' standard deviations times this (what the noise densities leave out: gravity and bias errors, image lag)", 1, 10000},
  };
  return s;
}

const ParamSchema& map_filter_schema() {
  static const ParamSchema s = {
      {"min_height_above_floor_m", 0.05, "points lower than this above the floor are removed (thesis sec. 5.5.2)", 0, 10},
      {"neighbour_radius_m", 0.25, "radius of the neighbour count (thesis: 25 cm)", 0.001, 10},
      {"min_neighbours", 8, "points with fewer neighbours are removed (thesis: 8)", 0, 1000},
      {"floor_from_trajectory", true, "floor = plane of the trajectory, camera_height_m below it"},
      {"camera_height_m", 0.5, "height of the left camera over the floor (ground robot)", 0, 100},
      {"floor_height_m", 0.5, "without floor_from_trajectory: floor at this distance along the first frame's +y (down)", -100, 100},
  };
  return s;
}

const ParamSchema& self_calibration_schema() {
  static const ParamSchema s = {
      {"stereo", true, "fit the right camera's lens and rotation to the stereo matches' rows before the run, and use "
                       "the correction when it explains them (slam/stereo_self_calibration.h)"},
      {"frames", 20, "pairs whose stereo matches are fitted", 3, 1000},
      {"span_frames", 200, "spread over the run's first this many pairs", 1, 100000},
      {"min_matches", 500, "fewer stereo matches: nothing is fitted", 10, 10000000},
      {"min_offset_px", 0.2, "median |row difference| below this: the calibration fits, nothing is fitted", 0, 10},
      {"max_after_ratio", 0.7, "the correction is used only if it leaves at most this share of the median |row difference|", 0.01, 1},
  };
  return s;
}

const std::set<std::string>& top_level_keys() {
  static const std::set<std::string> keys = {"schema", "pipeline", "pipeline_config", "pipeline_name", "thermal",
                                             "rectification_alpha", "seed", "frontend", "tracking", "keyframes",
                                             "mapping", "atlas", "loop_closing", "imu", "map_filter", "self_calibration",
                                             "comment"};
  return keys;
}

void check_top_level(const Json& json, const std::string& file) {
  if (!json.is_object()) throw ConfigError(file + ": a SLAM config must be a JSON object");
  std::string valid;
  for (const auto& k : top_level_keys()) valid += (valid.empty() ? "" : ", ") + k;
  for (const auto& [key, value] : json.items())
    if (!top_level_keys().count(key)) throw ConfigError(file + ": unknown key \"" + key + "\" (valid: " + valid + ")");
  if (json.contains("schema") && json["schema"] != "firebot.slam/1")
    throw ConfigError(file + ": key \"schema\" must be \"firebot.slam/1\"");
  if (json.contains("pipeline") && (json.contains("pipeline_config") || json.contains("pipeline_name")))
    throw ConfigError(file + ": give either \"pipeline\" or \"pipeline_config\" + \"pipeline_name\", not both");
  if (json.contains("pipeline_config") != json.contains("pipeline_name"))
    throw ConfigError(file + ": \"pipeline_config\" and \"pipeline_name\" go together");
}

fs::path resolve_relative(const std::string& path, const std::string& config_file) {
  const fs::path p(path);
  if (p.is_absolute()) return p;
  const fs::path beside = fs::path(config_file).parent_path() / p;
  if (fs::exists(beside)) return beside;
  // A path relative to the shipped data (configs/..., a vocabulary shipped
  // beside them): wherever the data roots put it (core/data_paths.h).
  for (const auto& root : data_roots())
    if (fs::exists(root / p)) return root / p;
  return p;
}

Json section(const Json& json, const char* key, const ParamSchema& schema, const std::string& file) {
  return resolve_params(schema, json.contains(key) ? json[key] : Json::object(), file + ": \"" + key + "\"");
}

}  // namespace

void check_pipeline_for_slam(const Json& pipeline, const std::string& where) {
  const Pipeline built(pipeline, where);  // unknown plugins and parameters fail here
  if (built.tracks() || !built.descriptor())
    throw ConfigError(where + ": pipeline \"" + built.name() + "\" has no descriptor (matcher '" +
                      built.matcher_type() +
                      "' tracks patches by NCC). The SLAM needs descriptors: map points are re-found by "
                      "descriptor distance after projection, across keyframes and for relocalisation, which "
                      "a frame-to-frame template tracker cannot do (thesis sec. 4.5 left the gradient method "
                      "out of ORB-SLAM3 for the same reason)");
}

Json pipeline_from_bench_config(const fs::path& bench_config, const std::string& name) {
  const Json config = read_json_file(bench_config.string());
  if (!config.is_object() || !config.contains("pipelines") || !config["pipelines"].is_array())
    throw ConfigError(bench_config.string() + ": not a pipeline config (no \"pipelines\" array)");
  std::string valid;
  std::vector<std::string> names;
  for (const Json& p : config["pipelines"]) {
    // Not p.value("name", ""): a pipeline that is not an object, or a name
    // that is not a string, made it throw a json type_error (an internal
    // error at the CLI; the pattern tests/fuzz found in bench/baseline.cpp).
    const std::string n = p.is_object() && p.contains("name") && p["name"].is_string() ? p["name"].get<std::string>() : "";
    valid += (valid.empty() ? "" : ", ") + n;
    names.push_back(n);
    if (n == name) {
      check_pipeline_for_slam(p, bench_config.string() + " pipeline \"" + name + "\"");
      return p;
    }
  }
  throw ConfigError(bench_config.string() + ": no pipeline named \"" + name + "\"" + did_you_mean(name, names) +
                    " (valid: " + valid + ")");
}

SlamConfig slam_config_from_json(const Json& json_in, const std::string& file) {
  const Json json = json_in.is_null() ? Json::object() : json_in;
  check_top_level(json, file);
  SlamConfig c;
  c.file = file;
  if (json.contains("pipeline_config")) {
    if (!json["pipeline_config"].is_string() || !json["pipeline_name"].is_string())
      throw ConfigError(file + ": \"pipeline_config\" and \"pipeline_name\" must be strings");
    const fs::path bench = resolve_relative(json["pipeline_config"].get<std::string>(), file);
    c.pipeline = pipeline_from_bench_config(bench, json["pipeline_name"].get<std::string>());
    c.pipeline_source = bench.string() + "#" + json["pipeline_name"].get<std::string>();
  } else {
    c.pipeline = json.contains("pipeline") ? json["pipeline"] : default_pipeline();
    c.pipeline_source = json.contains("pipeline") ? "embedded" : "built-in default";
    check_pipeline_for_slam(c.pipeline, file + ": \"pipeline\"");
  }
  try {
    c.thermal = thermal_params_from_json(json.contains("thermal") ? json["thermal"] : Json::object());
  } catch (const ConfigError& e) {
    throw ConfigError(file + ": \"thermal\": " + e.what());
  }
  const Json alpha = json.value("rectification_alpha", Json(0.0));
  if (!alpha.is_number() || alpha.get<double>() < 0 || alpha.get<double>() > 1)
    throw ConfigError(file + ": \"rectification_alpha\" must be a number in [0, 1]");
  c.rectification_alpha = alpha.get<double>();
  const Json seed = json.value("seed", Json(1));
  if (!seed.is_number_integer() || seed.get<long long>() < 0) throw ConfigError(file + ": \"seed\" must be a non-negative integer");
  c.seed = seed.get<std::uint64_t>();

  const Json fe = section(json, "frontend", frontend_schema(), file);
  c.frontend = {fe["max_keypoints"], fe["grid_columns"], fe["grid_rows"], fe["right_max_keypoints"],
                fe["stereo_row_tolerance_px"], fe["min_disparity_px"], fe["max_depth_baselines"],
                fe["hamming_max_fraction"], fe["l2_max_distance"], fe["stereo_ratio"], fe["subpixel_window"]};
  const Json tr = section(json, "tracking", tracking_schema(), file);
  c.tracking = {tr["motion_search_radius_px"], tr["local_search_radius_px"], tr["wide_search_factor"],
                tr["match_ratio"], tr["min_inliers"], tr["optimisation_rounds"], tr["local_keyframes"],
                tr["pnp_reprojection_px"], tr["pnp_iterations"], tr["relocalisation_keyframes"]};
  const Json kf = section(json, "keyframes", keyframe_schema(), file);
  c.keyframes = {kf["tracked_ratio"], kf["max_frames"], kf["min_frames"], kf["close_points_min"],
                 kf["min_stereo_points_new_map"]};
  const Json mp = section(json, "mapping", mapping_schema(), file);
  c.mapping = {mp["covisible_keyframes"], mp["ba_iterations"], mp["cull_found_ratio"], mp["cull_min_observations"],
               mp["redundant_ratio"], mp["redundant_min_observers"], mp["triangulate_from_neighbours"],
               mp["threaded"]};
  const Json at = section(json, "atlas", atlas_schema(), file);
  c.atlas = {at["lost_time_s"], at["interpolate_frozen"]};
  Json lc = section(json, "loop_closing", loop_closing_schema(), file);
  c.loop_closing = {lc["vocabulary"], lc["detection_period_s"], lc["min_gap_s"], lc["min_score"],
                    lc["candidates"], lc["consistency"], lc["min_matches"], lc["min_inliers"], lc["levels_up"],
                    lc["global_ba_iterations"], lc["suppress_after_s"], lc["merge_maps"]};
  if (!c.loop_closing.vocabulary.empty()) {
    c.loop_closing.vocabulary = resolve_relative(c.loop_closing.vocabulary, file).string();
    lc["vocabulary"] = c.loop_closing.vocabulary;
  }
  const Json im = section(json, "imu", imu_schema(), file);
  c.imu = {im["enabled"], im["estimate_time_offset"], im["time_offset_s"], im["time_offset_search_s"],
           im["time_offset_window_s"], im["init_window_s"], im["stationary_min_s"], im["stationary_max_motion_m"],
           im["bridge_max_s"], im["velocity_window_s"], im["visual_position_noise_m"], im["health_window_s"],
           im["health_sigma"], im["health_max_accel_bias"], im["health_max_gyro_bias"], im["health_noise_ratio"],
           im["health_flag_after_s"], im["inertial_ba"], im["inertial_ba_sigma_scale"]};
  const Json mf = section(json, "map_filter", map_filter_schema(), file);
  c.map_filter = {mf["min_height_above_floor_m"], mf["neighbour_radius_m"], mf["min_neighbours"],
                  mf["camera_height_m"], mf["floor_from_trajectory"], mf["floor_height_m"]};
  const Json sc = section(json, "self_calibration", self_calibration_schema(), file);
  c.self_calibration = {sc["stereo"], sc["frames"], sc["span_frames"], sc["min_matches"], sc["min_offset_px"],
                        sc["max_after_ratio"]};

  c.effective = {{"schema", "firebot.slam/1"}, {"file", file},          {"pipeline", c.pipeline},
                 {"pipeline_source", c.pipeline_source},                {"thermal", to_json(c.thermal)},
                 {"rectification_alpha", c.rectification_alpha},        {"seed", c.seed},
                 {"frontend", fe}, {"tracking", tr}, {"keyframes", kf}, {"mapping", mp}, {"atlas", at},
                 {"loop_closing", lc}, {"imu", im}, {"map_filter", mf}, {"self_calibration", sc}};
  return c;
}

SlamConfig load_slam_config(const fs::path& file) {
  return slam_config_from_json(read_json_file(file.string()), file.string());
}

}  // namespace firebot::slam
