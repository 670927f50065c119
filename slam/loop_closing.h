#pragma once
// Loop closing and map merging on a vocabulary of the pipeline's descriptor
// (places/), after local mapping has processed a keyframe:
//
//   BoW vector + direct index of the keyframe -> inverted-file database
//   -> every detection_period_s of sequence time: query (older than
//   min_gap_s, not covisible, above the score of the query's own
//   neighbours) -> candidates consistent over consecutive queries
//   -> geometric verification: matches within one vocabulary node, PnP
//   RANSAC against the candidate's map points (stereo: metric, no scale),
//   pose optimisation, projection search of the candidate's neighbourhood
//   -> same map: pose graph over the essential graph with the loop edge,
//      points moved with their keyframes, duplicated points fused
//   -> other map of the atlas: that map is moved into the current one's
//      frame and absorbed, points fused, welding BA around the seam
//   -> global bundle adjustment (the solver runs outside the map's lock)
//
// Runs in the mapping thread (or inline with --deterministic). Tracking
// sees corrected keyframes through Map::corrections() and re-anchors.

#include <mutex>
#include <set>
#include <vector>

#include "places/bow_database.h"
#include "slam/map.h"
#include "slam/scale_levels.h"
#include "slam/slam_config.h"

namespace firebot::slam {

struct LoopEvent {
  std::string kind;  // "loop" or "merge"
  Id query_keyframe = 0, match_keyframe = 0;
  int query_map = 0, match_map = 0;
  double t_query_s = 0, t_match_s = 0;
  double score = 0;
  int bow_matches = 0, inliers = 0;
  double correction_m = 0, correction_deg = 0;  // how far the query keyframe moved
  int points_fused = 0;
  int keyframes_moved = 0;
  double pose_graph_cost_before = 0, pose_graph_cost_after = 0;
};

struct LoopClosingStats {
  int keyframes = 0, queries = 0, candidates = 0, consistent = 0, rejected = 0, loops = 0, merges = 0;
  int global_ba_runs = 0;
  double total_ms = 0, global_ba_ms = 0;  // wall clock (not written in deterministic mode)
};

class LoopCloser {
 public:
  LoopCloser(const SlamConfig& config, const StereoCamera& camera, const ScaleLevels& levels, Atlas& atlas,
             const places::Vocabulary& vocabulary);
  // After local mapping of `keyframe` in `map` (the atlas's current map).
  // True when keyframes were moved (a loop was closed or maps merged).
  bool process(Map& map, Id keyframe);
  // Enters every keyframe of the atlas (a loaded map) into the database.
  void index_atlas();
  // Keyframes of `map` that look most like the frame (for relocalisation,
  // from tracking's thread; `map` locked by the caller), best first.
  std::vector<Id> similar_keyframes(const FrameFeatures& frame, const Map& map, std::size_t count) const;
  const std::vector<LoopEvent>& events() const { return events_; }
  const LoopClosingStats& stats() const { return stats_; }

 private:
  struct Candidate {
    Id keyframe;
    Map* map;
    double score;
  };
  struct Verified {
    Pose T_cw;  // the query's pose in the candidate map's frame
    int bow_matches = 0, inliers = 0;
    std::vector<std::pair<int, Id>> matches;  // query keypoint -> candidate map point
  };
  Map* map_of(Id keyframe) const;
  std::vector<Candidate> detect(Map& map, const KeyFrame& query);
  std::vector<Candidate> consistent(const std::vector<Candidate>& candidates);
  bool verify(const KeyFrame& query, const Map& other, const KeyFrame& candidate, Verified& out) const;
  void close_loop(Map& map, KeyFrame& query, const Candidate& c, const Verified& v, LoopEvent& event);
  void merge(Map& map, KeyFrame& query, const Candidate& c, const Verified& v, LoopEvent& event);
  // The keypoint of `f` nearest in descriptor to `p` within `radius_px`
  // (times p's level scale) of its projection with T_cw, skipping `used`
  // ones; -1 when none is close enough in descriptor.
  int projected_match(const FrameFeatures& f, const KeypointGrid& grid, const Pose& T_cw, const MapPoint& p,
                      double radius_px, const std::vector<char>* used) const;
  int fuse(Map& map, const std::vector<Id>& source_keyframes, const std::vector<Id>& target_keyframes);
  void global_bundle_adjustment(Map& map);
  std::vector<Id> neighbourhood(const Map& map, Id keyframe, int count) const;

  const SlamConfig& config_;
  StereoCamera camera_;
  const ScaleLevels& levels_;
  Atlas& atlas_;
  const places::Vocabulary& vocabulary_;
  // Tracking queries the database from its thread while mapping adds to it.
  mutable std::mutex database_mutex_;
  places::BowDatabase database_;
  std::vector<Id> entry_keyframe_;  // database entry -> keyframe id
  double max_distance_ = 0;
  double last_query_s_ = -1e18, last_loop_s_ = -1e18;
  // Candidate groups of the previous query and how many queries in a row
  // agreed with each.
  std::vector<std::pair<std::set<Id>, int>> groups_;
  std::vector<LoopEvent> events_;
  LoopClosingStats stats_;
};

}  // namespace firebot::slam
