#pragma once
// Camera and IMU calibration: EuRoC/ASL sensor.yaml and OpenCV FileStorage
// stereo files in, validated models and rectification maps out.
//
// Conventions
// - T_BS (EuRoC): pose of the sensor in the body frame, p_B = T_BS * p_S.
// - StereoCalibration::R, T (OpenCV stereoCalibrate): x_right = R * x_left + T.
// - Distortion: one of the models of core/camera_models.h (radial-tangential,
//   rational, thin-prism, tilted, equidistant), named by distortion_model;
//   the readers accept every EuRoC/Kalibr/ROS/OpenCV alias and store the
//   canonical name.

#include <filesystem>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace firebot {

struct CameraModel {
  cv::Size resolution;              // width, height in pixels
  cv::Matx33d K = cv::Matx33d::eye();  // [fu 0 cu; 0 fv cv; 0 0 1]
  std::vector<double> distortion;   // the model's coefficients, e.g. k1 k2 p1 p2 [k3]
  std::string distortion_model = "radial-tangential";  // canonical name (camera_models.h)
  cv::Matx44d T_BS = cv::Matx44d::eye();
  double rate_hz = 0.0;             // 0 when unknown
};

struct ImuModel {
  double gyroscope_noise_density = 0.0;      // rad / s / sqrt(Hz)
  double gyroscope_random_walk = 0.0;        // rad / s^2 / sqrt(Hz)
  double accelerometer_noise_density = 0.0;  // m / s^2 / sqrt(Hz)
  double accelerometer_random_walk = 0.0;    // m / s^3 / sqrt(Hz)
  double rate_hz = 0.0;
  cv::Matx44d T_BS = cv::Matx44d::eye();
};

struct StereoCalibration {
  CameraModel left;
  CameraModel right;
  cv::Matx33d R = cv::Matx33d::eye();  // left -> right rotation
  cv::Vec3d T;                         // left -> right translation [m]
};

// Throws CalibrationError (naming `what`, e.g. the file) when the model cannot
// describe a real camera: non-finite values, fu/fv <= 0, principal point
// outside the image, a resolution <= 0, an unknown distortion model (the
// message lists the known ones), a distortion vector whose length the model
// does not take (the message names the model and its counts), a T_BS whose
// rotation is not a rotation.
void validate(const CameraModel& camera, const std::string& what);
void validate(const ImuModel& imu, const std::string& what);
void validate(const StereoCalibration& stereo, const std::string& what);

// EuRoC/ASL sensor.yaml (with or without the "%YAML:1.0" first line). Any
// alias of a model is read (radtan, plumb_bob, rational_polynomial,
// pinhole-equi, fisheye, ...); the canonical name is written.
// Throws DataError for a missing or malformed file (naming the file and key)
// and CalibrationError for invalid values.
CameraModel read_euroc_camera(const std::filesystem::path& sensor_yaml);
ImuModel read_euroc_imu(const std::filesystem::path& sensor_yaml);
void write_euroc_camera(const std::filesystem::path& sensor_yaml, const CameraModel& camera,
                        const std::string& comment = "");
void write_euroc_imu(const std::filesystem::path& sensor_yaml, const ImuModel& imu,
                     const std::string& comment = "");

// The inverse of a rigid transform [R t; 0 1].
cv::Matx44d rigid_inverse(const cv::Matx44d& T);

// The stereo calibration of two EuRoC cameras: R, T from their T_BS.
StereoCalibration stereo_from_euroc(const CameraModel& left, const CameraModel& right);
// The other way: the right camera's T_BS that R, T and the left camera's T_BS
// give, T_BS_right = T_BS_left * inv([R T]) (EuRoC stores only T_BS's).
cv::Matx44d right_T_BS(const StereoCalibration& stereo);

// OpenCV FileStorage stereo calibration (YAML/XML/JSON by extension) with
// keys K1 D1 K2 D2 R T and image_width, image_height. The model of each
// camera comes from an optional key distortion_model1 / distortion_model2,
// else distortion_model (both cameras), else the length of D: 4 or 5
// radial-tangential, 8 rational, 12 thin-prism, 14 tilted (4 equidistant
// coefficients need the key). The writer always writes the key(s).
StereoCalibration read_opencv_stereo(const std::filesystem::path& file);
void write_opencv_stereo(const std::filesystem::path& file, const StereoCalibration& stereo);

// Rectification built once from a stereo calibration (cv::stereoRectify with
// CALIB_ZERO_DISPARITY and the free-scaling parameter alpha: 0 keeps only
// valid pixels, 1 keeps all source pixels; the thesis used 0.2, fig. 5.3-5.4).
// Equidistant pairs go through cv::fisheye::stereoRectify with balance =
// alpha; a pair mixing equidistant with an OpenCV model is refused
// (camera_models.h: stereo_rectify).
struct Rectification {
  cv::Size size;
  double alpha = 0.2;
  cv::Matx33d R1, R2;    // rectifying rotations
  cv::Matx34d P1, P2;    // rectified projection matrices
  cv::Matx44d Q;         // disparity-to-depth
  double baseline = 0.0; // metres, = -P2(0,3) / P2(0,0)
  cv::Mat map1_left, map2_left, map1_right, map2_right;  // cv::remap maps
  // The same maps in float, made once for the nearest-neighbour remap of
  // masks (converting per call cost as much as the remap itself).
  cv::Mat mask_x_left, mask_y_left, mask_x_right, mask_y_right;
  // Rectifies one image of either camera. Images use linear interpolation;
  // masks (CV_8UC1, `is_mask`) use nearest neighbour with 0 outside the
  // source so pixels with no source are marked unusable.
  cv::Mat rectify_left(const cv::Mat& image, bool is_mask = false) const;
  cv::Mat rectify_right(const cv::Mat& image, bool is_mask = false) const;
};

Rectification build_rectification(const StereoCalibration& stereo, double alpha = 0.2);

struct Frame;
// Rectifies a preprocessed frame of the left (`left`) or right camera in
// place: raw16, img8 and the detection mask. Pixels of the rectified image
// with no source (the border a free scaling alpha > 0 leaves) become unusable.
void rectify_frame(Frame& frame, const Rectification& rect, bool left);

// Writes the rectified calibration (size, alpha, R1 R2 P1 P2 Q, baseline) as
// OpenCV FileStorage so any OpenCV user can load it.
void write_rectification(const std::filesystem::path& file, const Rectification& rect);

}  // namespace firebot
