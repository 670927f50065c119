#pragma once
// `firebot simulate`: a thermal stereo-inertial sequence of the mock-up
// garage with exact ground truth, written in the ASL layout.
//
//   <out>/mav0/cam0|cam1/data/<t_ns>.png   16-bit (14-bit data << 2)
//   <out>/mav0/cam0|cam1/sensor.yaml       the calibration a rig would have: the rendered
//                                          one plus calibration_error_* (garage presets;
//                                          the rendered one in <out>/truth/);
//                                          T_BS = the camera in the IMU (body) frame
//   <out>/mav0/imu0/data.csv, sensor.yaml  100 Hz, noise of table 2; T_BS = identity
//   <out>/mav0/state_groundtruth_estimate0/data.csv
//                                          the body (IMU) state at the IMU rate, EuRoC's
//                                          17 columns: pose, world velocity, true biases
//   <out>/groundtruth.tum                  pose of the left camera at the image stamps
//   <out>/mav0/depth0/data/<t_ns>.png      optional: left depth [mm], uint16
//   <out>/scene.json                       objects, heat level, FFC events, loop closures
//   <out>/truth.json                       drive calib_rotation only: the camera-IMU
//                                          rotation, translation and time offset
//
// Everything is a pure function of the options and the seed: per-pixel noise
// is a hash of (seed, frame, camera, pixel), so any number of threads gives
// byte-identical files.

#include <filesystem>
#include <functional>
#include <utility>
#include <vector>

#include "core/calibration.h"
#include "core/frame.h"
#include "datasets/asl_dataset.h"
#include "datasets/sim/sim_options.h"
#include "datasets/sim/sim_parallel.h"
#include "datasets/sim/sim_scene.h"
#include "datasets/sim/sim_trajectory.h"

namespace firebot::sim {

struct FfcEvent {
  int camera = 0;
  double t_start_s = 0;   // from the start of the drive
  double duration_s = 0;  // the stream repeats the last image this long
  double offset_jump_counts = 0;
  int first_frame = -1;  // first frozen pair index (-1: between frames / after the end)
  int frame_count = 0;   // number of frozen pairs
};

// Kinematic truth of the IMU at a true instant.
// The biases an IMU sample carries (zero for a noiseless one).
struct ImuBias {
  cv::Vec3d gyro, accel;
};

struct ImuTruth {
  cv::Matx33d R_wi;  // IMU -> world
  cv::Vec3d position, velocity;
  cv::Vec3d gyro, accel;  // what a perfect IMU measures (IMU frame, with gravity)
};

// The stereo pair the simulator renders with (eqs. 47-50 scaled to the
// options' cameras); the calibration-board recordings use it too.
StereoCalibration simulated_calibration(const SimOptions& options);
// What the sensor.yaml files say: the rendered calibration with the options'
// calibration_error_* added to the distortion (equal to it by default).
StereoCalibration written_calibration(const StereoCalibration& rendered, const SimOptions& options);

class Simulator {
 public:
  explicit Simulator(SimOptions options);

  const SimOptions& options() const { return options_; }
  const Scene& scene() const { return scene_; }
  const Trajectory& trajectory() const { return trajectory_; }
  const StereoCalibration& calibration() const { return calibration_; }
  ImuModel imu_model() const;
  int frame_count() const { return frames_; }

  double frame_time_s(int frame) const;  // seconds since the drive's start
  // When `camera` took its image of pair `frame`: frame_time_s for the left
  // camera, later or earlier for the right one with stereo_pairing_period_ms.
  double capture_time_s(int camera, int frame) const;
  TimestampNs frame_stamp_ns(int frame) const;
  static constexpr TimestampNs kStartNs = 1'000'000'000;

  // Pose of camera `camera` (0 left, 1 right) at time t: camera -> world.
  void camera_pose(int camera, double t_s, cv::Matx33d& R_wc, cv::Vec3d& centre) const;
  // The undistorted normalised ray (x, y, 1) of pixel (u, v) of the rendered,
  // distorted image; ConfigError if the distortion cannot be inverted there.
  cv::Vec2d undistort(int camera, double u, double v) const;
  // The surface seen through pixel (u, v) at a frame; depth = camera z [m].
  Hit hit(int camera, int frame, double u, double v) const;

  // How render() computes the scene: packets of 8 pixels (AVX2, where the
  // CPU has it) or 4 (SSE2) in float where their rays end on one room face
  // (the default; the two give the same bits), only packets of 4, or every
  // pixel on its own in double (the reference). The images agree to rounding.
  enum class Shading { Packets, Packets4, PerPixel };
  // Raw 16-bit image with all sensor effects except the FFC freeze.
  cv::Mat render(int camera, int frame, Shading shading = Shading::Packets) const;
  // Both cameras' raw images of a pair as a dataset would load them
  // (16-bit source, stamp and index set; not yet prepared).
  StereoFrame render_pair(int frame) const;
  // Depth [m] (CV_32F) of every pixel; 0 where nothing is hit.
  cv::Mat render_depth(int camera, int frame) const;
  bool frozen(int camera, int frame) const;
  const std::vector<FfcEvent>& ffc_events() const { return ffc_; }

  // Dead or stuck pixels (options().dead_pixels per camera): row-major
  // index and the constant 16-bit value they always read.
  struct DeadPixel {
    std::size_t index = 0;
    std::uint16_t value = 0;
  };
  const std::vector<DeadPixel>& dead_pixels(int camera) const { return dead_[camera]; }

  ImuTruth imu_truth(double t_true_s) const;
  // IMU samples from the first to the last frame; each stamp t measures the
  // motion at t - imu_time_offset_s. With `biases`, biases[k] is the bias
  // added to samples[k] (drawing them changes no random number).
  std::vector<ImuSample> imu_samples(bool noisy, std::vector<ImuBias>* biases = nullptr) const;
  // The body (= IMU) ground truth at the IMU rate: one state per sample of
  // imu_samples(true), stamped like it but in the camera clock (true time:
  // the pose at that instant, not at the instant the sample measured), with
  // the world velocity and the sample's true biases.
  std::vector<BodyState> body_groundtruth() const;
  // The left camera in the IMU (body) frame: cam0's T_BS.
  cv::Matx44d T_imu_cam0() const;

  // Frame pairs (i < j) observing the same place from nearby poses.
  std::vector<std::pair<int, int>> loop_closures() const;
  Json scene_json() const;
  // What truth.json holds (written for the calib_rotation drive): R_cam0_imu,
  // t_cam0_imu, cam0's T_BS, imu_time_offset_s, the thermal time constant.
  Json cam_imu_truth_json() const;

  // Writes the whole sequence; `progress(done, total)` after each pair.
  void write(const std::filesystem::path& root, const std::function<void(int, int)>& progress = {}) const;

 private:
  // What the detector adds to one image: FFC offset, fixed-pattern noise, the temporal noise's key.
  // The right camera's responsivity and offset, the drift of the pixel
  // offsets since the last FFC and its pattern's key.
  struct SensorState {
    double offset = 0.0;
    float gain = 1.0f;
    std::vector<float> row, column;
    std::uint64_t noise_key = 0;
    float pixel_drift = 0.0f;      // std of the per-pixel drift now [counts]
    std::size_t drift_shift = 0;   // where this FFC's pattern starts in drift_pattern_
  };
  SensorState sensor_state(int camera, int frame) const;
  // What every band of one image needs: the camera's pose at the frame and
  // the projections of the objects for culling.
  struct FrameView {
    int camera = 0;
    double t_s = 0;
    cv::Matx33d R;  // camera -> world
    cv::Vec3d C;
    cv::Matx33f R_f;  // the same in float, for the packets
    cv::Vec3f C_f;
    std::vector<Scene::Projection> objects;
  };
  FrameView frame_view(int camera, int frame) const;
  // The passes of render() over one band of 16 rows: the scene, the
  // smear of the time constant (if any), the rows' half of the blur, then
  // the columns' half with the detector.
  void render_scene_band(const FrameView& view, Shading shading, cv::Mat& counts, int band) const;
  // Where what each pixel (every kMotionGrid px) saw over the time
  // constant's span is in the frame now, relative to it (sim_sensor.h).
  cv::Mat motion_field(const FrameView& view) const;
  void sensor_band(int camera, const SensorState& sensor, const cv::Mat& counts, const cv::Mat& correlated_noise,
                   cv::Mat& out, int band) const;
  // This frame's spatially correlated noise [counts] (empty when off).
  void correlated_noise(int camera, int frame, cv::Mat& noise) const;
  // The objects (as Scene::cast() takes them) that rays of 16 x 16 tile
  // `tile_index` can hit, from the projections of the frame's objects.
  void tile_candidates(int camera, const std::vector<Scene::Projection>& objects, int tile_index,
                       std::vector<int>& candidates) const;
  // Counts of `lanes` (4 or 8) pixels from `pixel` on in one row whose rays
  // all end on one surface, none of `candidates` in the way
  // (Scene::packet_temperatures4/8); false: none written.
  bool render_packet(const FrameView& view, int lanes, const std::vector<int>& candidates, std::size_t pixel,
                     float* out) const;
  void blur_band(int camera, const cv::Mat& in, cv::Mat& out, int band) const;
  std::vector<double> rays_[2];  // per pixel x, y of the undistorted ray
  struct FloatRays {             // the same in float, and the length of (x, y, 1)
    std::vector<float> x, y, length;
  };
  FloatRays float_rays_[2];
  std::vector<cv::Vec4f> tile_bounds_[2];  // per 16 x 16 tile: x min, x max, y min, y max of its rays
  std::vector<float> psf_[2];              // per camera the optics' blur kernel (rows, then columns)
  SimOptions options_;
  Scene scene_;
  Trajectory trajectory_;
  StereoCalibration calibration_;
  cv::Matx33d R_ci_;  // IMU -> camera (eq. 52, orthonormalised)
  cv::Vec3d t_ci_;    // IMU origin in the camera frame (eq. 53)
  int frames_ = 0;
  std::vector<FfcEvent> ffc_;
  std::vector<float> vignetting_[2];
  std::vector<DeadPixel> dead_[2];
  // Standard normal values for the per-pixel drift's pattern, twice the
  // pixel count: each FFC's pattern is a window into it (drawn once; hashing
  // per pixel and frame cost a fifth of the detector pass).
  std::vector<float> drift_pattern_;
};

}  // namespace firebot::sim
