#include "datasets/asl_dataset.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <opencv2/core/check.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string_view>
#include <system_error>

#include "core/error.h"
#include "core/fault_injection.h"
#include "datasets/png_writer.h"

namespace firebot {
namespace fs = std::filesystem;

namespace {

// ---- text parsing -----------------------------------------------------------

// One data line of a text file with its 1-based line number (for messages).
struct TextLine {
  std::size_t number = 0;
  std::string text;
};

bool is_blank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; }

std::string_view trim(std::string_view s) {
  while (!s.empty() && is_blank(s.front())) s.remove_prefix(1);
  while (!s.empty() && is_blank(s.back())) s.remove_suffix(1);
  return s;
}

// Reads the lines that carry data: '#' comments and blank lines are skipped,
// and '\r' is dropped so files written on Windows read the same.
std::vector<TextLine> read_data_lines(const fs::path& file) {
  std::error_code ec;
  if (!fs::exists(file, ec)) throw DataError(file, "file not found");
  if (!fs::is_regular_file(file, ec)) throw DataError(file, "is not a regular file");
  std::ifstream in(file, std::ios::binary);
  if (!in) throw DataError(file, "cannot open file for reading");
  std::vector<TextLine> lines;
  std::string raw;
  for (std::size_t number = 1; std::getline(in, raw); ++number) {
    // A UTF-8 BOM (spreadsheets write one) is not part of the first line: it
    // made "#timestamp..." a malformed line 1 (tests/bad_inputs). The YAML
    // readers strip it the same way.
    if (number == 1 && raw.rfind("\xEF\xBB\xBF", 0) == 0) raw.erase(0, 3);
    raw.erase(std::remove(raw.begin(), raw.end(), '\r'), raw.end());
    const std::string_view body = trim(raw);
    if (body.empty() || body.front() == '#') continue;
    lines.push_back({number, std::string(body)});
  }
  if (in.bad()) throw DataError(file, "read error");
  return lines;
}

// Splits on `separator`, trimming spaces around each field ("1, 2" works).
std::vector<std::string_view> split_on(std::string_view line, char separator) {
  std::vector<std::string_view> fields;
  while (true) {
    const auto pos = line.find(separator);
    fields.push_back(trim(line.substr(0, pos)));
    if (pos == std::string_view::npos) break;
    line.remove_prefix(pos + 1);
  }
  return fields;
}

// Splits on runs of spaces/tabs (TUM files).
std::vector<std::string_view> split_whitespace(std::string_view line) {
  std::vector<std::string_view> fields;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && is_blank(line[i])) ++i;
    const std::size_t start = i;
    while (i < line.size() && !is_blank(line[i])) ++i;
    if (i > start) fields.push_back(line.substr(start, i - start));
  }
  return fields;
}

// from_chars rejects a leading '+', which some tools write; "+-1" stays invalid.
std::string_view strip_plus(std::string_view s) {
  if (s.size() > 1 && s.front() == '+' && s[1] != '-' && s[1] != '+') s.remove_prefix(1);
  return s;
}

// Full-consumption parses: "12x" or "" fail instead of reading a prefix.
bool parse_int64(std::string_view s, std::int64_t& out) {
  s = strip_plus(s);
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
  return ec == std::errc() && end == s.data() + s.size() && !s.empty();
}

// Only finite values: a NaN in a trajectory or IMU stream is corrupt data.
bool parse_double(std::string_view s, double& out) {
  s = strip_plus(s);
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
  return ec == std::errc() && end == s.data() + s.size() && !s.empty() && std::isfinite(out);
}

[[noreturn]] void throw_malformed(const fs::path& file, const TextLine& line, const std::string& expected) {
  throw DataError(file, line.number, "expected " + expected + ", got '" + line.text + "'");
}

// Enforces strictly increasing timestamps across the lines of one file.
class MonotonicCheck {
 public:
  explicit MonotonicCheck(const fs::path& file) : file_(file) {}
  void check(TimestampNs t, std::size_t line) {
    if (has_previous_ && t <= previous_)
      throw DataError(file_, line,
                      "timestamp " + std::to_string(t) + " is not after previous " + std::to_string(previous_));
    previous_ = t;
    has_previous_ = true;
  }

 private:
  const fs::path& file_;
  TimestampNs previous_ = 0;
  bool has_previous_ = false;
};

// Parses fields[first, first + n) as doubles; false when any is not a number.
bool parse_doubles(const std::vector<std::string_view>& fields, std::size_t first, double* out, std::size_t n) {
  for (std::size_t k = 0; k < n; ++k)
    if (!parse_double(fields[first + k], out[k])) return false;
  return true;
}

// Unit quaternion from w, x, y, z; a zero (or denormal) norm has no rotation.
cv::Vec4d normalised_quaternion(double w, double x, double y, double z, const fs::path& file,
                                const TextLine& line) {
  const double norm = std::sqrt(w * w + x * x + y * y + z * z);
  if (!(norm > 1e-12) || !std::isfinite(norm)) throw DataError(file, line.number, "quaternion has zero norm");
  return {w / norm, x / norm, y / norm, z / norm};
}

// Exact decimal seconds -> ns ("1403636579.763555584" keeps every digit, which
// a double cannot); returns false for forms it does not handle (exponents,
// more than 9 decimals), which then go through llround(t * 1e9).
bool parse_decimal_seconds(std::string_view s, TimestampNs& out) {
  bool negative = false;
  if (!s.empty() && (s.front() == '-' || s.front() == '+')) {
    negative = s.front() == '-';
    s.remove_prefix(1);
  }
  const auto dot = s.find('.');
  const std::string_view whole = s.substr(0, dot);
  std::string frac(dot == std::string_view::npos ? std::string_view() : s.substr(dot + 1));
  if (whole.empty() || frac.size() > 9) return false;
  if (!std::all_of(whole.begin(), whole.end(), [](char c) { return c >= '0' && c <= '9'; })) return false;
  if (!std::all_of(frac.begin(), frac.end(), [](char c) { return c >= '0' && c <= '9'; })) return false;
  frac.resize(9, '0');
  std::int64_t seconds = 0;
  std::int64_t nanos = 0;
  if (!parse_int64(whole, seconds) || !parse_int64(frac, nanos)) return false;
  constexpr std::int64_t kMaxSeconds = std::numeric_limits<std::int64_t>::max() / 1'000'000'000 - 1;
  if (seconds > kMaxSeconds) return false;
  out = seconds * 1'000'000'000 + nanos;
  if (negative) out = -out;
  return true;
}

bool parse_seconds_as_ns(std::string_view s, TimestampNs& out) {
  if (parse_decimal_seconds(s, out)) return true;
  double seconds = 0.0;
  if (!parse_double(s, seconds)) return false;
  const double ns = seconds * 1e9;
  // llround is undefined-ish (FE_INVALID, unspecified value) outside int64.
  if (!(std::fabs(ns) < 9.2e18)) return false;
  out = std::llround(ns);
  return true;
}

// ---- writing helpers --------------------------------------------------------

std::string format_double(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

// Seconds with 9 decimals from integer ns, exact (no double rounding).
std::string format_seconds(TimestampNs t) {
  const bool negative = t < 0;
  const auto magnitude = negative ? 0ULL - static_cast<unsigned long long>(t) : static_cast<unsigned long long>(t);
  char buf[48];
  std::snprintf(buf, sizeof buf, "%s%llu.%09llu", negative ? "-" : "", magnitude / 1'000'000'000ULL,
                magnitude % 1'000'000'000ULL);
  return buf;
}

void create_folder(const fs::path& folder) {
  std::error_code ec;
  fs::create_directories(folder, ec);
  if (ec) throw DataError(folder, "cannot create folder: " + ec.message());
  if (!fs::is_directory(folder, ec)) throw DataError(folder, "cannot create folder: a file is in the way");
}

void open_for_writing(std::ofstream& out, const fs::path& file, const std::string& header) {
  out.open(file, std::ios::binary | std::ios::trunc);
  if (!out) throw DataError(file, "cannot open file for writing");
  out << header << '\n';
  if (!out) throw DataError(file, "write error");
}

void check_stream(const std::ofstream& out, const fs::path& file) {
  if (!out) throw DataError(file, "write error");
}

std::string size_string(const cv::Size& s) { return std::to_string(s.width) + "x" + std::to_string(s.height); }

// |a - b| without signed overflow (timestamps may be anywhere in int64).
std::uint64_t time_distance(TimestampNs a, TimestampNs b) {
  return a >= b ? static_cast<std::uint64_t>(a) - static_cast<std::uint64_t>(b)
                : static_cast<std::uint64_t>(b) - static_cast<std::uint64_t>(a);
}

std::vector<ImageEntry> sorted_by_time(const std::vector<ImageEntry>& entries) {
  std::vector<ImageEntry> copy = entries;
  std::stable_sort(copy.begin(), copy.end(), [](const ImageEntry& a, const ImageEntry& b) { return a.t_ns < b.t_ns; });
  return copy;
}

}  // namespace

// ---- CSV readers ------------------------------------------------------------

std::vector<ImageEntry> read_camera_csv(const fs::path& data_csv) {
  const std::vector<TextLine> lines = read_data_lines(data_csv);  // first: names a missing file
  const fs::path image_folder = fs::absolute(data_csv).parent_path() / "data";
  MonotonicCheck monotonic(data_csv);
  std::vector<ImageEntry> entries;
  for (const TextLine& line : lines) {
    const auto fields = split_on(line.text, ',');
    ImageEntry entry;
    if (fields.size() != 2 || !parse_int64(fields[0], entry.t_ns) || fields[1].empty())
      throw_malformed(data_csv, line, "2 values 'timestamp [ns],filename'");
    monotonic.check(entry.t_ns, line.number);
    entry.file = image_folder / std::string(fields[1]);
    entries.push_back(std::move(entry));
  }
  return entries;
}

namespace {
// A number, or nan / inf as a recorder may write them (the IMU stream drops
// such samples with a warning, which says more than "malformed").
bool parse_number_or_nan(std::string_view field, double& v) {
  const std::string t(trim(field));
  if (t.empty()) return false;
  char* end = nullptr;
  v = std::strtod(t.c_str(), &end);
  return end == t.c_str() + t.size();
}

bool parse_imu_line(const std::string& text, ImuSample& s, bool allow_non_finite) {
  const auto fields = split_on(text, ',');
  double v[6];
  if (fields.size() != 7 || !parse_int64(fields[0], s.t_ns)) return false;
  if (!allow_non_finite && !parse_doubles(fields, 1, v, 6)) return false;
  if (allow_non_finite)
    for (std::size_t i = 0; i < 6; ++i)
      if (!parse_number_or_nan(fields[i + 1], v[i])) return false;
  s.gyro = {v[0], v[1], v[2]};
  s.accel = {v[3], v[4], v[5]};
  return true;
}
}  // namespace

std::vector<ImuSample> read_imu_csv(const fs::path& data_csv) {
  MonotonicCheck monotonic(data_csv);
  std::vector<ImuSample> samples;
  for (const TextLine& line : read_data_lines(data_csv)) {
    ImuSample s;
    if (!parse_imu_line(line.text, s, false))
      throw_malformed(data_csv, line, "7 numbers 't [ns], w_x, w_y, w_z [rad/s], a_x, a_y, a_z [m/s^2]'");
    monotonic.check(s.t_ns, line.number);
    samples.push_back(s);
  }
  return samples;
}

std::vector<ImuSample> read_imu_csv_tolerant(const fs::path& data_csv, std::vector<std::string>& warnings) {
  std::vector<ImuSample> samples;
  std::size_t malformed = 0, first_bad = 0;
  const std::vector<TextLine> lines = read_data_lines(data_csv);
  for (const TextLine& line : lines) {
    ImuSample s;
    if (!parse_imu_line(line.text, s, true)) {
      if (malformed++ == 0) first_bad = line.number;
      continue;
    }
    samples.push_back(s);
  }
  if (malformed == 1 && !lines.empty() && first_bad == lines.back().number)
    warnings.push_back(data_csv.string() + ":" + std::to_string(first_bad) +
                       ": the last line is cut short (an interrupted recording?); the complete records before it are used");
  else if (malformed > 0)
    warnings.push_back(data_csv.string() + ": " + std::to_string(malformed) + " malformed line(s) skipped (first: line " +
                       std::to_string(first_bad) + "; expected 7 numbers 't [ns], w_x, w_y, w_z, a_x, a_y, a_z')");
  return samples;
}

std::vector<BodyState> read_body_groundtruth_asl(const fs::path& data_csv) {
  MonotonicCheck monotonic(data_csv);
  std::vector<BodyState> states;
  for (const TextLine& line : read_data_lines(data_csv)) {
    const auto fields = split_on(line.text, ',');
    BodyState s;
    // Further columns must still be numbers, whether or not they are used.
    std::vector<double> v(fields.size() < 8 ? 0 : fields.size() - 1);
    if (fields.size() < 8 || !parse_int64(fields[0], s.t_ns) || !parse_doubles(fields, 1, v.data(), v.size()))
      throw_malformed(data_csv, line, "at least 8 numbers 't [ns], p_x, p_y, p_z, q_w, q_x, q_y, q_z'");
    monotonic.check(s.t_ns, line.number);
    s.position = {v[0], v[1], v[2]};
    s.quaternion_wxyz = normalised_quaternion(v[3], v[4], v[5], v[6], data_csv, line);
    // EuRoC's 17 columns: then velocity (world), gyro bias, accelerometer bias.
    if (v.size() >= 16) {
      s.velocity = {v[7], v[8], v[9]};
      s.gyro_bias = {v[10], v[11], v[12]};
      s.accel_bias = {v[13], v[14], v[15]};
      s.has_velocity = s.has_bias = true;
    }
    states.push_back(s);
  }
  return states;
}

std::vector<PoseStamped> read_groundtruth_asl(const fs::path& data_csv) {
  std::vector<PoseStamped> poses;
  for (const BodyState& s : read_body_groundtruth_asl(data_csv)) poses.push_back(s.pose());
  return poses;
}

std::vector<PoseStamped> read_groundtruth_tum(const fs::path& tum_file) {
  MonotonicCheck monotonic(tum_file);
  std::vector<PoseStamped> poses;
  for (const TextLine& line : read_data_lines(tum_file)) {
    const auto fields = split_whitespace(line.text);
    PoseStamped p;
    double v[7];
    if (fields.size() != 8 || !parse_seconds_as_ns(fields[0], p.t_ns) || !parse_doubles(fields, 1, v, 7))
      throw_malformed(tum_file, line, "8 numbers 't [s] tx ty tz qx qy qz qw'");
    monotonic.check(p.t_ns, line.number);
    p.position = {v[0], v[1], v[2]};
    // TUM stores the quaternion x y z w; ours is w x y z.
    p.quaternion_wxyz = normalised_quaternion(v[6], v[3], v[4], v[5], tum_file, line);
    poses.push_back(p);
  }
  return poses;
}

// ---- pairing ----------------------------------------------------------------

PairingResult pair_by_timestamp(const std::vector<ImageEntry>& left_in, const std::vector<ImageEntry>& right_in,
                                const PairingOptions& options) {
  // The readers return sorted lists; sorting copies keeps the merge correct
  // for hand-built inputs too.
  const std::vector<ImageEntry> left = sorted_by_time(left_in);
  const std::vector<ImageEntry> right = sorted_by_time(right_in);
  const auto tolerance = static_cast<std::uint64_t>(std::max<TimestampNs>(options.tolerance_ns, 0));
  PairingResult result;
  std::size_t i = 0;
  std::size_t j = 0;
  while (i < left.size() && j < right.size()) {
    const TimestampNs l = left[i].t_ns;
    const TimestampNs r = right[j].t_ns;
    const std::uint64_t d = time_distance(l, r);
    if (d > tolerance) {
      if (r < l) result.unpaired_right.push_back(right[j++]);
      else result.unpaired_left.push_back(left[i++]);
    } else if (j + 1 < right.size() && time_distance(right[j + 1].t_ns, l) < d) {
      // The next right image is nearer to this left one: this right is left over.
      result.unpaired_right.push_back(right[j++]);
    } else if (i + 1 < left.size() && time_distance(left[i + 1].t_ns, r) < d) {
      result.unpaired_left.push_back(left[i++]);
    } else {
      result.pairs.push_back({l, left[i++], right[j++]});
    }
  }
  result.unpaired_left.insert(result.unpaired_left.end(), left.begin() + static_cast<std::ptrdiff_t>(i), left.end());
  result.unpaired_right.insert(result.unpaired_right.end(), right.begin() + static_cast<std::ptrdiff_t>(j),
                               right.end());
  return result;
}

// ---- images -----------------------------------------------------------------

namespace {

// A 3-channel 8-bit PNG whose channels are identical is a gray image saved by
// a tool that always writes RGB; anything else carries colour we cannot use.
bool gray_from_equal_channels(const cv::Mat& bgr, cv::Mat& gray) {
  std::vector<cv::Mat> channels;
  cv::split(bgr, channels);
  if (cv::countNonZero(channels[0] != channels[1]) != 0 || cv::countNonZero(channels[0] != channels[2]) != 0)
    return false;
  gray = channels[0];
  return true;
}

// The PNG signature and IHDR size, read before decoding.
// - imread picks its decoder by content, not by name: a 223-byte file that
//   starts "#?RGBE" (Radiance HDR; found by fuzzing) took 13 s and 1.9 GB.
//   The ASL layout stores PNGs (`firebot import` converts other formats), so
//   any other content is refused here.
// - OpenCV allocates the whole image from the header (up to 2^30 pixels,
//   2 GiB at 16 bits) before it finds that the pixel data is missing, so a
//   60-byte file claiming 30000x30000 cost 1.8 GB. No thermal camera comes
//   near 16384 pixels a side.
void check_png_header(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  unsigned char h[24] = {};
  in.read(reinterpret_cast<char*>(h), sizeof h);
  const std::streamsize got = in.gcount();
  static const unsigned char kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (got == 0) throw DataError(file, "cannot decode image: the file is empty");
  if (got < 8 || std::memcmp(h, kSignature, 8) != 0)
    throw DataError(file, "cannot decode image: not a PNG file (it does not start with PNG's signature)");
  if (got < static_cast<std::streamsize>(sizeof h)) return;  // short: imread says it is corrupt
  if (std::memcmp(h + 12, "IHDR", 4) != 0) return;
  const auto be32 = [&](int at) {
    return (std::uint32_t{h[at]} << 24) | (std::uint32_t{h[at + 1]} << 16) | (std::uint32_t{h[at + 2]} << 8) | h[at + 3];
  };
  constexpr std::uint32_t kMaxSide = 16384;
  const std::uint32_t width = be32(16), height = be32(20);
  if (width > kMaxSide || height > kMaxSide)
    throw DataError(file, "PNG header says " + std::to_string(width) + "x" + std::to_string(height) +
                              " pixels, more than " + std::to_string(kMaxSide) + " a side (corrupt?)");
}

cv::Mat read_image(const fs::path& file) {
  check_png_header(file);
  cv::Mat image;
  try {
    image = cv::imread(file.string(), cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    throw DataError(file, std::string("cannot decode image: ") + e.what());
  }
  if (image.empty()) throw DataError(file, "cannot decode image (corrupt or not a PNG)");
  return image;
}

}  // namespace

Frame load_thermal_png(const fs::path& file, TimestampNs t_ns) {
  std::error_code ec;
  if (!fs::exists(file, ec)) throw DataError(file, "file not found");
  if (!fs::is_regular_file(file, ec)) throw DataError(file, "is not a regular file");
  cv::Mat image = read_image(file);
  if (image.type() == CV_8UC3) {
    cv::Mat gray;
    if (gray_from_equal_channels(image, gray)) image = gray;
  }
  Frame frame;
  frame.t_ns = t_ns;
  if (image.type() == CV_16UC1) {
    frame.raw16 = image;
    frame.source_bit_depth = 16;
  } else if (image.type() == CV_8UC1) {
    image.convertTo(frame.raw16, CV_16U);
    frame.img8 = image;
    frame.source_bit_depth = 8;
  } else {
    throw DataError(file, "unsupported image type " + cv::typeToString(image.type()) +
                              " (expected single-channel 8- or 16-bit)");
  }
  return frame;
}

// ---- AslDataset -------------------------------------------------------------

namespace {

fs::path require_camera_csv(const fs::path& mav0, const std::string& camera) {
  std::error_code ec;
  const fs::path folder = mav0 / camera;
  if (!fs::is_directory(folder, ec)) throw DataError(folder, "camera folder not found");
  const fs::path csv = folder / "data.csv";
  if (!fs::is_regular_file(csv, ec)) throw DataError(csv, "file not found");
  return csv;
}

bool file_exists(const fs::path& file) {
  std::error_code ec;
  return fs::is_regular_file(file, ec);
}

std::optional<StereoCalibration> read_stereo_calibration(const fs::path& mav0) {
  const fs::path left = mav0 / "cam0" / "sensor.yaml";
  const fs::path right = mav0 / "cam1" / "sensor.yaml";
  const bool has_left = file_exists(left);
  const bool has_right = file_exists(right);
  if (!has_left && !has_right) return std::nullopt;
  // Half a calibration is almost certainly a copying mistake; say so.
  if (!has_left) throw DataError(left, "file not found (cam1 has a sensor.yaml)");
  if (!has_right) throw DataError(right, "file not found (cam0 has a sensor.yaml)");
  const CameraModel left_camera = read_euroc_camera(left);
  const CameraModel right_camera = read_euroc_camera(right);
  const std::string what = left.string() + " + " + right.string();
  try {
    StereoCalibration stereo = stereo_from_euroc(left_camera, right_camera);
    validate(stereo, what);
    return stereo;
  } catch (const CalibrationError& e) {
    // Name the files: the pair-level check does not know where the cameras came from.
    const std::string message = e.what();
    if (message.rfind(what, 0) == 0) throw;
    throw CalibrationError(what + ": " + message);
  }
}

}  // namespace

namespace {

cv::Matx33d rotation_of(const cv::Vec4d& q) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  return {1 - 2 * (y * y + z * z), 2 * (x * y - w * z),     2 * (x * z + w * y),
          2 * (x * y + w * z),     1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
          2 * (x * z - w * y),     2 * (y * z + w * x),     1 - 2 * (x * x + y * y)};
}

// Shepperd's method (the largest of the four squares first, for precision); w >= 0.
cv::Vec4d quaternion_of(const cv::Matx33d& R) {
  const double tr = R(0, 0) + R(1, 1) + R(2, 2);
  cv::Vec4d q;
  if (tr > 0) {
    const double s = 2 * std::sqrt(tr + 1.0);
    q = {0.25 * s, (R(2, 1) - R(1, 2)) / s, (R(0, 2) - R(2, 0)) / s, (R(1, 0) - R(0, 1)) / s};
  } else if (R(0, 0) > R(1, 1) && R(0, 0) > R(2, 2)) {
    const double s = 2 * std::sqrt(1.0 + R(0, 0) - R(1, 1) - R(2, 2));
    q = {(R(2, 1) - R(1, 2)) / s, 0.25 * s, (R(0, 1) + R(1, 0)) / s, (R(0, 2) + R(2, 0)) / s};
  } else if (R(1, 1) > R(2, 2)) {
    const double s = 2 * std::sqrt(1.0 + R(1, 1) - R(0, 0) - R(2, 2));
    q = {(R(0, 2) - R(2, 0)) / s, (R(0, 1) + R(1, 0)) / s, 0.25 * s, (R(1, 2) + R(2, 1)) / s};
  } else {
    const double s = 2 * std::sqrt(1.0 + R(2, 2) - R(0, 0) - R(1, 1));
    q = {(R(1, 0) - R(0, 1)) / s, (R(0, 2) + R(2, 0)) / s, (R(1, 2) + R(2, 1)) / s, 0.25 * s};
  }
  if (q[0] < 0) q = -q;
  return q / cv::norm(q);
}

// The inverse of a rigid transform: [R^T, -R^T t].
cv::Matx44d inverse_rigid(const cv::Matx44d& T) {
  cv::Matx44d inv = cv::Matx44d::eye();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) inv(r, c) = T(c, r);
  for (int r = 0; r < 3; ++r) inv(r, 3) = -(inv(r, 0) * T(0, 3) + inv(r, 1) * T(1, 3) + inv(r, 2) * T(2, 3));
  return inv;
}

}  // namespace

PoseStamped compose(const PoseStamped& pose, const cv::Matx44d& T) {
  const cv::Matx33d R_wp = rotation_of(pose.quaternion_wxyz);
  const cv::Matx33d R_ps = T.get_minor<3, 3>(0, 0);
  PoseStamped out;
  out.t_ns = pose.t_ns;
  out.position = pose.position + R_wp * cv::Vec3d(T(0, 3), T(1, 3), T(2, 3));
  out.quaternion_wxyz = quaternion_of(R_wp * R_ps);
  return out;
}

cv::Matx44d read_cam0_T_BS(const fs::path& root) {
  const fs::path yaml = root / "mav0" / "cam0" / "sensor.yaml";
  return file_exists(yaml) ? read_euroc_camera(yaml).T_BS : cv::Matx44d::eye();
}

SequenceGroundTruth read_sequence_groundtruth(const fs::path& root, const cv::Matx44d& T_BS_cam0) {
  SequenceGroundTruth truth;
  const fs::path asl = root / "mav0" / "state_groundtruth_estimate0" / "data.csv";
  const fs::path tum = root / "groundtruth.tum";
  if (file_exists(asl)) {
    truth.body = read_body_groundtruth_asl(asl);
    truth.body_file = asl;
  }
  if (file_exists(tum)) {
    truth.camera = read_groundtruth_tum(tum);
    truth.camera_file = tum;
  }
  // Each frame from its own file when there is one: no interpolation, no
  // extrinsics in between. Only a missing one is derived from the other.
  if (truth.camera_file.empty() && !truth.body_file.empty()) {
    for (const BodyState& s : truth.body) truth.camera.push_back(compose(s.pose(), T_BS_cam0));
    truth.camera_file = asl;
    truth.camera_derived = true;
  }
  if (truth.body_file.empty() && !truth.camera_file.empty()) {
    const cv::Matx44d T_cam0_body = inverse_rigid(T_BS_cam0);
    for (const PoseStamped& p : truth.camera) {
      const PoseStamped b = compose(p, T_cam0_body);
      BodyState s;
      s.t_ns = b.t_ns;
      s.position = b.position;
      s.quaternion_wxyz = b.quaternion_wxyz;
      truth.body.push_back(s);
    }
    truth.body_file = tum;
    truth.body_derived = true;
  }
  return truth;
}

AslDataset::AslDataset(const fs::path& root, const PairingOptions& pairing) : root_(root) {
  std::error_code ec;
  if (!fs::is_directory(root, ec)) throw DataError(root, "sequence folder not found");
  const fs::path mav0 = root / "mav0";
  const fs::path left_csv = require_camera_csv(mav0, "cam0");
  const fs::path right_csv = require_camera_csv(mav0, "cam1");
  pairing_ = pair_by_timestamp(read_camera_csv(left_csv), read_camera_csv(right_csv), pairing);
  calibration_ = read_stereo_calibration(mav0);

  const fs::path imu_csv = mav0 / "imu0" / "data.csv";
  // The IMU is optional for most commands: a damaged IMU file is reported
  // (imu_warnings(), imu_error()) and only refused by what needs the IMU.
  try {
    std::error_code exists_error;
    if (fs::exists(imu_csv, exists_error)) imu_ = read_imu_csv_tolerant(imu_csv, imu_warnings_);
  } catch (const std::exception& e) {
    imu_error_ = e.what();
  }
  const fs::path imu_yaml = mav0 / "imu0" / "sensor.yaml";
  try {
    if (file_exists(imu_yaml)) imu_model_ = read_euroc_imu(imu_yaml);
  } catch (const std::exception& e) {
    if (imu_error_.empty()) imu_error_ = e.what();
  }

  const cv::Matx44d T_BS_cam0 = calibration_ ? calibration_->left.T_BS : cv::Matx44d::eye();
  SequenceGroundTruth truth = read_sequence_groundtruth(root, T_BS_cam0);
  groundtruth_.camera = std::move(truth.camera);
  groundtruth_.body = std::move(truth.body);
}

std::vector<std::size_t> AslDataset::select(const FrameSelection& selection) const {
  if (selection.stride == 0) throw ConfigError("frame selection: stride must be >= 1, got 0");
  const std::size_t available = pairs().size();
  // Named here, not as "first pair 0 is beyond the end": a sequence without
  // a single pair is the data's problem (tests/bad_inputs: empty data.csv,
  // no common timestamps), and the message must name the sequence.
  if (available == 0)
    throw DataError(root_, "no stereo pairs: " + std::to_string(pairing_.unpaired_left.size()) + " left and " +
                               std::to_string(pairing_.unpaired_right.size()) +
                               " right images in mav0/cam0|cam1/data.csv, none within the pairing tolerance of the other");
  if (selection.first >= available)
    throw ConfigError("frame selection: first pair " + std::to_string(selection.first) +
                      " is beyond the end of the sequence (" + std::to_string(available) + " pairs available)");
  std::vector<std::size_t> indices;
  for (std::size_t i = selection.first; i < available; i += selection.stride) {
    if (selection.count && indices.size() >= *selection.count) break;
    if (!faults::at(faults::Kind::Drop, i)) indices.push_back(i);
    if (available - i <= selection.stride) break;  // i + stride would pass the end (no overflow)
  }
  return indices;
}

namespace {

void check_same_size(const Frame& left, const Frame& right, const StereoEntry& entry) {
  if (left.raw16.size() == right.raw16.size()) return;
  throw DataError(entry.left.file, "size " + size_string(left.raw16.size()) + " differs from the right image " +
                                       entry.right.file.string() + " size " + size_string(right.raw16.size()));
}

void check_calibrated_size(const Frame& frame, const fs::path& file, const CameraModel& camera) {
  if (frame.raw16.size() == camera.resolution) return;
  throw DataError(file, "image size " + size_string(frame.raw16.size()) + " does not match the calibration size " +
                            size_string(camera.resolution));
}

std::string depth_string(int bits) { return std::to_string(bits) + "-bit"; }

}  // namespace

StereoFrame AslDataset::load_pair(std::size_t index) const {
  if (index >= pairs().size())
    throw ConfigError("pair index " + std::to_string(index) + " is out of range (" + std::to_string(pairs().size()) +
                      " pairs)");
  const StereoEntry& entry = pairs()[index];
  StereoFrame stereo;
  stereo.t_ns = entry.t_ns;
  stereo.index = index;
  // An injected frozen frame repeats the images of the pair before, with
  // this pair's timestamps (core/fault_injection.h).
  const StereoEntry& images = index > 0 && faults::at(faults::Kind::Frozen, index) ? pairs()[index - 1] : entry;
  stereo.left = load_thermal_png(images.left.file, entry.left.t_ns);
  stereo.right = load_thermal_png(images.right.file, entry.right.t_ns);
  check_same_size(stereo.left, stereo.right, entry);
  if (calibration_) {
    check_calibrated_size(stereo.left, entry.left.file, calibration_->left);
    check_calibrated_size(stereo.right, entry.right.file, calibration_->right);
  }
  if (stereo.right.source_bit_depth != stereo.left.source_bit_depth)
    throw DataError(entry.right.file, "is " + depth_string(stereo.right.source_bit_depth) +
                                          " but the left image " + entry.left.file.string() + " is " +
                                          depth_string(stereo.left.source_bit_depth));
  // The first pair that loads fixes the depth: the AGC and plugins are set up
  // for one depth, and a mixed sequence means frames from different cameras.
  std::lock_guard<std::mutex> lock(depth_mutex_);
  if (sequence_bit_depth_ == 0) sequence_bit_depth_ = stereo.left.source_bit_depth;
  if (stereo.left.source_bit_depth != sequence_bit_depth_)
    throw DataError(entry.left.file, "is " + depth_string(stereo.left.source_bit_depth) + " but the sequence is " +
                                         depth_string(sequence_bit_depth_));
  faults::on_pair_loaded(stereo);
  return stereo;
}

// ---- PrefetchingReader ------------------------------------------------------

PrefetchingReader::PrefetchingReader(const AslDataset& dataset, std::vector<std::size_t> indices,
                                     std::size_t prefetch)
    : dataset_(dataset), indices_(std::move(indices)), prefetch_(std::max<std::size_t>(prefetch, 1)) {
  // Started last: every member the worker reads is initialised by now.
  thread_ = std::thread(&PrefetchingReader::worker, this);
}

PrefetchingReader::~PrefetchingReader() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void PrefetchingReader::worker() {
  for (std::size_t position = 0; position < indices_.size(); ++position) {
    {
      std::unique_lock<std::mutex> lock(mutex_);
      cv_.wait(lock, [this] { return stop_ || ready_.size() < prefetch_; });
      if (stop_) return;
    }
    // Loaded without the lock so the consumer can take finished slots meanwhile.
    Slot slot;
    try {
      slot.frame = dataset_.load_pair(indices_[position]);
    } catch (...) {
      slot.error = std::current_exception();
    }
    const bool failed = static_cast<bool>(slot.error);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (stop_) return;
      ready_.push_back(std::move(slot));
    }
    cv_.notify_all();
    if (failed) return;  // later pairs are not loaded: the consumer stops at the error
  }
}

std::optional<StereoFrame> PrefetchingReader::next() {
  if (consumed_ >= indices_.size()) return std::nullopt;
  std::unique_lock<std::mutex> lock(mutex_);
  cv_.wait(lock, [this] { return !ready_.empty(); });
  // An error slot stays at the front, so calling next() again rethrows it
  // instead of waiting for a worker that has stopped.
  if (ready_.front().error) std::rethrow_exception(ready_.front().error);
  Slot slot = std::move(ready_.front());
  ready_.pop_front();
  lock.unlock();
  cv_.notify_all();
  ++consumed_;
  return std::move(slot.frame);
}

// ---- AslWriter --------------------------------------------------------------

struct AslWriter::Impl {
  fs::path root;
  fs::path mav0;
  fs::path camera_csv[2];
  std::ofstream camera_out[2];
  std::optional<TimestampNs> last_image_t[2];
  fs::path imu_csv;
  std::ofstream imu_out;
  std::optional<TimestampNs> last_imu_t;

  explicit Impl(const fs::path& root_folder) : root(root_folder), mav0(root_folder / "mav0") {}
};

namespace {

constexpr const char* kImuHeader =
    "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
    "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]";
constexpr const char* kGroundtruthHeader =
    "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], q_RS_z []";

void check_increasing(std::optional<TimestampNs>& last, TimestampNs t, const fs::path& file) {
  if (last && t <= *last)
    throw DataError(file, "timestamp " + std::to_string(t) + " is not after previous " + std::to_string(*last) +
                              " (add samples in time order)");
  last = t;
}

void write_groundtruth_asl(const fs::path& file, const std::vector<PoseStamped>& poses) {
  std::ofstream out;
  open_for_writing(out, file, kGroundtruthHeader);
  for (const PoseStamped& p : poses) {
    out << p.t_ns;
    for (int k = 0; k < 3; ++k) out << ',' << format_double(p.position[k]);
    for (int k = 0; k < 4; ++k) out << ',' << format_double(p.quaternion_wxyz[k]);
    out << '\n';
  }
  out.close();
  check_stream(out, file);
}

constexpr const char* kBodyStateColumns =
    ", v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], b_w_RS_S_x [rad s^-1], b_w_RS_S_y [rad s^-1], "
    "b_w_RS_S_z [rad s^-1], b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], b_a_RS_S_z [m s^-2]";

// EuRoC's 17 columns, or the 8 pose columns when any state lacks velocity or bias.
void write_body_groundtruth_asl(const fs::path& file, const std::vector<BodyState>& states) {
  const bool full = std::all_of(states.begin(), states.end(),
                                [](const BodyState& s) { return s.has_velocity && s.has_bias; });
  std::ofstream out;
  open_for_writing(out, file, std::string(kGroundtruthHeader) + (full ? kBodyStateColumns : ""));
  for (const BodyState& s : states) {
    out << s.t_ns;
    for (int k = 0; k < 3; ++k) out << ',' << format_double(s.position[k]);
    for (int k = 0; k < 4; ++k) out << ',' << format_double(s.quaternion_wxyz[k]);
    if (full)
      for (const cv::Vec3d* v : {&s.velocity, &s.gyro_bias, &s.accel_bias})
        for (int k = 0; k < 3; ++k) out << ',' << format_double((*v)[k]);
    out << '\n';
  }
  out.close();
  check_stream(out, file);
}

void write_groundtruth_tum(const fs::path& file, const std::vector<PoseStamped>& poses) {
  std::ofstream out;
  open_for_writing(out, file, "# timestamp[s] tx ty tz qx qy qz qw");
  for (const PoseStamped& p : poses) {
    const cv::Vec4d& q = p.quaternion_wxyz;
    out << format_seconds(p.t_ns);
    for (int k = 0; k < 3; ++k) out << ' ' << format_double(p.position[k]);
    out << ' ' << format_double(q[1]) << ' ' << format_double(q[2]) << ' ' << format_double(q[3]) << ' '
        << format_double(q[0]) << '\n';
  }
  out.close();
  check_stream(out, file);
}

}  // namespace

AslWriter::AslWriter(const fs::path& root) : impl_(std::make_unique<Impl>(root)) {
  for (int cam = 0; cam < 2; ++cam) {
    const fs::path folder = impl_->mav0 / ("cam" + std::to_string(cam));
    create_folder(folder / "data");
    impl_->camera_csv[cam] = folder / "data.csv";
    open_for_writing(impl_->camera_out[cam], impl_->camera_csv[cam], "#timestamp [ns],filename");
  }
  impl_->imu_csv = impl_->mav0 / "imu0" / "data.csv";
}

AslWriter::~AslWriter() = default;  // the ofstreams close themselves; a destructor must not throw

void AslWriter::add_image(int camera, TimestampNs t_ns, const cv::Mat& image) {
  if (camera != 0 && camera != 1)
    throw ConfigError("AslWriter::add_image: camera must be 0 or 1, got " + std::to_string(camera));
  if (image.empty() || (image.type() != CV_8UC1 && image.type() != CV_16UC1))
    throw ConfigError("AslWriter::add_image: image must be a non-empty CV_8UC1 or CV_16UC1, got " +
                      (image.empty() ? std::string("an empty image") : cv::typeToString(image.type())));
  check_increasing(impl_->last_image_t[camera], t_ns, impl_->camera_csv[camera]);
  const std::string name = std::to_string(t_ns) + ".png";
  const fs::path file = impl_->camera_csv[camera].parent_path() / "data" / name;
  write_png(file, image);  // ~10x faster than cv::imwrite for sensor images (png_writer.h)
  impl_->camera_out[camera] << t_ns << ',' << name << '\n';
  check_stream(impl_->camera_out[camera], impl_->camera_csv[camera]);
}

void AslWriter::add_imu(const ImuSample& sample) {
  if (!impl_->imu_out.is_open()) {
    // Opened on first use: a sequence without IMU has no imu0 folder.
    create_folder(impl_->imu_csv.parent_path());
    open_for_writing(impl_->imu_out, impl_->imu_csv, kImuHeader);
  }
  check_increasing(impl_->last_imu_t, sample.t_ns, impl_->imu_csv);
  std::ofstream& out = impl_->imu_out;
  out << sample.t_ns;
  for (int k = 0; k < 3; ++k) out << ',' << format_double(sample.gyro[k]);
  for (int k = 0; k < 3; ++k) out << ',' << format_double(sample.accel[k]);
  out << '\n';
  check_stream(out, impl_->imu_csv);
}

void AslWriter::write_calibration(const StereoCalibration& stereo) {
  // EuRoC stores only each camera's T_BS; R, T are kept by deriving the right
  // camera's pose from the left one.
  CameraModel right = stereo.right;
  right.T_BS = right_T_BS(stereo);
  write_euroc_camera(impl_->mav0 / "cam0" / "sensor.yaml", stereo.left, "left camera, written by firebot");
  write_euroc_camera(impl_->mav0 / "cam1" / "sensor.yaml", right, "right camera, written by firebot");
}

void AslWriter::write_imu_model(const ImuModel& imu) {
  const fs::path folder = impl_->mav0 / "imu0";
  create_folder(folder);
  write_euroc_imu(folder / "sensor.yaml", imu, "IMU, written by firebot");
}

void AslWriter::write_groundtruth(const std::vector<PoseStamped>& poses) {
  const fs::path folder = impl_->mav0 / "state_groundtruth_estimate0";
  const fs::path asl = folder / "data.csv";
  std::optional<TimestampNs> last;
  for (const PoseStamped& p : poses) check_increasing(last, p.t_ns, asl);
  create_folder(folder);
  write_groundtruth_asl(asl, poses);
  write_groundtruth_tum(impl_->root / "groundtruth.tum", poses);
}

void AslWriter::write_camera_groundtruth(const std::vector<PoseStamped>& poses) {
  const fs::path tum = impl_->root / "groundtruth.tum";
  std::optional<TimestampNs> last;
  for (const PoseStamped& p : poses) check_increasing(last, p.t_ns, tum);
  write_groundtruth_tum(tum, poses);
}

void AslWriter::write_body_groundtruth(const std::vector<BodyState>& states) {
  const fs::path folder = impl_->mav0 / "state_groundtruth_estimate0";
  const fs::path asl = folder / "data.csv";
  std::optional<TimestampNs> last;
  for (const BodyState& s : states) check_increasing(last, s.t_ns, asl);
  create_folder(folder);
  write_body_groundtruth_asl(asl, states);
}

void AslWriter::flush() {
  for (int cam = 0; cam < 2; ++cam) {
    impl_->camera_out[cam].flush();
    check_stream(impl_->camera_out[cam], impl_->camera_csv[cam]);
  }
  if (impl_->imu_out.is_open()) {
    impl_->imu_out.flush();
    check_stream(impl_->imu_out, impl_->imu_csv);
  }
}

}  // namespace firebot
