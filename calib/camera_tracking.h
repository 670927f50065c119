#pragma once
// The left camera's orientation at every image of a sequence, for the
// camera-IMU calibration (thesis sec. 4.1.5: there from PnP on the heated
// board).
//
// Here from the stereo SLAM's tracking (slam/slam_system.h), run without
// the IMU and deterministic (the same input gives the same numbers): it
// needs no board, so any textured, warm scene does, and every frame's pose
// comes from hundreds of map points tracked against a local map that local
// bundle adjustment keeps consistent, which a per-frame stereo PnP between
// two frames would not give (its rotation noise is what the rates, a
// difference of two poses divided by 50 ms, amplify). The tracker's pose is
// in the rectified left frame: R1 turns it back into cam0's axes, the
// frame T_BS refers to.

#include <Eigen/Core>
#include <filesystem>
#include <vector>

#include "datasets/asl_dataset.h"
#include "slam/slam_config.h"

namespace firebot::calib {

struct CameraOrientation {
  TimestampNs t_ns = 0;
  Eigen::Matrix3d R_wc = Eigen::Matrix3d::Identity();  // cam0 -> world
  // Consecutive orientations with the same segment come from consecutive
  // images tracked in one map: only their differences are rates.
  int segment = 0;
};

struct CameraTrack {
  std::vector<CameraOrientation> orientations;  // tracked frames only, in time order
  int frames = 0;                               // pairs in the sequence
  int lost = 0, frozen = 0;                     // not tracked (incl. new maps) / FFC freezes
  double seconds = 0;                           // wall time of the tracking
};

// Tracks every pair of `dataset` (which must have a stereo calibration:
// DataError naming cam0's sensor.yaml otherwise). `config` is the SLAM's
// (its IMU is switched off); `progress` is Progress's enabled flag.
CameraTrack track_camera(const AslDataset& dataset, slam::SlamConfig config, int progress);

}  // namespace firebot::calib
