#pragma once
// Thermal-inertial mode: what the IMU adds to stereo tracking.
//
//   tracked frames -> time offset (gyro vs visual rotation, first seconds)
//                  -> initialisation (at rest or moving, linear, no flips)
//                  -> per frame: body state (pose from tracking, velocity
//                     from the visual positions + preintegration), the
//                     health guard and its bias estimates
//   next frame     <- predicted pose (preintegrated from the last state):
//                     tracking's search prior, the pose of frozen frames and
//                     of frames without an image (blackout bridging)
//
// The coupling is loose on purpose: the visual pose is never pulled by the
// IMU, so a broken IMU that the guard has not caught yet can cost a search
// prior, never the trajectory; once the guard flags it the IMU is dropped and
// tracking is stereo only (with the time of the fall-back in slam.json).
// Visual-inertial bundle adjustment (slam/imu_factors.h) is the next step.
//
// Frames: the SLAM's camera is the rectified left camera; T_cb maps the IMU
// (body) frame into it. Times: the IMU's stamps minus the offset are the
// camera clock.

#include <atomic>
#include <deque>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "core/calibration.h"
#include "slam/imu_health.h"
#include "slam/imu_stream.h"
#include "slam/imu_time_offset.h"
#include "slam/inertial_initialisation.h"
#include "slam/slam_config.h"
#include "slam/stereo_camera.h"
#include "slam/window_bundle_adjustment.h"

namespace firebot::slam {

class ImuFusion {
 public:
  // `samples` in IMU stamps as read from `source` (repaired here: sorted,
  // duplicates and non-finite samples dropped, each with a warning).
  ImuFusion(const ImuParams& params, const ImuModel& model, std::vector<ImuSample> samples, const std::string& source,
            const Pose& T_cb);

  // After every frame: the tracked pose, or none (lost, frozen, blank). The
  // epoch changes when the poses of the map moved under tracking (loop
  // closing, a new map): the visual history restarts then.
  void on_frame(TimestampNs t_ns, const std::optional<Pose>& T_cw, long epoch);

  // The camera pose at t predicted from the last tracked state; none before
  // the initialisation, after the fall-back, when the IMU does not cover t,
  // or longer than bridge_max_s after the last tracked frame.
  std::optional<Pose> predict(TimestampNs t_ns) const;
  bool usable() const { return usable_.load(std::memory_order_acquire); }
  bool initialised() const { return init_.has_value() && init_->ok; }
  double bridge_s() const { return params_.bridge_max_s; }

  // Problems found while reading the file (datasets/asl_dataset.h), kept
  // with the stream's own warnings in slam.json.
  void add_read_warnings(const std::vector<std::string>& warnings);
  // Lines for the console since the last call (initialisation, fault, ...).
  std::vector<std::string> take_messages();
  // slam.json's "imu" section.
  Json report() const;
  // The camera's rotation against the gyro's over the run (see
  // compare_rotation): a warning when the camera turns measurably more or
  // less than the gyro, which a camera model that does not fit the lens
  // causes (a focal length or, as the rows cannot show it, the left lens's
  // own distortion), or a gyro scale error; none when they agree or the run
  // turned too little.
  std::optional<std::string> rotation_warning() const;
  double rotation_ratio() const { return rotation_gyro_sq_ > 0 ? rotation_dot_ / rotation_gyro_sq_ : 1.0; }

  double time_offset_s() const { return offset_s_; }
  const Eigen::Vector3d& gravity_w() const { return gravity_w_; }
  ImuBias bias() const { return guard_ ? guard_->bias() : ImuBias{}; }
  const NavState& state() const { return nav_; }

  // For local mapping's thread: the IMU edges of visual-inertial bundle
  // adjustment, while the IMU is usable and imu.inertial_ba is on.
  std::optional<InertialContext> mapping_context() const;

 private:
  BodyPose body_pose(TimestampNs t_ns, const Pose& T_cw) const;
  void update_time_offset(double t_s);
  void try_initialise(double t_s);
  void update_state(const BodyPose& pose);
  void compare_rotation(const BodyPose& pose);
  // The state propagated by the IMU from t0 to t1 (throws where the IMU does not cover it).
  NavState predict_state(const NavState& from, TimestampNs t0, TimestampNs t1) const;
  void say(const std::string& line) { messages_.push_back(line); }
  std::vector<std::string> all_warnings() const;

  ImuParams params_;
  ImuNoise noise_;
  double rate_hz_ = 0;
  ImuStream raw_;     // IMU stamps
  ImuStream camera_;  // camera clock (raw - offset); replaced under stream_mutex_
  mutable std::mutex stream_mutex_;  // camera_ for local mapping's thread
  std::atomic<bool> usable_{false};  // initialised and not flagged (gravity_w_ is set before)
  Pose T_cb_, T_bc_;

  double offset_s_ = 0;
  bool offset_fixed_ = false;
  std::optional<TimeOffsetEstimate> offset_estimate_;
  double offset_first_s_ = -1, offset_last_try_s_ = -1e300;
  std::vector<VisualRotation> offset_frames_;

  std::deque<BodyPose> history_;  // tracked body poses of the current epoch
  long epoch_ = -1;
  std::optional<BodyPose> start_pose_;
  std::optional<double> motion_start_s_;  // first moved 5 cm from the start
  std::optional<InertialInitialisation> init_;
  double init_t_s_ = 0, init_last_try_s_ = -1e300;
  std::string init_last_reason_;
  int init_attempts_ = 0;
  Eigen::Vector3d gravity_w_ = Eigen::Vector3d::Zero();
  std::optional<ImuHealthGuard> guard_;
  std::optional<double> fallback_s_;

  bool have_state_ = false;
  TimestampNs state_t_ns_ = 0;
  NavState nav_;
  double first_frame_s_ = -1;
  Json states_ = Json::array();  // sampled body states for slam.json
  double last_state_record_s_ = -1e300;
  std::vector<std::string> messages_;
  std::vector<std::string> read_warnings_;

  // Visual vs gyro rotation between consecutive tracked frames: the least-
  // squares ratio sum(v . g) / sum(g . g) of the two rotation vectors, and
  // how much the gyro turned in all.
  std::optional<BodyPose> rotation_last_;
  long rotation_epoch_ = -1;
  double rotation_dot_ = 0, rotation_gyro_sq_ = 0, rotation_gyro_rad_ = 0;
  int rotation_intervals_ = 0;
};

// camera <- IMU for the rectified left camera: the EuRoC T_BS of cam0 and
// imu0 (each the sensor in the body frame) and the rectification's rotation.
Pose camera_from_imu(const StereoCalibration& calibration, const ImuModel& imu, const Eigen::Matrix3d& R_rect_left);

}  // namespace firebot::slam
