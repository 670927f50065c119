// Camera and IMU calibration I/O, validation and stereo rectification.
// See calibration.h for the conventions (T_BS, R/T direction, distortion).

#include "core/calibration.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "core/camera_models.h"
#include "core/error.h"
#include "core/frame.h"
#include "core/yaml_file.h"
#include "core/yaml_structure.h"

namespace firebot {

namespace {

namespace fs = std::filesystem;

// ---------------------------------------------------------------------------
// Small formatting helpers
// ---------------------------------------------------------------------------

// A number for an error message (6 significant digits are plenty there).
std::string num(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

std::string size_text(const cv::Size& size) { return std::to_string(size.width) + "x" + std::to_string(size.height); }

// A number for a calibration file: the shortest text that parses back to the
// same double (std::to_chars, locale independent, so files round-trip
// exactly). Integral values get ".0" so OpenCV reads them as reals, not as a
// possibly overflowing int.
std::string yaml_number(double value) {
  char buffer[64];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  std::string text(buffer, result.ptr);
  if (text.find_first_of(".en") == std::string::npos) text += ".0";
  return text;
}

std::string yaml_list(const double* values, std::size_t count) {
  std::string text = "[";
  for (std::size_t i = 0; i < count; ++i) text += (i ? ", " : "") + yaml_number(values[i]);
  return text + "]";
}

// A comment as a double-quoted YAML string. Quotes, backslashes and control
// characters are replaced rather than escaped, because OpenCV's and other
// YAML parsers disagree on escape sequences.
std::string yaml_quoted(const std::string& text) {
  std::string out = "\"";
  for (const char c : text) {
    const bool unsafe = c == '"' || c == '\\' || static_cast<unsigned char>(c) < 0x20;
    out += unsafe ? ' ' : c;
  }
  return out + "\"";
}

// ---------------------------------------------------------------------------
// Validation helpers: each throws CalibrationError("<what>: <problem>")
// ---------------------------------------------------------------------------

[[noreturn]] void invalid(const std::string& what, const std::string& problem) {
  throw CalibrationError(what + ": " + problem);
}

template <int m, int n>
bool all_finite(const cv::Matx<double, m, n>& matrix) {
  return std::all_of(std::begin(matrix.val), std::end(matrix.val), [](double v) { return std::isfinite(v); });
}

// A rotation is orthonormal (to 1e-6, which tolerates values printed with
// ~7 digits) and has det = +1 (det = -1 would be a mirror).
void check_rotation(const cv::Matx33d& R, const std::string& what, const std::string& name) {
  if (!all_finite(R)) invalid(what, name + " has non-finite values");
  const cv::Matx33d error = R.t() * R - cv::Matx33d::eye();
  double max_error = 0.0;
  for (const double e : error.val) max_error = std::max(max_error, std::abs(e));
  if (max_error > 1e-6) {
    invalid(what, name + " is not a rotation: max |R^T R - I| = " + num(max_error) + " (allowed 1e-6)");
  }
  const double det = cv::determinant(R);
  if (det < 0.0) invalid(what, name + " is a reflection (det = " + num(det) + "), not a rotation");
}

// A rigid transform [R t; 0 0 0 1].
void check_pose(const cv::Matx44d& T, const std::string& what, const std::string& name) {
  if (!all_finite(T)) invalid(what, name + " has non-finite values");
  if (T(3, 0) != 0.0 || T(3, 1) != 0.0 || T(3, 2) != 0.0 || T(3, 3) != 1.0) {
    invalid(what, name + " last row is [" + num(T(3, 0)) + " " + num(T(3, 1)) + " " + num(T(3, 2)) + " " +
                      num(T(3, 3)) + "], expected [0 0 0 1]");
  }
  check_rotation(T.get_minor<3, 3>(0, 0), what, name + " rotation");
}

// K must be [fu 0 cu; 0 fv cv; 0 0 1] with positive focal lengths and the
// principal point on the image (a calibration far off the image is a typo).
void check_intrinsics(const CameraModel& camera, const std::string& what) {
  const cv::Matx33d& K = camera.K;
  if (!all_finite(K)) invalid(what, "intrinsics K has non-finite values");
  if (K(0, 1) != 0.0 || K(1, 0) != 0.0 || K(2, 0) != 0.0 || K(2, 1) != 0.0 || K(2, 2) != 1.0) {
    invalid(what, "intrinsics K must have the form [fu 0 cu; 0 fv cv; 0 0 1]");
  }
  if (K(0, 0) <= 0.0) invalid(what, "focal length fu = " + num(K(0, 0)) + " must be > 0");
  if (K(1, 1) <= 0.0) invalid(what, "focal length fv = " + num(K(1, 1)) + " must be > 0");
  const double cu = K(0, 2), cv_ = K(1, 2);
  if (cu < 0.0 || cu > camera.resolution.width || cv_ < 0.0 || cv_ > camera.resolution.height) {
    invalid(what, "principal point (cu, cv) = (" + num(cu) + ", " + num(cv_) + ") is outside the " +
                      size_text(camera.resolution) + " image");
  }
}

// ---------------------------------------------------------------------------
// EuRoC sensor.yaml reading
// ---------------------------------------------------------------------------

// A parsed YAML file; `text` is kept as read so errors can give line numbers.
// EuRoC files: the shared YAML opener (core/yaml_file.h).
using YamlDoc = YamlFile;
YamlDoc open_yaml(const fs::path& path) { return open_yaml_file(path); }

// 1-based line of a "key:" line, 0 when it cannot be found.
std::size_t line_of_key(const std::string& text, const std::string& key) {
  std::istringstream in(text);
  std::string line;
  for (std::size_t n = 1; std::getline(in, line); ++n) {
    const std::size_t start = line.find_first_not_of(" \t");
    if (start != std::string::npos && line.compare(start, key.size() + 1, key + ":") == 0) return n;
  }
  return 0;
}

[[noreturn]] void bad_value(const YamlDoc& doc, const std::string& key, const std::string& problem) {
  const std::string message = "key '" + key + "': " + problem;
  const std::size_t line = line_of_key(doc.text, key);
  if (line > 0) throw DataError(doc.path, line, message);
  throw DataError(doc.path, message);
}

cv::FileNode required(const YamlDoc& doc, const std::string& key) {
  const cv::FileNode node = doc.storage[key];
  if (node.empty() || node.isNone()) throw DataError(doc.path, "missing key '" + key + "'");
  return node;
}

bool is_number(const cv::FileNode& node) { return node.isInt() || node.isReal(); }

double read_number(const YamlDoc& doc, const std::string& key) {
  const cv::FileNode node = required(doc, key);
  if (!is_number(node)) bad_value(doc, key, "expected a number");
  return static_cast<double>(node);
}

std::string read_string(const YamlDoc& doc, const std::string& key) {
  const cv::FileNode node = required(doc, key);
  if (!node.isString()) bad_value(doc, key, "expected a text value");
  return static_cast<std::string>(node);
}

// A flow list of numbers "[a, b, ...]"; `expected` = 0 accepts any length
// (distortion lengths are checked by validate() as a CalibrationError).
std::vector<double> read_numbers(const YamlDoc& doc, const std::string& key, const cv::FileNode& node,
                                 std::size_t expected) {
  if (!node.isSeq()) bad_value(doc, key, "expected a list of numbers like [1.0, 2.0]");
  std::vector<double> values;
  for (const cv::FileNode item : node) {
    if (!is_number(item)) bad_value(doc, key, "the list must hold only numbers");
    values.push_back(static_cast<double>(item));
  }
  if (expected != 0 && values.size() != expected) {
    bad_value(doc, key, "expected " + std::to_string(expected) + " numbers, found " + std::to_string(values.size()));
  }
  return values;
}

// T_BS in the EuRoC block form {cols: 4, rows: 4, data: [16 row-major values]}.
cv::Matx44d read_T_BS(const YamlDoc& doc) {
  const cv::FileNode node = required(doc, "T_BS");
  if (!node.isMap()) bad_value(doc, "T_BS", "expected a block with cols: 4, rows: 4, data: [...]");
  for (const char* dim : {"rows", "cols"}) {
    const cv::FileNode n = node[dim];
    if (!n.empty() && !(is_number(n) && static_cast<double>(n) == 4.0)) {
      bad_value(doc, "T_BS", std::string(dim) + " must be 4");
    }
  }
  const cv::FileNode data = node["data"];
  if (data.empty()) bad_value(doc, "T_BS", "missing 'data: [...]' with 16 row-major values");
  const std::vector<double> values = read_numbers(doc, "T_BS", data, 16);
  cv::Matx44d T;
  std::copy(values.begin(), values.end(), T.val);
  return T;
}

// resolution: [width, height] as whole numbers.
cv::Size read_resolution(const YamlDoc& doc) {
  const std::vector<double> wh = read_numbers(doc, "resolution", required(doc, "resolution"), 2);
  for (const double v : wh) {
    if (v != std::floor(v) || std::abs(v) > 1e9) {
      bad_value(doc, "resolution", "expected whole numbers [width, height]");
    }
  }
  return {static_cast<int>(wh[0]), static_cast<int>(wh[1])};
}

// ---------------------------------------------------------------------------
// File writing helpers
// ---------------------------------------------------------------------------

void write_whole_file(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw DataError(path, "cannot be opened for writing");
  out << text;
  out.flush();
  if (!out) throw DataError(path, "writing failed");
}

std::string yaml_T_BS(const cv::Matx44d& T) {
  std::string text = "T_BS:\n  cols: 4\n  rows: 4\n  data: [";
  for (int r = 0; r < 4; ++r) {
    if (r) text += ",\n         ";
    for (int c = 0; c < 4; ++c) text += (c ? ", " : "") + yaml_number(T(r, c));
  }
  return text + "]\n";
}

// ---------------------------------------------------------------------------
// OpenCV FileStorage helpers
// ---------------------------------------------------------------------------

// A single-channel matrix under `key`, as CV_64F.
cv::Mat read_matrix(const cv::FileStorage& storage, const fs::path& file, const std::string& key) {
  const cv::FileNode node = storage[key];
  if (node.empty() || node.isNone()) throw DataError(file, "missing key '" + key + "'");
  // OpenCV trusts rows and cols: "cols: R" or "rows: 2000000000" made
  // `node >> matrix` allocate gigabytes (found by tests/fuzz/fuzz_calib_opencv),
  // and a data list of another length is its assertion. So the block is
  // checked first: small whole rows and cols, data holding rows * cols numbers.
  const auto whole = [](const cv::FileNode& n) {
    return n.isInt() && static_cast<int>(n) >= 1 && static_cast<int>(n) <= 64;
  };
  if (!node.isMap() || !whole(node["rows"]) || !whole(node["cols"]) || !node["data"].isSeq() ||
      node["data"].size() != static_cast<std::size_t>(static_cast<int>(node["rows"]) * static_cast<int>(node["cols"])))
    throw DataError(
        file,
        "key '" + key + "' is not a matrix (expected an opencv-matrix with rows, cols <= 64 and rows * cols data)");
  cv::Mat matrix;
  try {
    node >> matrix;
  } catch (const cv::Exception& e) {
    throw DataError(file, "key '" + key + "' is not a matrix: " + e.msg);
  }
  if (matrix.empty() || matrix.channels() != 1 || matrix.dims != 2) {
    throw DataError(file, "key '" + key + "' is not a matrix (expected an opencv-matrix)");
  }
  cv::Mat result;
  matrix.convertTo(result, CV_64F);
  return result;
}

cv::Matx33d read_matx33(const cv::FileStorage& storage, const fs::path& file, const std::string& key) {
  const cv::Mat m = read_matrix(storage, file, key);
  if (m.rows != 3 || m.cols != 3) {
    throw DataError(file,
                    "key '" + key + "' must be 3x3, found " + std::to_string(m.rows) + "x" + std::to_string(m.cols));
  }
  return cv::Matx33d(m);
}

// A row or column vector (D: 1x4, 1x5, 4x1, 5x1; T: 3x1, 1x3). The length of
// D is checked by validate() so a 1x8 model gets the CalibrationError.
std::vector<double> read_vector(const cv::FileStorage& storage, const fs::path& file, const std::string& key) {
  const cv::Mat m = read_matrix(storage, file, key);
  if (m.rows != 1 && m.cols != 1) {
    throw DataError(file, "key '" + key + "' must be a row or column vector, found " + std::to_string(m.rows) + "x" +
                              std::to_string(m.cols));
  }
  return std::vector<double>(m.begin<double>(), m.end<double>());
}

int read_int(const cv::FileStorage& storage, const fs::path& file, const std::string& key) {
  const cv::FileNode node = storage[key];
  if (node.empty() || node.isNone()) throw DataError(file, "missing key '" + key + "'");
  const double value = (node.isInt() || node.isReal()) ? static_cast<double>(node) : NAN;
  if (!(value == std::floor(value)) || std::abs(value) > 1e9) {
    throw DataError(file, "key '" + key + "' must be a whole number");
  }
  return static_cast<int>(value);
}

// The distortion model of camera `index` ("1" or "2") of an OpenCV stereo
// file: the key distortion_model<index>, else distortion_model (both
// cameras), else the OpenCV model the number of coefficients implies.
std::string opencv_distortion_model(const cv::FileStorage& storage, const fs::path& file, const std::string& index,
                                    const std::vector<double>& coefficients) {
  for (const std::string& key : {"distortion_model" + index, std::string("distortion_model")}) {
    const cv::FileNode node = storage[key];
    if (node.empty() || node.isNone()) continue;
    if (!node.isString()) throw DataError(file, "key '" + key + "' must be a model name");
    return canonical_distortion_model(static_cast<std::string>(node), file.string());
  }
  const DistortionModelInfo* model = opencv_model_for_count(coefficients.size());
  if (model == nullptr) {
    invalid(file.string(), "D" + index + " has " + std::to_string(coefficients.size()) +
                               " coefficients; OpenCV's models take 4 or 5 (radial-tangential), 8 "
                               "(rational), 12 (thin-prism) or 14 (tilted), and a 'distortion_model' "
                               "key can name another model (" +
                               describe_distortion_models() + ")");
  }
  return std::string(model->name);
}

// OpenCV 4.6's XML parser dereferences null on some input holding NUL bytes
// (a SEGV found by tests/fuzz/fuzz_calib_opencv,
// corpus/calib_opencv/regress-xml-nul-bytes): a calibration is text, so a NUL
// byte is refused before OpenCV sees the file.
void refuse_nul_bytes(const fs::path& file, const std::string& text) {
  if (text.find('\0') != std::string::npos)
    throw DataError(file, "holds NUL bytes: not a text file (YAML, XML or JSON)");
}

// The same parser dereferences null on a damaged XML declaration too
// ("<?xmli veK1rsion=", corpus/calib_opencv/regress-xml-declaration): a file
// that starts like XML must open with a plain <?xml name="value" ...?>.
void require_plain_xml_declaration(const fs::path& file, const std::string& text) {
  const std::string head = text.substr(0, 256);
  if (head.rfind("<?xml", 0) != 0) return;
  std::size_t i = 5;
  const auto fail = [&] { throw DataError(file, "malformed XML declaration (expected <?xml version=\"1.0\"?>)"); };
  if (head.size() > 5 && !std::isspace(static_cast<unsigned char>(head[5])) && head.compare(5, 2, "?>") != 0) fail();
  for (;;) {
    while (i < head.size() && (head[i] == ' ' || head[i] == '\t' || head[i] == '\r' || head[i] == '\n')) ++i;
    if (head.compare(i, 2, "?>") == 0) return;
    const std::size_t name = i;
    while (i < head.size() && std::isalpha(static_cast<unsigned char>(head[i]))) ++i;
    // Attribute values may be quoted with " or ' (both are XML).
    if (i == name || i + 1 >= head.size() || head[i] != '=' || (head[i + 1] != '"' && head[i + 1] != '\'')) fail();
    const std::size_t close = head.find(head[i + 1], i + 2);
    if (close == std::string::npos) fail();
    i = close + 1;
    if (i < head.size() && head[i] != ' ' && head[i] != '?') fail();
  }
}

// OpenCV reads a file as YAML by its extension or its "%YAML" first line;
// such a file's structure is checked first (core/yaml_structure.h: OpenCV's
// parser hangs on some malformed indentation).
void refuse_malformed_yaml(const fs::path& file, const std::string& text) {
  std::string extension = file.extension().string();
  for (char& c : extension) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (extension == ".yaml" || extension == ".yml" || text.rfind("%YAML", 0) == 0) check_yaml_structure(text, file);
}

cv::FileStorage open_storage(const fs::path& file, int mode) {
  if (mode == cv::FileStorage::READ) {
    // Read once for the three checks that guard OpenCV's parsers.
    const std::string text = read_whole_file(file);
    refuse_nul_bytes(file, text);
    require_plain_xml_declaration(file, text);
    refuse_malformed_yaml(file, text);
  }
  cv::FileStorage storage;
  try {
    storage.open(file.string(), mode);
  } catch (const cv::Exception& e) {
    throw DataError(file, "malformed OpenCV FileStorage file: " + e.msg);
  } catch (const std::exception& e) {  // see open_yaml: OpenCV's parsers leak std exceptions
    throw DataError(file, std::string("malformed OpenCV FileStorage file: ") + e.what());
  }
  if (!storage.isOpened()) {
    throw DataError(file, mode == cv::FileStorage::READ ? "cannot be read as OpenCV FileStorage (YAML, XML or JSON)"
                                                        : "cannot be opened for writing");
  }
  return storage;
}

cv::Mat distortion_row(const CameraModel& camera) { return cv::Mat(camera.distortion, true).reshape(1, 1); }

// Remaps one image or mask with the maps of one camera.
cv::Mat remap_with(const cv::Mat& image, bool is_mask, const cv::Mat& map1, const cv::Mat& map2, const cv::Mat& mask_x,
                   const cv::Mat& mask_y, const cv::Size& size, const std::string& side) {
  if (map1.empty()) invalid("rectification", "maps are empty; call build_rectification first");
  if (image.size() != size) {
    invalid("rectify " + side,
            "image is " + size_text(image.size()) + " but the rectification is for " + size_text(size));
  }
  cv::Mat out;
  if (!is_mask) {
    cv::remap(image, out, map1, map2, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar::all(0));
    return out;
  }
  // Nearest neighbour is not reliable on fixed-point (CV_16SC2 + table)
  // maps, so masks go through float maps, which round to the nearest pixel.
  // Border 0: a rectified pixel with no source pixel is unusable.
  if (mask_x.empty()) {
    cv::Mat map_x, map_y;
    cv::convertMaps(map1, map2, map_x, map_y, CV_32FC1);
    cv::remap(image, out, map_x, map_y, cv::INTER_NEAREST, cv::BORDER_CONSTANT, cv::Scalar::all(0));
  } else {
    cv::remap(image, out, mask_x, mask_y, cv::INTER_NEAREST, cv::BORDER_CONSTANT, cv::Scalar::all(0));
  }
  return out;
}

}  // namespace

// Without a general 4x4 inversion: [R t]^-1 = [R^T, -R^T t].
cv::Matx44d rigid_inverse(const cv::Matx44d& T) {
  const cv::Matx33d Rt = T.get_minor<3, 3>(0, 0).t();
  const cv::Vec3d t(T(0, 3), T(1, 3), T(2, 3));
  const cv::Vec3d ti = -(Rt * t);
  return cv::Matx44d(Rt(0, 0), Rt(0, 1), Rt(0, 2), ti[0],  //
                     Rt(1, 0), Rt(1, 1), Rt(1, 2), ti[1],  //
                     Rt(2, 0), Rt(2, 1), Rt(2, 2), ti[2],  //
                     0.0, 0.0, 0.0, 1.0);
}

// ---------------------------------------------------------------------------
// validate
// ---------------------------------------------------------------------------

void validate(const CameraModel& camera, const std::string& what) {
  if (camera.resolution.width <= 0 || camera.resolution.height <= 0) {
    invalid(what, "resolution " + size_text(camera.resolution) + " must be positive");
  }
  check_intrinsics(camera, what);
  validate_distortion(camera.distortion_model, camera.distortion, what);
  check_pose(camera.T_BS, what, "T_BS");
  if (!std::isfinite(camera.rate_hz) || camera.rate_hz < 0.0) {
    invalid(what, "rate_hz = " + num(camera.rate_hz) + " must be >= 0 (0 = unknown)");
  }
}

void validate(const ImuModel& imu, const std::string& what) {
  const std::pair<const char*, double> noises[] = {{"gyroscope_noise_density", imu.gyroscope_noise_density},
                                                   {"gyroscope_random_walk", imu.gyroscope_random_walk},
                                                   {"accelerometer_noise_density", imu.accelerometer_noise_density},
                                                   {"accelerometer_random_walk", imu.accelerometer_random_walk}};
  for (const auto& [name, value] : noises) {
    if (!std::isfinite(value) || value < 0.0) {
      invalid(what, std::string(name) + " = " + num(value) + " must be finite and >= 0");
    }
  }
  if (!std::isfinite(imu.rate_hz) || imu.rate_hz <= 0.0) {
    invalid(what, "rate_hz = " + num(imu.rate_hz) + " must be > 0");
  }
  check_pose(imu.T_BS, what, "T_BS");
}

void validate(const StereoCalibration& stereo, const std::string& what) {
  validate(stereo.left, what + " (left camera)");
  validate(stereo.right, what + " (right camera)");
  check_rotation(stereo.R, what, "stereo R");
  const cv::Vec3d& T = stereo.T;
  if (!std::isfinite(T[0]) || !std::isfinite(T[1]) || !std::isfinite(T[2])) {
    invalid(what, "stereo T has non-finite values");
  }
  if (cv::norm(T) < 1e-9) invalid(what, "stereo T is zero: the two cameras cannot share a centre");
  // Rectification and matching assume both images have the same size.
  if (stereo.left.resolution != stereo.right.resolution) {
    invalid(what, "left resolution " + size_text(stereo.left.resolution) + " differs from right resolution " +
                      size_text(stereo.right.resolution));
  }
}

// ---------------------------------------------------------------------------
// EuRoC sensor.yaml
// ---------------------------------------------------------------------------

CameraModel read_euroc_camera(const std::filesystem::path& sensor_yaml) {
  const YamlDoc doc = open_yaml(sensor_yaml);
  CameraModel camera;
  camera.T_BS = read_T_BS(doc);
  camera.resolution = read_resolution(doc);
  const std::vector<double> k = read_numbers(doc, "intrinsics", required(doc, "intrinsics"), 4);
  camera.K = cv::Matx33d(k[0], 0.0, k[2], 0.0, k[1], k[3], 0.0, 0.0, 1.0);  // fu fv cu cv
  camera.distortion_model = canonical_distortion_model(read_string(doc, "distortion_model"), sensor_yaml.string());
  camera.distortion = read_numbers(doc, "distortion_coefficients", required(doc, "distortion_coefficients"), 0);
  if (!doc.storage["rate_hz"].empty()) camera.rate_hz = read_number(doc, "rate_hz");
  if (!doc.storage["camera_model"].empty()) {
    const std::string model = read_string(doc, "camera_model");
    if (model != "pinhole") {
      invalid(sensor_yaml.string(), "camera_model '" + model + "' is not supported; only pinhole is");
    }
  }
  validate(camera, sensor_yaml.string());
  return camera;
}

ImuModel read_euroc_imu(const std::filesystem::path& sensor_yaml) {
  const YamlDoc doc = open_yaml(sensor_yaml);
  ImuModel imu;
  imu.T_BS = read_T_BS(doc);
  imu.rate_hz = read_number(doc, "rate_hz");
  imu.gyroscope_noise_density = read_number(doc, "gyroscope_noise_density");
  imu.gyroscope_random_walk = read_number(doc, "gyroscope_random_walk");
  imu.accelerometer_noise_density = read_number(doc, "accelerometer_noise_density");
  imu.accelerometer_random_walk = read_number(doc, "accelerometer_random_walk");
  validate(imu, sensor_yaml.string());
  return imu;
}

// Written without the "%YAML:1.0" line so the file is plain YAML, exactly
// like the EuRoC originals (PyYAML-based tools reject OpenCV's header).
void write_euroc_camera(const std::filesystem::path& sensor_yaml, const CameraModel& camera,
                        const std::string& comment) {
  validate(camera, sensor_yaml.string());  // never write a file the reader refuses
  const cv::Matx33d& K = camera.K;
  const double intrinsics[] = {K(0, 0), K(1, 1), K(0, 2), K(1, 2)};
  std::string text = "# General sensor definitions.\nsensor_type: camera\n";
  text += "comment: " + yaml_quoted(comment) + "\n\n";
  text += "# Sensor extrinsics wrt. the body-frame.\n" + yaml_T_BS(camera.T_BS) + "\n";
  text += "# Camera specific definitions.\n";
  if (camera.rate_hz > 0.0) text += "rate_hz: " + yaml_number(camera.rate_hz) + "\n";
  text += "resolution: [" + std::to_string(camera.resolution.width) + ", " + std::to_string(camera.resolution.height) +
          "]\n";
  text += "camera_model: pinhole\n";
  text += "intrinsics: " + yaml_list(intrinsics, 4) + " #fu, fv, cu, cv\n";
  text += "distortion_model: " + canonical_distortion_model(camera.distortion_model, sensor_yaml.string()) + "\n";
  text += "distortion_coefficients: " + yaml_list(camera.distortion.data(), camera.distortion.size()) + "\n";
  write_whole_file(sensor_yaml, text);
}

void write_euroc_imu(const std::filesystem::path& sensor_yaml, const ImuModel& imu, const std::string& comment) {
  validate(imu, sensor_yaml.string());
  std::string text = "# General sensor definitions.\nsensor_type: imu\n";
  text += "comment: " + yaml_quoted(comment) + "\n\n";
  text += "# Sensor extrinsics wrt. the body-frame.\n" + yaml_T_BS(imu.T_BS);
  text += "rate_hz: " + yaml_number(imu.rate_hz) + "\n\n";
  text += "# inertial sensor noise model parameters (static)\n";
  text += "gyroscope_noise_density: " + yaml_number(imu.gyroscope_noise_density) + "  # [ rad / s / sqrt(Hz) ]\n";
  text += "gyroscope_random_walk: " + yaml_number(imu.gyroscope_random_walk) + "  # [ rad / s^2 / sqrt(Hz) ]\n";
  text +=
      "accelerometer_noise_density: " + yaml_number(imu.accelerometer_noise_density) + "  # [ m / s^2 / sqrt(Hz) ]\n";
  text += "accelerometer_random_walk: " + yaml_number(imu.accelerometer_random_walk) + "  # [ m / s^3 / sqrt(Hz) ]\n";
  write_whole_file(sensor_yaml, text);
}

// p_B = T_BS_left p_left and p_B = T_BS_right p_right, so
// p_right = inv(T_BS_right) * T_BS_left * p_left.
cv::Matx44d right_T_BS(const StereoCalibration& stereo) {
  cv::Matx44d left_to_right = cv::Matx44d::eye();  // x_right = R x_left + T
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) left_to_right(r, c) = stereo.R(r, c);
    left_to_right(r, 3) = stereo.T[r];
  }
  return stereo.left.T_BS * left_to_right.inv();
}

StereoCalibration stereo_from_euroc(const CameraModel& left, const CameraModel& right) {
  validate(left, "EuRoC left camera");
  validate(right, "EuRoC right camera");
  const cv::Matx44d T_right_left = rigid_inverse(right.T_BS) * left.T_BS;
  StereoCalibration stereo;
  stereo.left = left;
  stereo.right = right;
  stereo.R = T_right_left.get_minor<3, 3>(0, 0);
  stereo.T = cv::Vec3d(T_right_left(0, 3), T_right_left(1, 3), T_right_left(2, 3));
  validate(stereo, "EuRoC stereo pair");
  return stereo;
}

// ---------------------------------------------------------------------------
// OpenCV FileStorage stereo calibration
// ---------------------------------------------------------------------------

StereoCalibration read_opencv_stereo(const std::filesystem::path& file) {
  require_file(file);
  const cv::FileStorage storage = open_storage(file, cv::FileStorage::READ);
  StereoCalibration stereo;
  try {
    const cv::Size size(read_int(storage, file, "image_width"), read_int(storage, file, "image_height"));
    stereo.left.resolution = stereo.right.resolution = size;
    stereo.left.K = read_matx33(storage, file, "K1");
    stereo.left.distortion = read_vector(storage, file, "D1");
    stereo.right.K = read_matx33(storage, file, "K2");
    stereo.right.distortion = read_vector(storage, file, "D2");
    stereo.left.distortion_model = opencv_distortion_model(storage, file, "1", stereo.left.distortion);
    stereo.right.distortion_model = opencv_distortion_model(storage, file, "2", stereo.right.distortion);
    stereo.R = read_matx33(storage, file, "R");
    const std::vector<double> T = read_vector(storage, file, "T");
    if (T.size() != 3) throw DataError(file, "key 'T' must hold 3 values");
    stereo.T = cv::Vec3d(T[0], T[1], T[2]);
  } catch (const cv::Exception& e) {
    throw DataError(file, "malformed value: " + e.msg);
  }
  validate(stereo, file.string());
  // Body frame = left camera, so stereo_from_euroc(left, right) gives back R, T.
  const cv::Matx44d T_right_left(stereo.R(0, 0), stereo.R(0, 1), stereo.R(0, 2), stereo.T[0], stereo.R(1, 0),
                                 stereo.R(1, 1), stereo.R(1, 2), stereo.T[1], stereo.R(2, 0), stereo.R(2, 1),
                                 stereo.R(2, 2), stereo.T[2], 0.0, 0.0, 0.0, 1.0);
  stereo.right.T_BS = rigid_inverse(T_right_left);
  return stereo;
}

void write_opencv_stereo(const std::filesystem::path& file, const StereoCalibration& stereo) {
  validate(stereo, file.string());
  cv::FileStorage storage = open_storage(file, cv::FileStorage::WRITE);
  try {
    storage << "image_width" << stereo.left.resolution.width;
    storage << "image_height" << stereo.left.resolution.height;
    storage << "K1" << cv::Mat(stereo.left.K) << "D1" << distortion_row(stereo.left);
    storage << "K2" << cv::Mat(stereo.right.K) << "D2" << distortion_row(stereo.right);
    storage << "R" << cv::Mat(stereo.R) << "T" << cv::Mat(stereo.T);
    // The model by name: 4 coefficients alone would read back as
    // radial-tangential, also for an equidistant lens.
    const std::string left = canonical_distortion_model(stereo.left.distortion_model, file.string());
    const std::string right = canonical_distortion_model(stereo.right.distortion_model, file.string());
    if (left == right) {
      storage << "distortion_model" << left;
    } else {
      storage << "distortion_model1" << left << "distortion_model2" << right;
    }
    storage.release();
  } catch (const cv::Exception& e) {
    throw DataError(file, "writing failed: " + e.msg);
  }
}

// ---------------------------------------------------------------------------
// Rectification
// ---------------------------------------------------------------------------

void rectify_frame(Frame& frame, const Rectification& rect, bool left) {
  const cv::Mat usable = frame.mask.empty() ? cv::Mat(frame.raw16.size(), CV_8UC1, cv::Scalar(255)) : frame.mask;
  auto apply = [&](const cv::Mat& m, bool is_mask) {
    return left ? rect.rectify_left(m, is_mask) : rect.rectify_right(m, is_mask);
  };
  frame.mask = apply(usable, true);
  frame.raw16 = apply(frame.raw16, false);
  frame.img8 = apply(frame.img8, false);
}

Rectification build_rectification(const StereoCalibration& stereo, double alpha) {
  validate(stereo, "stereo calibration");
  if (!(alpha == -1.0 || (alpha >= 0.0 && alpha <= 1.0))) {
    invalid("rectification alpha", num(alpha) + " must be in [0, 1] (or -1 for OpenCV's default)");
  }
  Rectification rect;
  rect.size = stereo.left.resolution;
  rect.alpha = alpha;
  stereo_rectify(stereo, alpha, rect.R1, rect.R2, rect.P1, rect.P2, rect.Q);
  rect.baseline = -rect.P2(0, 3) / rect.P2(0, 0);
  init_undistort_rectify_map(stereo.left, rect.R1, rect.P1, rect.size, CV_16SC2, rect.map1_left, rect.map2_left);
  init_undistort_rectify_map(stereo.right, rect.R2, rect.P2, rect.size, CV_16SC2, rect.map1_right, rect.map2_right);
  cv::convertMaps(rect.map1_left, rect.map2_left, rect.mask_x_left, rect.mask_y_left, CV_32FC1);
  cv::convertMaps(rect.map1_right, rect.map2_right, rect.mask_x_right, rect.mask_y_right, CV_32FC1);
  return rect;
}

cv::Mat Rectification::rectify_left(const cv::Mat& image, bool is_mask) const {
  return remap_with(image, is_mask, map1_left, map2_left, mask_x_left, mask_y_left, size, "left");
}

cv::Mat Rectification::rectify_right(const cv::Mat& image, bool is_mask) const {
  return remap_with(image, is_mask, map1_right, map2_right, mask_x_right, mask_y_right, size, "right");
}

void write_rectification(const std::filesystem::path& file, const Rectification& rect) {
  cv::FileStorage storage = open_storage(file, cv::FileStorage::WRITE);
  try {
    storage << "image_width" << rect.size.width << "image_height" << rect.size.height;
    storage << "alpha" << rect.alpha;
    storage << "R1" << cv::Mat(rect.R1) << "R2" << cv::Mat(rect.R2);
    storage << "P1" << cv::Mat(rect.P1) << "P2" << cv::Mat(rect.P2);
    storage << "Q" << cv::Mat(rect.Q) << "baseline" << rect.baseline;
    storage.release();
  } catch (const cv::Exception& e) {
    throw DataError(file, "writing failed: " + e.msg);
  }
}

}  // namespace firebot
