#include "slam/trajectory.h"

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <string_view>

#include "core/error.h"

namespace fs = std::filesystem;

namespace firebot::slam {
namespace {

constexpr double kNsThreshold = 1e12;  // a TUM time above this is in nanoseconds (see the header)
constexpr double kMinQuaternionNorm = 1e-9;

std::vector<std::string_view> split(std::string_view text, bool on_comma) {
  std::vector<std::string_view> fields;
  if (on_comma) {
    std::size_t start = 0;
    for (;;) {
      const std::size_t end = text.find(',', start);
      std::string_view f = text.substr(start, end == std::string_view::npos ? std::string_view::npos : end - start);
      while (!f.empty() && std::isspace(static_cast<unsigned char>(f.front()))) f.remove_prefix(1);
      while (!f.empty() && std::isspace(static_cast<unsigned char>(f.back()))) f.remove_suffix(1);
      fields.push_back(f);
      if (end == std::string_view::npos) break;
      start = end + 1;
    }
    return fields;
  }
  std::size_t i = 0;
  while (i < text.size()) {
    while (i < text.size() && std::isspace(static_cast<unsigned char>(text[i]))) ++i;
    const std::size_t start = i;
    while (i < text.size() && !std::isspace(static_cast<unsigned char>(text[i]))) ++i;
    if (i > start) fields.push_back(text.substr(start, i - start));
  }
  return fields;
}

// A finite double spanning the whole field.
bool parse_double(std::string_view field, double& value) {
  if (field.empty()) return false;
  const std::string s(field);
  char* end = nullptr;
  value = std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size() && std::isfinite(value);
}

bool parse_int64(std::string_view field, TimestampNs& value) {
  if (field.empty()) return false;
  const std::string s(field);
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(s.c_str(), &end, 10);
  if (errno != 0 || end != s.c_str() + s.size()) return false;
  value = v;
  return true;
}

// Plain decimal seconds "[-]digits[.digits]" to ns without going through a
// double (which keeps only ~16 digits: not enough for Unix times in ns).
// Digits beyond the 9th decimal round half up.
bool parse_decimal_seconds(std::string_view field, TimestampNs& ns) {
  bool negative = false;
  if (!field.empty() && (field.front() == '-' || field.front() == '+')) {
    negative = field.front() == '-';
    field.remove_prefix(1);
  }
  const std::size_t dot = field.find('.');
  const std::string_view whole = field.substr(0, dot);
  const std::string_view fraction = dot == std::string_view::npos ? std::string_view() : field.substr(dot + 1);
  if (whole.empty() && fraction.empty()) return false;
  if (whole.size() > 10) return false;  // beyond int64 nanoseconds
  long long seconds = 0, frac_ns = 0;
  for (char c : whole) {
    if (!std::isdigit(static_cast<unsigned char>(c))) return false;
    seconds = seconds * 10 + (c - '0');
  }
  for (std::size_t k = 0; k < fraction.size(); ++k) {
    const char c = fraction[k];
    if (!std::isdigit(static_cast<unsigned char>(c))) return false;
    if (k < 9) frac_ns = frac_ns * 10 + (c - '0');
    if (k == 9 && c >= '5') frac_ns += 1;
  }
  for (std::size_t k = fraction.size(); k < 9; ++k) frac_ns *= 10;
  if (seconds > std::numeric_limits<TimestampNs>::max() / 1'000'000'000 - 1) return false;
  ns = seconds * 1'000'000'000 + frac_ns;
  if (negative) ns = -ns;
  return true;
}

// A time field of a TUM file in seconds or (when `nanoseconds`) ns; also
// accepts exponent notation through a double.
bool parse_tum_time(std::string_view field, bool nanoseconds, TimestampNs& ns) {
  if (nanoseconds) {
    if (parse_int64(field, ns)) return true;
    double v = 0;
    if (!parse_double(field, v) || std::abs(v) > 9.2e18) return false;
    ns = std::llround(v);
    return true;
  }
  if (parse_decimal_seconds(field, ns)) return true;
  double v = 0;
  if (!parse_double(field, v) || std::abs(v) > 9.2e9) return false;
  ns = std::llround(v * 1e9);
  return true;
}

struct Line {
  std::size_t number = 0;  // 1-based
  std::string text;
};

std::vector<Line> data_lines(const fs::path& file) {
  std::error_code ec;
  if (fs::is_directory(file, ec)) throw DataError(file, "is a folder, not a trajectory file");
  std::ifstream in(file);
  if (!in) throw DataError(file, "cannot open the trajectory");
  std::vector<Line> lines;
  std::string text;
  for (std::size_t number = 1; std::getline(in, text); ++number) {
    if (!text.empty() && text.back() == '\r') text.pop_back();
    const std::size_t first = text.find_first_not_of(" \t");
    if (first == std::string::npos || text[first] == '#') continue;
    lines.push_back({number, text});
  }
  if (in.bad()) throw DataError(file, "read error");
  return lines;
}

Eigen::Quaterniond normalised(double w, double x, double y, double z, const fs::path& file, std::size_t line) {
  Eigen::Quaterniond q(w, x, y, z);
  if (q.norm() < kMinQuaternionNorm) throw DataError(file, line, "quaternion of norm ~0");
  q.normalize();
  return q;
}

bool parse_numbers(const std::vector<std::string_view>& fields, std::size_t first, double* out, std::size_t n) {
  for (std::size_t k = 0; k < n; ++k)
    if (!parse_double(fields[first + k], out[k])) return false;
  return true;
}

StampedPose parse_asl(const Line& line, const fs::path& file) {
  const auto fields = split(line.text, true);
  StampedPose p;
  double v[7];
  if (fields.size() < 8 || !parse_int64(fields[0], p.t_ns) || !parse_numbers(fields, 1, v, 7))
    throw DataError(file, line.number,
                    "expected at least 8 finite numbers 't [ns], px, py, pz, qw, qx, qy, qz' (ASL ground truth)");
  p.position = {v[0], v[1], v[2]};
  p.orientation = normalised(v[3], v[4], v[5], v[6], file, line.number);
  return p;
}

StampedPose parse_tum(const Line& line, bool nanoseconds, const fs::path& file) {
  const auto fields = split(line.text, false);
  StampedPose p;
  double v[7];
  if (fields.size() != 8 || !parse_tum_time(fields[0], nanoseconds, p.t_ns) || !parse_numbers(fields, 1, v, 7))
    throw DataError(file, line.number, "expected 8 finite numbers 't tx ty tz qx qy qz qw' (TUM)");
  p.position = {v[0], v[1], v[2]};
  p.orientation = normalised(v[6], v[3], v[4], v[5], file, line.number);  // TUM: x y z w
  return p;
}

// Whether the TUM file's time column is in ns, from its first data line.
bool tum_time_in_ns(const Line& first) {
  const auto fields = split(first.text, false);
  double t = 0;
  return !fields.empty() && parse_double(fields[0], t) && std::abs(t) > kNsThreshold;
}

// t in seconds with exactly 9 decimals, from integer ns.
std::string format_seconds(TimestampNs t) {
  const bool negative = t < 0;
  const unsigned long long a = negative ? 0ULL - static_cast<unsigned long long>(t) : static_cast<unsigned long long>(t);
  char buffer[48];
  std::snprintf(buffer, sizeof buffer, "%s%llu.%09llu", negative ? "-" : "", a / 1'000'000'000ULL,
                a % 1'000'000'000ULL);
  return buffer;
}

std::string format_double(double v) {
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%.17g", v);
  return buffer;
}

}  // namespace

std::string tum_text(const std::vector<StampedPose>& poses) {
  std::ostringstream out;
  out << "# timestamp[s] tx ty tz qx qy qz qw\n";
  for (const StampedPose& p : poses) {
    const Eigen::Quaterniond& q = p.orientation;
    out << format_seconds(p.t_ns);
    for (int k = 0; k < 3; ++k) out << ' ' << format_double(p.position[k]);
    out << ' ' << format_double(q.x()) << ' ' << format_double(q.y()) << ' ' << format_double(q.z()) << ' '
        << format_double(q.w()) << '\n';
  }
  return out.str();
}

void write_tum(const fs::path& file, const std::vector<StampedPose>& poses) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  if (!out) throw DataError(file, "cannot open the trajectory for writing");
  out << tum_text(poses);
  out.close();
  if (!out) throw DataError(file, "write error");
}

std::vector<StampedPose> read_trajectory(const fs::path& file) {
  const std::vector<Line> lines = data_lines(file);
  if (lines.empty()) throw DataError(file, "no pose in the trajectory (only comments or blank lines)");
  const bool asl = lines.front().text.find(',') != std::string::npos;
  const bool nanoseconds = !asl && tum_time_in_ns(lines.front());
  std::vector<StampedPose> poses;
  poses.reserve(lines.size());
  for (const Line& line : lines) {
    StampedPose p = asl ? parse_asl(line, file) : parse_tum(line, nanoseconds, file);
    if (!poses.empty() && p.t_ns <= poses.back().t_ns)
      throw DataError(file, line.number,
                      "timestamp " + std::to_string(p.t_ns) + " ns does not increase (previous " +
                          std::to_string(poses.back().t_ns) + " ns)");
    poses.push_back(p);
  }
  return poses;
}

}  // namespace firebot::slam
