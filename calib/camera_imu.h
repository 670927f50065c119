#pragma once
// The rotation and time offset between the left camera and the IMU (thesis
// sec. 4.1.5, fig. 4.7; results sec. 5.2.3), from a recording in which the
// rig is turned about all three axes:
//
//  1. the camera's rate per frame interval from consecutive orientations
//     (eqs. 30-33, calib/angular_rate.h), the IMU's from its gyro less its
//     bias (the mean over a still start when the recording has one);
//  2. refused when the rotation is too small or about one axis only (the
//     rotation about that axis would be undetermined, calib/procrustes.h);
//  3. the time offset: |omega| of both on a uniform grid, their normalised
//     cross-correlation by FFT and a parabola through its peak
//     (calib/time_offset_fft.h); refused when the correlation is weak or a
//     second alignment fits almost as well;
//  4. the rotation: eqs. 34-35 on the camera rates and the IMU's mean rates
//     over the same intervals shifted by the offset, with the best constant
//     gyro bias, once more without the pairs whose residual is an outlier
//     (tracking glitches);
//  5. the offset refined by the SLAM's own estimator (slam/imu_time_offset.h:
//     integrated gyro against the visual rotation in the IMU frame, which
//     needs the rotation of step 4; all three axes, not only |omega|), and
//     step 4 again at the refined offset. Where that estimator finds no
//     clear minimum within max_refinement_s of the FFT's, the FFT's stays.
//
// The translation is not estimated (the thesis takes it from the CAD model:
// it only shows in the accelerations through the lever arm, too weakly for
// millimetres).
//
// The offset found is the effective one between the image *content* and the
// IMU stamps: a microbolometer's image lags the scene by about its thermal
// time constant, so it is that much below the clocks' offset, and it is the
// number the thermal-inertial SLAM needs (imu.time_offset_s).

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "calib/camera_tracking.h"
#include "calib/time_offset_fft.h"
#include "core/params.h"
#include "datasets/asl_dataset.h"
#include "slam/imu_time_offset.h"

namespace firebot::calib {

struct CamImuOptions {
  double max_offset_s = 0.5;         // offsets searched: +-this
  // Camera rates over this many frame intervals (calib/rate_series.h): 1 is
  // the thesis's consecutive poses; 3 (150 ms at 20 fps) divides the rate
  // noise of the tracking by 3. Measured on calib-rotation at 320 x 256
  // (README): rotation error 0.41 deg with 1, 0.25 deg with 3.
  int rate_window_frames = 3;
  double grid_step_s = 0.005;        // of the |omega| grid
  int min_frames = 40;               // camera rate samples needed
  double min_rotation_rad_s = 0.05;  // RMS rate along the strongest axis
  double min_axis_ratio = 0.1;       // second axis / strongest: below, one axis only (refused)
  double min_second_axis_rad_s = 0.03;  // ... or the second axis's RMS rate below this (a short turn above noise)
  double warn_axis_ratio = 0.15;     // third axis / strongest: below, a warning
  double min_correlation = 0.5;      // of |omega| at the peak
  double min_peak_margin = 0.05;     // peak minus the runner-up alignment's correlation
  double still_rate_rad_s = 0.03;    // gyro within this of its first samples' mean from the start: a still start
  double min_still_s = 0.3;          // IMU time a still-start bias needs
  double outlier_factor = 5.0;       // residual over this times the median: dropped
  double max_refinement_s = 0.01;    // the SLAM estimator's offset is taken within this of the FFT's
};

struct CamImuResult {
  // Input.
  int frames = 0, tracked = 0, rate_samples = 0, rejected_rates = 0;
  double frame_period_s = 0;
  double rate_interval_s = 0;  // the camera rates' interval (rate_window_frames frames)
  int imu_samples = 0;
  // Bias: the still start's mean (when found) and the constant fitted with the rotation.
  double still_start_s = 0;
  std::optional<Eigen::Vector3d> still_bias;
  Eigen::Vector3d fitted_bias = Eigen::Vector3d::Zero();  // the total bias removed from the gyro
  // Excitation: RMS camera rate along its principal axes, descending [rad/s].
  Eigen::Vector3d excitation = Eigen::Vector3d::Zero();
  // Time offset (IMU stamp - camera stamp of one instant; positive: the IMU lags).
  CorrelationPeak peak;             // lag_s: the FFT's offset
  slam::TimeOffsetEstimate check;   // the SLAM's estimator around it
  bool offset_refined = false;      // offset_s is check's (else the FFT's)
  double offset_s = 0;
  // Rotation: p_cam0 = R_cam_imu p_imu.
  Eigen::Matrix3d R_cam_imu = Eigen::Matrix3d::Identity();
  bool reflection_prevented = false;
  int pairs = 0, outliers = 0;
  double residual_rms_rad_s = 0;
  Eigen::Vector3d residual_rms_axis = Eigen::Vector3d::Zero();
  double rate_rms_rad_s = 0;  // RMS |omega_cam| of the pairs, for scale
  // The synchronised pairs, for plots: camera time, camera rate, rotated IMU rate.
  std::vector<double> t_s;
  std::vector<Eigen::Vector3d> omega_cam, omega_imu_rotated;
  std::vector<std::string> warnings;
};

// Steps 1-5 on tracked camera orientations and the IMU samples (sorted,
// IMU stamps). `where` names the recording in errors: DataError(where, ...)
// for no IMU, too few frames, too little rotation or one axis only, a flat
// or ambiguous correlation.
CamImuResult calibrate_camera_imu(const std::vector<CameraOrientation>& camera, const std::vector<ImuSample>& imu,
                                  const CamImuOptions& options, const std::filesystem::path& where);

// Every number of the result (and the correlation curve) as JSON.
Json to_json(const CamImuResult& result);

}  // namespace firebot::calib
