#include "core/calibration_formats.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iterator>
#include <sstream>

#include "core/camera_models.h"
#include "core/error.h"
#include "core/yaml_file.h"

namespace firebot {
namespace fs = std::filesystem;

namespace {

std::size_t indentation(const std::string& line) {
  const std::size_t n = line.find_first_not_of(' ');
  return n == std::string::npos ? line.size() : n;
}

// PyYAML (Kalibr) writes a block list at its key's indentation:
//   T_cn_cnm1:
//   - [1.0, 0.0, 0.0, -0.1]
// which OpenCV's parser refuses; such items are indented by two spaces.
std::string indent_block_lists(const std::string& text) {
  std::istringstream in(text);
  std::string line, out;
  std::size_t key_indent = std::string::npos;
  bool in_list = false;
  while (std::getline(in, line)) {
    const std::size_t ind = indentation(line);
    const bool item = line.compare(ind, 2, "- ") == 0;
    if (item && (in_list || ind == key_indent)) {
      in_list = ind == key_indent;
      if (in_list) line.insert(0, "  ");
    } else {
      in_list = false;
      std::string trimmed = line;
      trimmed.erase(trimmed.find_last_not_of(" \t\r") + 1);
      key_indent = (!trimmed.empty() && trimmed.back() == ':') ? ind : std::string::npos;
    }
    out += line + '\n';
  }
  return out;
}

// A YAML file of ROS or Kalibr, opened with the shared opener
// (core/yaml_file.h) after PyYAML's block lists are indented for OpenCV
// (which adds spaces only, so line numbers in errors stay the user's).
cv::FileStorage open_foreign_yaml(const fs::path& file) {
  return open_yaml_file(file, [](std::string text) { return indent_block_lists(text); }).storage;
}

cv::FileNode child(const cv::FileNode& node, const std::string& key, const fs::path& file, const std::string& where) {
  // FileNode::operator[] on a scalar or a list is OpenCV's assertion
  // (cv::Exception, an internal error at the CLI; found by
  // tests/fuzz/fuzz_calib_ros with "distortion_coefficients:" left empty).
  if (!node.isMap())
    throw DataError(file, "key '" + where.substr(0, where.empty() ? 0 : where.size() - 1) +
                              "': expected a block of 'key: value' lines holding '" + key + "'");
  const cv::FileNode n = node[key];
  if (n.empty() || n.isNone()) throw DataError(file, "missing key '" + where + key + "'");
  return n;
}

std::vector<double> numbers(const cv::FileNode& node, const fs::path& file, const std::string& key) {
  if (!node.isSeq()) throw DataError(file, "key '" + key + "': expected a list of numbers");
  std::vector<double> values;
  for (const cv::FileNode item : node) {
    if (!item.isInt() && !item.isReal()) throw DataError(file, "key '" + key + "': the list must hold only numbers");
    values.push_back(static_cast<double>(item));
  }
  return values;
}

std::vector<double> numbers_of_length(const cv::FileNode& node, const fs::path& file, const std::string& key,
                                      std::size_t n) {
  std::vector<double> values = numbers(node, file, key);
  if (values.size() != n)
    throw DataError(file, "key '" + key + "': expected " + std::to_string(n) + " numbers, found " +
                              std::to_string(values.size()));
  return values;
}

double number(const cv::FileNode& node, const fs::path& file, const std::string& key) {
  if (!node.isInt() && !node.isReal()) throw DataError(file, "key '" + key + "': expected a number");
  return static_cast<double>(node);
}

std::string text_of(const cv::FileNode& node, const fs::path& file, const std::string& key) {
  if (!node.isString()) throw DataError(file, "key '" + key + "': expected a text value");
  return static_cast<std::string>(node);
}

// camera_info YAML's {rows, cols, data} block.
std::vector<double> ros_matrix(const cv::FileStorage& fs_, const fs::path& file, const std::string& key,
                               std::size_t n) {
  const cv::FileNode block = child(fs_.root(), key, file, "");
  if (!block.isMap()) throw DataError(file, "key '" + key + "': expected rows, cols and data");
  return numbers_of_length(child(block, "data", file, key + "."), file, key + ".data", n);
}

// A 4x4 matrix written by Kalibr as four rows of four numbers.
cv::Matx44d kalibr_matrix(const cv::FileNode& node, const fs::path& file, const std::string& key) {
  if (!node.isSeq() || node.size() != 4) throw DataError(file, "key '" + key + "': expected 4 rows of 4 numbers");
  cv::Matx44d T;
  int r = 0;
  for (const cv::FileNode row : node) {
    const std::vector<double> values = numbers_of_length(row, file, key, 4);
    for (int c = 0; c < 4; ++c) T(r, c) = values[static_cast<std::size_t>(c)];
    ++r;
  }
  return T;
}

CameraModel kalibr_camera(const cv::FileNode& cam, const fs::path& file, const std::string& name) {
  if (!cam.isMap()) throw DataError(file, "key '" + name + "': expected a camera block");
  const std::string prefix = name + ".";
  if (!cam["camera_model"].empty()) {
    const std::string model = text_of(cam["camera_model"], file, prefix + "camera_model");
    if (model != "pinhole")
      throw DataError(file, "key '" + prefix + "camera_model': '" + model + "' is not supported (only pinhole)");
  }
  CameraModel camera;
  const std::vector<double> k = numbers_of_length(child(cam, "intrinsics", file, prefix), file, prefix + "intrinsics", 4);
  camera.K = cv::Matx33d(k[0], 0, k[2], 0, k[1], k[3], 0, 0, 1);
  camera.distortion_model =
      distortion_model_from_name(text_of(child(cam, "distortion_model", file, prefix), file, prefix + "distortion_model"));
  camera.distortion = numbers(child(cam, "distortion_coeffs", file, prefix), file, prefix + "distortion_coeffs");
  if (camera.distortion.empty()) camera.distortion.assign(4, 0.0);  // Kalibr's "none"
  const std::vector<double> wh = numbers_of_length(child(cam, "resolution", file, prefix), file, prefix + "resolution", 2);
  camera.resolution = cv::Size(static_cast<int>(wh[0]), static_cast<int>(wh[1]));
  return camera;
}

bool has_key(const cv::FileStorage& storage, const char* key) {
  if (!storage.root().isMap()) return false;  // operator[] on a non-map is OpenCV's assertion (see child)
  const cv::FileNode n = storage.root()[key];
  return !n.empty() && !n.isNone();
}

}  // namespace

std::string distortion_model_from_name(const std::string& name) {
  // No distortion (Kalibr "none", a ROS driver's empty model) is
  // radial-tangential with zero coefficients.
  if (name.empty() || name == "none") return "radial-tangential";
  const DistortionModelInfo* model = find_distortion_model(name);
  // An unknown name is kept as given: validate() then refuses it, listing the known models.
  return model ? std::string(model->name) : name;
}

CameraModel camera_from_ros(const RosCameraInfo& info) {
  CameraModel camera;
  camera.resolution = cv::Size(info.width, info.height);
  camera.K = info.K;
  camera.distortion = info.D;
  camera.distortion_model = distortion_model_from_name(info.distortion_model);
  // ROS writes five zeros (or none) for an undistorted camera.
  if (camera.distortion.empty()) camera.distortion.assign(5, 0.0);
  return camera;
}

std::optional<StereoCalibration> stereo_from_ros(const RosCameraInfo& left, const RosCameraInfo& right,
                                                 std::string& why_not) {
  const double fx = right.P(0, 0), fy = right.P(1, 1);
  const double Tx = right.P(0, 3), Ty = right.P(1, 3);
  if (!(fx > 0) || !(fy > 0)) {
    why_not = "the right camera_info's projection matrix P has no focal length (P[0] = " + std::to_string(fx) + ")";
    return std::nullopt;
  }
  if (Tx == 0.0 && Ty == 0.0) {
    why_not = "the right camera_info's P has no baseline (P[3] = 0): the cameras were calibrated one by one";
    return std::nullopt;
  }
  StereoCalibration stereo;
  stereo.left = camera_from_ros(left);
  stereo.right = camera_from_ros(right);
  const cv::Vec3d t_rect(Tx / fx, Ty / fy, 0.0);
  stereo.R = right.R.t() * left.R;
  stereo.T = right.R.t() * t_rect;
  return stereo;
}

void set_stereo_extrinsics_from_tf(StereoCalibration& stereo, const cv::Matx33d& R_tf, const cv::Vec3d& t_tf,
                                   bool right_in_left) {
  if (right_in_left) {  // x_left = R x_right + t
    stereo.R = R_tf.t();
    stereo.T = -(R_tf.t() * t_tf);
  } else {  // x_right = R x_left + t
    stereo.R = R_tf;
    stereo.T = t_tf;
  }
}

RosCameraInfo read_ros_camera_info_yaml(const fs::path& file) {
  const cv::FileStorage storage = open_foreign_yaml(file);
  const cv::FileNode root = storage.root();
  RosCameraInfo info;
  info.width = static_cast<int>(number(child(root, "image_width", file, ""), file, "image_width"));
  info.height = static_cast<int>(number(child(root, "image_height", file, ""), file, "image_height"));
  info.distortion_model = text_of(child(root, "distortion_model", file, ""), file, "distortion_model");
  const cv::FileNode d = child(child(root, "distortion_coefficients", file, ""), "data", file, "distortion_coefficients.");
  info.D = numbers(d, file, "distortion_coefficients.data");
  const std::vector<double> K = ros_matrix(storage, file, "camera_matrix", 9);
  std::copy(K.begin(), K.end(), info.K.val);
  if (has_key(storage, "rectification_matrix")) {
    const std::vector<double> R = ros_matrix(storage, file, "rectification_matrix", 9);
    std::copy(R.begin(), R.end(), info.R.val);
  }
  if (has_key(storage, "projection_matrix")) {
    const std::vector<double> P = ros_matrix(storage, file, "projection_matrix", 12);
    std::copy(P.begin(), P.end(), info.P.val);
  }
  if (has_key(storage, "camera_name")) info.frame_id = text_of(root["camera_name"], file, "camera_name");
  return info;
}

StereoCalibration read_kalibr_camchain(const fs::path& file) {
  const cv::FileStorage storage = open_foreign_yaml(file);
  const cv::FileNode root = storage.root();
  StereoCalibration stereo;
  stereo.left = kalibr_camera(child(root, "cam0", file, ""), file, "cam0");
  const cv::FileNode cam1 = child(root, "cam1", file, "");
  stereo.right = kalibr_camera(cam1, file, "cam1");
  const cv::Matx44d T_10 = kalibr_matrix(child(cam1, "T_cn_cnm1", file, "cam1."), file, "cam1.T_cn_cnm1");
  stereo.R = cv::Matx33d(T_10(0, 0), T_10(0, 1), T_10(0, 2), T_10(1, 0), T_10(1, 1), T_10(1, 2), T_10(2, 0),
                         T_10(2, 1), T_10(2, 2));
  stereo.T = cv::Vec3d(T_10(0, 3), T_10(1, 3), T_10(2, 3));
  const cv::FileNode imu0 = root["cam0"]["T_cam_imu"];
  if (!imu0.empty() && !imu0.isNone()) {
    const cv::Matx44d T_c0_imu = kalibr_matrix(imu0, file, "cam0.T_cam_imu");
    stereo.left.T_BS = rigid_inverse(T_c0_imu);
    stereo.right.T_BS = rigid_inverse(T_10 * T_c0_imu);
  } else {
    stereo.right.T_BS = rigid_inverse(T_10);
  }
  return stereo;
}

ImuModel read_imu_noise_yaml(const fs::path& file) {
  const cv::FileStorage storage = open_foreign_yaml(file);
  const cv::FileNode root = storage.root();
  if (has_key(storage, "T_BS")) return read_euroc_imu(file);
  ImuModel imu;
  imu.gyroscope_noise_density = number(child(root, "gyroscope_noise_density", file, ""), file, "gyroscope_noise_density");
  imu.gyroscope_random_walk = number(child(root, "gyroscope_random_walk", file, ""), file, "gyroscope_random_walk");
  imu.accelerometer_noise_density =
      number(child(root, "accelerometer_noise_density", file, ""), file, "accelerometer_noise_density");
  imu.accelerometer_random_walk =
      number(child(root, "accelerometer_random_walk", file, ""), file, "accelerometer_random_walk");
  const char* rate_key = has_key(storage, "update_rate") ? "update_rate" : "rate_hz";
  imu.rate_hz = number(child(root, rate_key, file, ""), file, rate_key);
  validate(imu, file.string());
  return imu;
}

CalibrationFormat detect_calibration_format(const fs::path& file) {
  cv::FileStorage storage;
  const std::string ext = file.extension().string();
  if (ext == ".xml" || ext == ".json") {
    // OpenCV's XML parser can crash on NUL bytes (see refuse_nul_bytes in
    // core/calibration.cpp); a calibration is text.
    std::ifstream in(file, std::ios::binary);
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (text.find('\0') != std::string::npos) throw DataError(file, "holds NUL bytes: not a text file (XML or JSON)");
    try {
      storage.open(file.string(), cv::FileStorage::READ);
    } catch (const cv::Exception& e) {
      throw DataError(file, "malformed OpenCV FileStorage file: " + e.msg);
    } catch (const std::exception& e) {  // as in core/yaml_file.cpp
      throw DataError(file, std::string("malformed OpenCV FileStorage file: ") + e.what());
    }
    if (!storage.isOpened()) throw DataError(file, "cannot be read as OpenCV FileStorage");
  } else {
    storage = open_foreign_yaml(file);
  }
  if (has_key(storage, "K1") && has_key(storage, "K2")) return CalibrationFormat::OpenCvStereo;
  if (has_key(storage, "cam0") && has_key(storage, "cam1")) return CalibrationFormat::KalibrCamchain;
  if (has_key(storage, "camera_matrix") && has_key(storage, "image_width")) return CalibrationFormat::RosCameraInfo;
  if (has_key(storage, "intrinsics") && has_key(storage, "T_BS")) return CalibrationFormat::EurocSensor;
  return CalibrationFormat::Unknown;
}

std::string calibration_format_name(CalibrationFormat format) {
  switch (format) {
    case CalibrationFormat::OpenCvStereo: return "OpenCV stereo (K1 D1 K2 D2 R T)";
    case CalibrationFormat::KalibrCamchain: return "Kalibr camchain (cam0, cam1)";
    case CalibrationFormat::RosCameraInfo: return "ROS camera_info YAML";
    case CalibrationFormat::EurocSensor: return "EuRoC sensor.yaml";
    case CalibrationFormat::Unknown: break;
  }
  return "unknown";
}

StereoCalibration read_stereo_calibration_files(const std::vector<fs::path>& files) {
  const std::string kinds =
      "one OpenCV stereo file (K1 D1 K2 D2 R T) or Kalibr camchain.yaml, or two files (left, right) of ROS "
      "camera_info YAML or EuRoC sensor.yaml";
  if (files.empty() || files.size() > 2) throw ConfigError("--calib: expected " + kinds);
  std::vector<CalibrationFormat> formats;
  for (const fs::path& f : files) formats.push_back(detect_calibration_format(f));
  StereoCalibration stereo;
  const std::string what = files.size() == 1 ? files[0].string() : files[0].string() + " + " + files[1].string();
  if (files.size() == 1) {
    if (formats[0] == CalibrationFormat::OpenCvStereo) {
      stereo = read_opencv_stereo(files[0]);
    } else if (formats[0] == CalibrationFormat::KalibrCamchain) {
      stereo = read_kalibr_camchain(files[0]);
    } else {
      throw DataError(files[0], "is " + calibration_format_name(formats[0]) + "; a single --calib file must be " +
                                    "an OpenCV stereo file or a Kalibr camchain (a camera_info or sensor.yaml needs "
                                    "the right camera's file too)");
    }
  } else if (formats[0] != formats[1]) {
    throw DataError(files[1], "is " + calibration_format_name(formats[1]) + " but " + files[0].string() + " is " +
                                  calibration_format_name(formats[0]));
  } else if (formats[0] == CalibrationFormat::RosCameraInfo) {
    const RosCameraInfo left = read_ros_camera_info_yaml(files[0]);
    const RosCameraInfo right = read_ros_camera_info_yaml(files[1]);
    std::string why_not;
    const std::optional<StereoCalibration> s = stereo_from_ros(left, right, why_not);
    if (!s) throw DataError(files[1], why_not + "; give a stereo calibration (OpenCV or Kalibr) instead");
    stereo = *s;
  } else if (formats[0] == CalibrationFormat::EurocSensor) {
    stereo = stereo_from_euroc(read_euroc_camera(files[0]), read_euroc_camera(files[1]));
  } else {
    throw DataError(files[0], "is " + calibration_format_name(formats[0]) + "; expected " + kinds);
  }
  validate(stereo, what);
  return stereo;
}

}  // namespace firebot
