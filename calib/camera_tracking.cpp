#include "calib/camera_tracking.h"

#include <chrono>

#include "core/error.h"
#include "core/progress.h"
#include "features/frame_preparation.h"
#include "slam/slam_system.h"
#include "slam/stereo_camera.h"

namespace firebot::calib {

CameraTrack track_camera(const AslDataset& dataset, slam::SlamConfig config, int progress) {
  const auto& calibration = dataset.calibration();
  if (!calibration)
    throw DataError(dataset.root() / "mav0/cam0/sensor.yaml",
                    "no stereo calibration (cam0 and cam1 sensor.yaml with intrinsics and T_BS are needed: "
                    "calibrate the stereo pair first)");
  config.imu.enabled = false;  // the rotation to the IMU is what is unknown
  const Rectification rect = build_rectification(*calibration, config.rectification_alpha);
  const slam::StereoCamera camera = slam::StereoCamera::from_rectification(rect);
  Eigen::Matrix3d R1;  // cam0 -> rectified left: x_rect = R1 x_cam0
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R1(r, c) = rect.R1(r, c);

  const auto start = std::chrono::steady_clock::now();
  slam::SlamSystem system(config, camera, /*deterministic=*/true);
  FramePreparation preparation(config.thermal, rect);
  std::vector<std::size_t> indices(dataset.pairs().size());
  for (std::size_t i = 0; i < indices.size(); ++i) indices[i] = i;
  PrefetchingReader reader(dataset, indices);
  Progress bar("calib cam-imu: tracking", indices.size(), progress);

  CameraTrack track;
  track.frames = static_cast<int>(indices.size());
  int segment = 0, last_map = -1;
  bool continuing = false;  // the previous frame was tracked in last_map
  while (std::optional<StereoFrame> pair = reader.next()) {
    const slam::FrameResult r = system.process(*pair, preparation);
    bar.advance();
    // Only poses measured by tracking: a new map's first pose is the
    // origin, a frozen (FFC) or lost frame's a prediction.
    const bool measured = r.state == slam::FrameState::Tracking || r.state == slam::FrameState::Relocalised;
    if (r.state == slam::FrameState::Frozen) ++track.frozen;
    if (!measured) {
      if (r.state != slam::FrameState::Frozen) ++track.lost;
      continuing = false;
      continue;
    }
    if (!continuing || r.map_id != last_map || r.state == slam::FrameState::Relocalised) ++segment;
    CameraOrientation o;
    o.t_ns = r.t_ns;
    // T_cw maps world to rectified left: R_w,rect = R_cw^T, R_w,cam0 = R_w,rect R1.
    o.R_wc = r.T_cw.rotation().transpose() * R1;
    o.segment = segment;
    track.orientations.push_back(o);
    last_map = r.map_id;
    continuing = true;
  }
  system.finish();
  bar.finish();
  track.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return track;
}

}  // namespace firebot::calib
