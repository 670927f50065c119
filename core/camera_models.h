#pragma once
// Camera (lens distortion) models, keyed by name: one table lists each model
// with the names EuRoC/Kalibr, ROS and OpenCV give it and its coefficient
// counts, and the functions below dispatch on it in one place
// (camera_models.cpp), so the rest of the project never looks at
// CameraModel::distortion itself.
//
// All models are pinhole intrinsics K = [fu 0 cu; 0 fv cv; 0 0 1] plus:
//
//   canonical name      coefficients (OpenCV order)            other names
//   radial-tangential   k1 k2 p1 p2 [k3]              (4, 5)   radtan, pinhole-radtan (EuRoC/Kalibr), plumb_bob (ROS)
//   rational            k1 k2 p1 p2 k3 k4 k5 k6          (8)   rational_polynomial (ROS), OpenCV CALIB_RATIONAL_MODEL
//   thin-prism          ... k6 s1 s2 s3 s4              (12)   thin_prism, OpenCV CALIB_THIN_PRISM_MODEL
//   tilted              ... s4 tau_x tau_y              (14)   tilted_thin_prism, OpenCV CALIB_TILTED_MODEL
//   equidistant         k1 k2 k3 k4                      (4)   pinhole-equi, equi (Kalibr), equidistant (ROS),
//                                                               fisheye (OpenCV cv::fisheye), kannala-brandt, kb4
//
// The first four are OpenCV's standard model (cv::projectPoints and friends,
// x'' = x' (1 + k1 r^2 + k2 r^4 + k3 r^6) / (1 + k4 r^2 + k5 r^4 + k6 r^6)
//       + 2 p1 x'y' + p2 (r^2 + 2 x'^2) + s1 r^2 + s2 r^4, then the tilt);
// equidistant is OpenCV's fisheye model: theta = atan2(r, z),
// theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8),
// x'' = theta_d / r * x/z (valid beyond 90 degrees off axis).
//
// Names are matched case-insensitively with '_' and '-' treated alike; the
// readers store the canonical name in CameraModel::distortion_model.

#include <cstddef>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/calibration.h"

namespace firebot {

// Which OpenCV implementation a model goes through.
enum class DistortionFamily {
  opencv,   // cv::projectPoints, cv::undistortPoints, cv::stereoRectify, cv::initUndistortRectifyMap
  fisheye,  // cv::fisheye::stereoRectify, cv::fisheye::initUndistortRectifyMap (+ own project/undistort)
};

struct DistortionModelInfo {
  std::string_view name;                  // canonical, e.g. "radial-tangential"
  std::vector<std::string_view> aliases;  // other accepted names, e.g. "radtan", "plumb_bob"
  std::vector<std::size_t> counts;        // allowed numbers of coefficients
  std::string_view coefficients;          // their meaning, e.g. "k1 k2 p1 p2 [k3]"
  DistortionFamily family;
};

// Every known model, in the order of the table above.
const std::vector<DistortionModelInfo>& distortion_models();

// The model a name or alias stands for (case-insensitive, '_' = '-',
// surrounding blanks ignored); nullptr when unknown.
const DistortionModelInfo* find_distortion_model(std::string_view name);

// The canonical name for any accepted name ("plumb_bob" -> "radial-tangential",
// "rational_polynomial" -> "rational", "pinhole-equi" -> "equidistant", ...).
// Throws CalibrationError "<what>: distortion_model '<name>' is unknown; known
// models: ..." listing every model with its names when unknown.
std::string canonical_distortion_model(std::string_view name, const std::string& what);

// The OpenCV-family model that a distortion vector of `count` coefficients
// implies (4, 5 -> radial-tangential, 8 -> rational, 12 -> thin-prism,
// 14 -> tilted); nullptr for other counts. 4 coefficients are also what
// equidistant takes: an OpenCV file needs a distortion_model key to say so.
const DistortionModelInfo* opencv_model_for_count(std::size_t count);

// Throws CalibrationError naming `what`, the model and its allowed counts
// when `model` is unknown, the number of coefficients is not one the model
// takes, or a coefficient is not finite. validate(CameraModel) calls it.
void validate_distortion(std::string_view model, const std::vector<double>& coefficients,
                         const std::string& what);

// "radial-tangential (radtan, pinhole-radtan, plumb_bob; 4 or 5 coefficients: k1 k2 p1 p2 [k3]), ..."
std::string describe_distortion_models();

// The model of a camera (validate()d first: CalibrationError when invalid).
const DistortionModelInfo& model_of(const CameraModel& camera);

// ---------------------------------------------------------------------------
// Operations, each dispatching on the camera's model
// ---------------------------------------------------------------------------

// 3D points in the camera frame -> raw (distorted) pixels. A point the model
// cannot image gives (NaN, NaN): z <= 0 for the OpenCV models, the optical
// axis backwards (theta = 180 deg) for equidistant.
std::vector<cv::Point2d> project_points(const CameraModel& camera,
                                        const std::vector<cv::Point3d>& points);

// Raw pixels -> normalised image coordinates (x/z, y/z) of their rays,
// iterated to convergence (1e-12). Equidistant pixels whose ray is 90 deg or
// more off axis have no such coordinates and give (NaN, NaN).
std::vector<cv::Point2d> undistort_points(const CameraModel& camera,
                                          const std::vector<cv::Point2d>& pixels);
// Raw pixels -> pixels of the camera rotated by R with intrinsics P (only
// the left 3x3 of P is used, as cv::undistortPoints does): with R1, P1 or
// R2, P2 of a Rectification, the rectified pixels.
std::vector<cv::Point2d> undistort_points(const CameraModel& camera,
                                          const std::vector<cv::Point2d>& pixels,
                                          const cv::Matx33d& R, const cv::Matx34d& P);

// Rectifying rotations and projections of a stereo pair (both cameras must
// be of the same family: two OpenCV-family models, mixed counts allowed, or
// two equidistant; CalibrationError otherwise). OpenCV family:
// cv::stereoRectify with CALIB_ZERO_DISPARITY and free scaling `alpha`;
// equidistant: cv::fisheye::stereoRectify with CALIB_ZERO_DISPARITY and
// balance = alpha (0 for alpha = -1), which likewise goes from only valid
// pixels (0) to all of the image (1).
void stereo_rectify(const StereoCalibration& stereo, double alpha, cv::Matx33d& R1, cv::Matx33d& R2,
                    cv::Matx34d& P1, cv::Matx34d& P2, cv::Matx44d& Q);

// cv::remap maps from the rectified image (R, P, `size`) to the raw image of
// `camera`; map1_type CV_16SC2 or CV_32FC1 as for cv::initUndistortRectifyMap.
void init_undistort_rectify_map(const CameraModel& camera, const cv::Matx33d& R,
                                const cv::Matx34d& P, const cv::Size& size, int map1_type,
                                cv::Mat& map1, cv::Mat& map2);

}  // namespace firebot
