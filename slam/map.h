#pragma once
// The SLAM's map: keyframes, map points and the atlas of maps.
//
// Ownership and order: a Map owns its keyframes and points in std::maps keyed
// by increasing ids, so every loop over them runs in the same order on every
// run (never by pointer value). Ids are unique across the atlas. One mutex
// per map: tracking reads under it, local mapping writes under it, and the
// heavy work (bundle adjustment) runs on copies outside it.
//
// Merging maps (loop closing) only needs Atlas::merge to move keyframes and
// points between maps with a transform; each element carries its map id.

#include <Eigen/Core>
#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <opencv2/core.hpp>
#include <vector>

#include "places/vocabulary.h"
#include "slam/frontend.h"
#include "slam/imu_preintegration.h"
#include "slam/stereo_camera.h"

namespace firebot::slam {

using Id = std::uint64_t;  // 0 = none

struct MapPoint {
  Id id = 0;
  Eigen::Vector3d position;  // world
  cv::Mat descriptor;        // representative (medoid of the observations); never written in place
  std::map<Id, int> observations;  // keyframe id -> keypoint index
  Id reference_keyframe = 0;
  int reference_level = 0;
  double reference_depth = 0;  // distance from the reference keyframe's camera [m]
  std::uint8_t intensity = 0;
  int visible = 1;  // frames it projected into
  int found = 1;    // frames it was matched in
  Id first_keyframe = 0;
  bool bad = false;
};

struct KeyFrame {
  Id id = 0;
  FrameFeatures features;
  Pose T_cw = Pose::Identity();
  std::vector<Id> points;  // per keypoint: the map point, or 0
  bool bad = false;
  // Bag of words and direct index (loop closing; empty without a vocabulary).
  places::BowVector bow;
  places::FeatureVector bow_nodes;
  // Thermal-inertial mode, once the IMU is initialised: the body's world
  // velocity and the IMU biases here (visual-inertial bundle adjustment
  // refines them with the pose).
  bool has_inertial = false;
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();
  ImuBias bias;
  Pose T_wc() const { return T_cw.inverse(); }
};

class Map {
 public:
  explicit Map(int id) : id_(id) {}
  int id() const { return id_; }
  std::mutex& mutex() const { return mutex_; }

  std::map<Id, KeyFrame>& keyframes() { return keyframes_; }
  const std::map<Id, KeyFrame>& keyframes() const { return keyframes_; }
  std::map<Id, MapPoint>& points() { return points_; }
  const std::map<Id, MapPoint>& points() const { return points_; }

  KeyFrame* keyframe(Id id);
  const KeyFrame* keyframe(Id id) const;
  MapPoint* point(Id id);
  const MapPoint* point(Id id) const;

  // Observation bookkeeping, keeping both sides consistent.
  void add_observation(Id point, Id keyframe, int keypoint);
  void erase_observation(Id point, Id keyframe);
  // Marks a point bad and removes all its observations.
  void erase_point(Id point);
  // Removes a keyframe; its pose stays known relative to the covisible
  // keyframe it shared most points with (its parent), so that frames whose
  // poses refer to it follow every later correction.
  void erase_keyframe(Id keyframe);
  // The pose of a keyframe, or of an erased one through its parents.
  std::optional<Pose> keyframe_pose(Id keyframe) const;

  // Keyframes sharing points with `keyframe`, most shared first (ties by id).
  std::vector<std::pair<Id, int>> covisible(Id keyframe) const;
  // The descriptor of the point closest to all its observations' descriptors.
  void update_descriptor(Id point);

  int live_points() const;

  // Incremented whenever loop closing or merging moved keyframes under
  // tracking's feet, so tracking re-anchors its motion model.
  int corrections() const { return corrections_; }
  void mark_corrected() { ++corrections_; }

  // Erased keyframes: id -> (parent, T_cw[erased] * T_cw[parent]^-1).
  std::map<Id, std::pair<Id, Pose>>& erased_keyframes() { return erased_; }
  const std::map<Id, std::pair<Id, Pose>>& erased_keyframes() const { return erased_; }

 private:
  int id_;
  int corrections_ = 0;
  std::map<Id, std::pair<Id, Pose>> erased_;
  mutable std::mutex mutex_;
  std::map<Id, KeyFrame> keyframes_;
  std::map<Id, MapPoint> points_;
};

class Atlas {
 public:
  // current(), start_map(), absorb(), map() and map_of() may be called from
  // tracking's and mapping's threads at once (a short lock of the map list);
  // maps() hands out the list itself: only when no other thread runs
  // (outputs, map files, tests).
  Map& current();
  const std::vector<std::unique_ptr<Map>>& maps() const { return maps_; }
  // Keeps every map so far and starts an empty one.
  Map& start_map();
  bool empty() const;
  std::size_t map_count() const;
  Map* map(int id);
  // The map that holds this keyframe, or null.
  Map* map_of(Id keyframe);
  // Moves every keyframe, point and erased keyframe of map `from` into
  // `into` (callers transform them first) and drops `from` from the atlas.
  // Both maps' mutexes must be held by the caller.
  void absorb(Map& into, int from);
  // Unique across maps and threads (tracking and mapping both create points).
  Id next_id() { return ++last_id_; }

  // For map files (slam/map_file.h): the last id handed out, a loaded map
  // appended with its own id, and the loaded atlas's last id, from which
  // next_id() goes on (so no id is handed out twice).
  Id last_id() const { return last_id_; }
  Map& add_map(std::unique_ptr<Map> map);
  void set_last_id(Id id) { last_id_ = id; }

 private:
  mutable std::mutex list_mutex_;  // guards maps_ and retired_ (never held while taking another lock)
  std::vector<std::unique_ptr<Map>> maps_;
  std::vector<std::unique_ptr<Map>> retired_;  // absorbed maps, kept until the atlas goes
  std::atomic<Id> last_id_{0};
};

}  // namespace firebot::slam
