#pragma once
// What `firebot slam` writes into --out, and how:
//
//   trajectory.tum       every frame with a pose (tracked, relocalised, new
//                        map, frozen = interpolated between the tracked poses
//                        around the freeze), left camera, seconds
//   trajectory_body.tum  the same through cam0's T_BS, in the first body frame
//   keyframes.tum        the keyframes of every map, left camera
//   map.ply              binary little-endian: x y z, intensity, observations, map id
//   map_filtered.ply     the thesis's post-filter (sec. 5.5.2)
//   slam.json            config echo, per-frame states, keyframes, maps, totals
//   timing.json          --deterministic only: the wall-clock values, so that
//                        slam.json is the same bytes on every run
//
// The world frame of all of them is the first left camera's (the physical
// camera, not the rectified one), x right, y down, z forward. Poses are kept
// relative to their reference keyframe until written, so that bundle
// adjustment after a frame also corrects it.

#include <string>
#include <vector>

#include "core/calibration.h"
#include "core/params.h"
#include "slam/slam_system.h"

namespace firebot {
class AslDataset;
}

namespace firebot::slam {

class OutputWriter {
 public:
  OutputWriter(const SlamRunOptions& options, const AslDataset& dataset, const Rectification& rectification,
               const StereoCamera& camera);
  void frame(const FrameResult& result, double ms);
  void dropped(std::size_t index, TimestampNs t_ns);
  // The self-calibration before the run (slam/stereo_self_calibration.h).
  void self_calibration(Json result, double elapsed_ms) {
    self_calibration_ = std::move(result);
    self_calibration_ms_ = elapsed_ms;
  }
  // Writes every output; returns the slam.json content.
  Json write(SlamSystem& system, bool completed, int signal, const std::string& error);

 private:
  struct Record {
    FrameResult result;
    double ms = 0;
    bool dropped = false;
  };
  Pose to_output_frame(const Pose& T_w_rect) const;
  // Frozen frames between two tracked ones get the poses interpolated in
  // time between them (slerp + linear): the camera moved during the freeze,
  // and the frames after it say where to.
  void interpolate_frozen(const std::vector<std::size_t>& posed, std::vector<Pose>& poses) const;

  const SlamRunOptions& options_;
  std::string dataset_path_;
  std::size_t dataset_pairs_ = 0;
  Eigen::Matrix3d R1_ = Eigen::Matrix3d::Identity();  // physical left camera -> rectified
  Pose T_BS_ = Pose::Identity();
  StereoCamera camera_;
  std::vector<Record> records_;
  Json self_calibration_;
  double self_calibration_ms_ = 0;
};

}  // namespace firebot::slam
