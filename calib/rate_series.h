#pragma once
// The angular rates of the camera and the IMU as the camera-IMU calibration
// compares them (calib/camera_imu.h): the camera's per frame interval
// (eqs. 30-33), their norms and the IMU's on one uniform grid for the time
// offset (calib/time_offset_fft.h), and the IMU's mean rate over a camera
// interval shifted by an offset for the rotation (calib/procrustes.h).
//
// Times are seconds of the camera clock (ns_to_seconds of the stamps); an
// IMU sample stamped t belongs to camera time t - offset.

#include <Eigen/Core>
#include <vector>

#include "calib/camera_tracking.h"
#include "calib/time_offset_fft.h"
#include "slam/gyro_integral.h"

namespace firebot::calib {

// The camera's mean rate over [t0_s, t1_s] in cam0's axes.
struct RateSample {
  double t0_s = 0, t1_s = 0;
  Eigen::Vector3d omega = Eigen::Vector3d::Zero();
  double mid_s() const { return 0.5 * (t0_s + t1_s); }
};

struct CameraRates {
  std::vector<RateSample> samples;
  int rejected = 0;            // intervals whose rotation eqs. 30-33 refuse (over 90 deg)
  double median_dt_s = 0;      // the intervals' length
  double frame_period_s = 0;   // between consecutive samples (one frame)
};

// Rates over `window` frames (A between orientation k - window and k, all of
// one segment, each step at most max_step_s: a longer one is a dropped
// frame), one sample per frame. window 1 is the thesis's consecutive
// poses; a longer window divides the rate noise of the per-frame pose noise
// by its length while the hand's motion (below 1 Hz) is hardly smoothed,
// and the IMU is averaged over the same intervals.
CameraRates camera_rates(const std::vector<CameraOrientation>& orientations, int window = 1,
                         double max_step_s = 0.25);

// A uniform grid of n samples from t0_s, step_s apart.
struct Grid {
  double t0_s = 0, step_s = 0.005;
  int n = 0;
  double t(int i) const { return t0_s + i * step_s; }
};

// |omega| of the camera on the grid: linear between the midpoints of
// consecutive samples no more than max_gap_s apart, missing elsewhere.
UniformSeries camera_rate_norms(const std::vector<RateSample>& samples, const Grid& grid, double max_gap_s);

// |mean IMU rate - bias| over window_s centred on each grid time (the same
// averaging as a camera interval of that length), in IMU stamps; missing
// where the IMU does not cover the window.
UniformSeries imu_rate_norms(const slam::GyroIntegral& gyro, const Eigen::Vector3d& bias, const Grid& grid,
                             double window_s);

// The IMU's mean rate over [t0_s, t1_s] of IMU stamps; false where it does not cover it.
bool imu_mean_rate(const slam::GyroIntegral& gyro, double t0_s, double t1_s, Eigen::Vector3d& rate);

}  // namespace firebot::calib
