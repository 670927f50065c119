#pragma once
// The SLAM's configuration: one JSON file (configs/slam/*.json) with a
// pipeline object in exactly the benchmark's format (or the name of a row
// of a benchmark config), the thermal preprocessing, and one section per
// stage. Every section is a declared ParamSchema, so unknown keys, ill-typed
// values and out-of-range numbers are ConfigErrors naming the file and key,
// and slam.json echoes the effective values.
//
//   { "schema": "firebot.slam/1",
//     "pipeline": { "name": "SURF-BRIEF", "extractor": {...}, ... },
//        or "pipeline_config": "configs/thesis.json", "pipeline_name": "ORB-BRIEF",
//     "thermal": { ...configs/thermal.json... },
//     "rectification_alpha": 0.0,
//     "frontend": {...}, "tracking": {...}, "keyframes": {...},
//     "mapping": {...}, "atlas": {...}, "loop_closing": {...}, "imu": {...}, "map_filter": {...},
//     "self_calibration": {...} }

#include <filesystem>
#include <string>

#include "core/params.h"
#include "core/thermal.h"
#include "slam/stereo_self_calibration.h"

namespace firebot::slam {

struct FrontendParams {
  int max_keypoints = 0;      // per left image, strongest spread over the grid
  int grid_columns = 0, grid_rows = 0;
  int right_max_keypoints = 0;
  double stereo_row_tolerance_px = 0;  // times the level's scale
  double min_disparity_px = 0;
  double max_depth_baselines = 0;      // stereo points deeper than this are monocular
  double hamming_max_fraction = 0;     // of the descriptor's bits
  double l2_max_distance = 0;          // between unit-normalised float descriptors
  double stereo_ratio = 0;
  int subpixel_window = 0;             // half size of the SAD window (0 = off)
};

struct TrackingParams {
  double motion_search_radius_px = 0;
  double local_search_radius_px = 0;
  double wide_search_factor = 0;
  double match_ratio = 0;
  int min_inliers = 0;
  int optimisation_rounds = 0;
  int local_keyframes = 0;
  double pnp_reprojection_px = 0;
  int pnp_iterations = 0;
  int relocalisation_keyframes = 0;
};

struct KeyframeParams {
  double tracked_ratio = 0;   // new keyframe when tracked < ratio * reference keyframe's
  int max_frames = 0;         // at the latest every max_frames frames
  int min_frames = 0;
  int close_points_min = 0;   // too few tracked close points -> new keyframe
  int min_stereo_points_new_map = 0;
};

struct MappingParams {
  int covisible_keyframes = 0;   // local BA window
  int ba_iterations = 0;
  double cull_found_ratio = 0;
  int cull_min_observations = 0;
  double redundant_ratio = 0;    // keyframe culling
  int redundant_min_observers = 0;
  bool triangulate_from_neighbours = true;
  bool threaded = true;          // overridden by --deterministic
};

struct AtlasParams {
  double lost_time_s = 0;  // tracking lost longer than this -> new map
  bool interpolate_frozen = true;  // outputs: frozen frames' poses interpolated between the tracked ones
};

struct LoopClosingParams {
  std::string vocabulary;           // file from `firebot vocab train`; empty: no loop closing
  double detection_period_s = 0;    // sequence time between loop queries (thesis sec. 4.5: 1.25 s)
  double min_gap_s = 0;             // candidates at least this much older than the query
  double min_score = 0;             // absolute floor of the BoW score (eq. 45)
  int candidates = 0;               // best database entries verified per query
  int consistency = 0;              // consecutive queries that must agree before verification
  int min_matches = 0;              // BoW-guided matches needed for the PnP RANSAC
  int min_inliers = 0;              // inliers after guided search and optimisation
  int levels_up = 0;                // direct-index level of the guided matching, above the words
  int global_ba_iterations = 0;     // 0: no global bundle adjustment after a correction
  double suppress_after_s = 0;      // no new loop this long after one was closed
  bool merge_maps = true;           // a place of another map merges the two
};

// Thermal-inertial mode (slam/imu_fusion.h): on with "enabled" or
// `firebot slam --imu`; needs the sequence's imu0 (data.csv, sensor.yaml).
struct ImuParams {
  bool enabled = false;
  bool estimate_time_offset = true;  // from the agreement of gyro and visual rotation
  double time_offset_s = 0;          // IMU stamp - camera stamp; the fixed value, or the search's centre
  double time_offset_search_s = 0;   // half width of the offset search
  double time_offset_window_s = 0;   // tracked time the offset is estimated over, then fixed
  double init_window_s = 0;          // tracked motion the moving initialisation solves over
  double stationary_min_s = 0;       // rest this long -> stationary initialisation
  double stationary_max_motion_m = 0;
  double bridge_max_s = 0;           // lost up to this long: propagate with the IMU, keep the map
  double velocity_window_s = 0;      // visual span of the velocity estimate
  double visual_position_noise_m = 0;  // per-frame position noise the health guard expects
  double health_window_s = 0;        // span of one health test of the accelerometer
  double health_sigma = 0;           // residual beyond this many sigmas of the model is a fault
  double health_max_accel_bias = 0;  // m/s^2: a bias beyond this is a fault
  double health_max_gyro_bias = 0;   // rad/s
  double health_noise_ratio = 0;     // an axis this much noisier than its model and the other axes
  double health_flag_after_s = 0;    // a fault must persist this long before the fall-back
  bool inertial_ba = false;          // IMU edges in local bundle adjustment (measured: worse, README)
  double inertial_ba_sigma_scale = 1;  // widens their standard deviations
};

struct MapFilterConfig {
  double min_height_above_floor_m = 0, neighbour_radius_m = 0;
  int min_neighbours = 0;
  double camera_height_m = 0;  // floor this far below the trajectory (0: floor_height_m used)
  bool floor_from_trajectory = true;
  double floor_height_m = 0;   // along world -y (camera-down of the first frame)
};

struct SlamConfig {
  std::string file;        // where it came from (for messages and the echo)
  Json pipeline;           // a pipeline object in the benchmark's format
  std::string pipeline_source;  // "embedded" or "<config>#<name>"
  ThermalParams thermal;
  double rectification_alpha = 0;
  FrontendParams frontend;
  TrackingParams tracking;
  KeyframeParams keyframes;
  MappingParams mapping;
  AtlasParams atlas;
  LoopClosingParams loop_closing;
  ImuParams imu;
  MapFilterConfig map_filter;
  StereoSelfCalibrationParams self_calibration;
  std::uint64_t seed = 1;
  Json effective;          // every section with defaults filled in
};

// The built-in defaults (SURF-BRIEF, thesis sec. 4.4.1) when `json` is {}.
// `file` names the source in errors. Relative pipeline_config paths are
// taken from the config file's folder, then from the source tree.
SlamConfig slam_config_from_json(const Json& json, const std::string& file);
SlamConfig load_slam_config(const std::filesystem::path& file);
// A row of a benchmark config as the SLAM's pipeline; ConfigError when the
// row does not exist or its matcher tracks without descriptors.
Json pipeline_from_bench_config(const std::filesystem::path& bench_config, const std::string& name);
// ConfigError when the pipeline cannot serve the SLAM (no descriptor).
void check_pipeline_for_slam(const Json& pipeline, const std::string& where);

}  // namespace firebot::slam
