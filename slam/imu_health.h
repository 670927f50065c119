#pragma once
// The IMU health guard: is the IMU still telling the truth? (The thesis's
// TSC recordings had a drifting accelerometer axis that nobody noticed until
// the Allan curves were drawn, sec. 5.2.2.)
//
// Two kinds of test, each per axis:
// - motion residuals: the visual positions of three tracked instants
//   i, m, j (health_window_s apart) and the preintegrated velocity and
//   position changes between them must agree; the misfit is a measurement
//   of the accelerometer bias error, with a standard deviation from the
//   visual noise and the preintegration covariance. A scalar Kalman filter
//   per axis tracks the bias with the sensor's random walk as its process
//   noise; an innovation beyond health_sigma standard deviations (a bias
//   that moves faster than the datasheet allows: a drifting axis, a wrong
//   scale once the body accelerates or tilts) or a bias beyond
//   health_max_accel_bias is a fault. The gyroscope likewise, from the
//   rotation between i and j.
// - the raw signal: the white-noise level of each axis from its second
//   differences (a smooth motion cancels), against the noise density. Real
//   robots vibrate, which lifts every axis, so an axis is faulty only when it
//   is health_noise_ratio times above both its density and the other axes;
//   an axis whose readings mostly repeat exactly is stuck (or clipped at
//   saturation).
// A fault must persist for health_flag_after_s; then the IMU is flagged and
// the SLAM falls back to stereo only.

#include <deque>
#include <optional>
#include <string>
#include <vector>

#include "core/params.h"
#include "slam/inertial_initialisation.h"
#include "slam/slam_config.h"

namespace firebot::slam {

struct ImuFault {
  double t_s = 0;            // camera time of the flag
  std::string sensor;        // "accelerometer" or "gyroscope"
  int axis = -1;             // 0, 1, 2 = x, y, z of the IMU
  std::string kind;          // "noise", "stuck", "bias_jump", "bias_limit"
  double value = 0, limit = 0;
  std::string message;
};
Json to_json(const ImuFault& fault);

// The accelerometer bias error seen by three poses i, m, j: positive where
// the bias must grow. Exact kinematics (no velocity needed): with dt1 = m - i
// and dt2 = j - m,
//   e = (p_j - p_m) - dt2/dt1 (p_m - p_i - g dt1^2/2 - R_i dP_im)
//       - dt2 (g dt1 + R_i dV_im) - g dt2^2/2 - R_m dP_mj
// and a bias error db changes e by -dt2 (dt1 + dt2)/2 R db.
struct BiasResidual {
  Eigen::Vector3d accel = Eigen::Vector3d::Zero(), accel_sigma = Eigen::Vector3d::Zero();
  Eigen::Vector3d gyro = Eigen::Vector3d::Zero(), gyro_sigma = Eigen::Vector3d::Zero();
};
BiasResidual bias_residual(const BodyPose& i, const BodyPose& m, const BodyPose& j, const std::vector<ImuSample>& imu,
                           const Eigen::Vector3d& gravity_w, const ImuBias& bias, const ImuNoise& noise,
                           double position_noise_m);

class ImuHealthGuard {
 public:
  ImuHealthGuard(const ImuParams& params, const ImuNoise& noise, double rate_hz, const ImuBias& initial_bias,
                 double initial_accel_sigma);

  // One test at camera time `now_s`: `poses` are the recent tracked body
  // poses (oldest first), `imu` the samples in the camera clock. Returns the
  // fault once it has persisted long enough (then flagged() stays true).
  std::optional<ImuFault> update(double now_s, const std::deque<BodyPose>& poses, const std::vector<ImuSample>& imu,
                                 const Eigen::Vector3d& gravity_w);

  bool flagged() const { return flagged_.has_value(); }
  const std::optional<ImuFault>& fault() const { return flagged_; }
  // The guard's bias estimate (the prediction uses it).
  const ImuBias& bias() const { return bias_; }
  int tests() const { return tests_; }
  Json report() const;

 private:
  std::optional<ImuFault> residual_test(double now_s, const std::deque<BodyPose>& poses, const std::vector<ImuSample>& imu,
                                        const Eigen::Vector3d& gravity_w);
  std::optional<ImuFault> signal_test(double now_s, const std::vector<ImuSample>& imu);

  ImuParams params_;
  ImuNoise noise_;
  double rate_hz_;
  ImuBias bias_;
  Eigen::Vector3d accel_var_, gyro_var_;  // the filters' variances
  double last_residual_s_ = -1e300, last_signal_s_ = -1e300;
  std::optional<double> fault_since_s_;
  std::optional<ImuFault> flagged_, signal_pending_, residual_pending_;
  int tests_ = 0;
  bool ran_ = false;  // a test ran in this update
  Eigen::Vector3d worst_noise_ratio_ = Eigen::Vector3d::Zero();
  double worst_innovation_sigma_ = 0;
};

}  // namespace firebot::slam
