#include "calib/imu_log.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <iterator>

#include "core/error.h"

namespace firebot::calib {
namespace fs = std::filesystem;
namespace {

std::string read_whole(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw DataError(file, "cannot open file");
  std::string text;
  in.seekg(0, std::ios::end);
  text.resize(static_cast<std::size_t>(in.tellg()));
  in.seekg(0);
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  if (!in) throw DataError(file, "read error");
  return text;
}

const char* skip_spaces(const char* p, const char* end) {
  while (p < end && (*p == ' ' || *p == '\t')) ++p;
  return p;
}

// One field and the separator after it; false when it is not a number.
template <typename T>
bool parse_field(const char*& p, const char* end, T& value, bool last) {
  p = skip_spaces(p, end);
  const auto [next, ec] = std::from_chars(p, end, value);
  if (ec != std::errc() || next == p) return false;
  p = skip_spaces(next, end);
  if (last) return p == end;
  if (p == end || *p != ',') return false;
  ++p;
  return true;
}

// Counts of skipped lines of one kind, reported once.
struct SkipCount {
  std::size_t count = 0, first_line = 0;
  void add(std::size_t line) {
    if (count++ == 0) first_line = line;
  }
};

}  // namespace

double ImuLog::duration_s() const { return t_ns.size() < 2 ? 0.0 : ns_to_seconds(t_ns.back() - t_ns.front()); }

double ImuLog::rate_hz() const {
  if (t_ns.size() < 2) return 0.0;
  std::vector<TimestampNs> dt;
  // A sample of the intervals is enough for the median of millions.
  const std::size_t step = std::max<std::size_t>(1, t_ns.size() / 10000);
  for (std::size_t i = step; i < t_ns.size(); i += step) dt.push_back(t_ns[i] - t_ns[i - 1]);
  std::nth_element(dt.begin(), dt.begin() + static_cast<std::ptrdiff_t>(dt.size() / 2), dt.end());
  return 1e9 / static_cast<double>(dt[dt.size() / 2]);
}

const std::array<std::string, 6>& channel_names() {
  static const std::array<std::string, 6> names = {"gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z"};
  return names;
}

fs::path locate_imu_csv(const fs::path& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw DataError(path, "no such file or folder");
  if (!fs::is_directory(path, ec)) return path;
  for (const fs::path& candidate : {path / "mav0" / "imu0" / "data.csv", path / "imu0" / "data.csv", path / "data.csv"})
    if (fs::is_regular_file(candidate, ec)) return candidate;
  throw DataError(path, "no IMU in this folder (expected mav0/imu0/data.csv, imu0/data.csv or data.csv)");
}

ImuLog read_imu_log(const fs::path& path) {
  ImuLog log;
  log.file = locate_imu_csv(path);
  const std::string text = read_whole(log.file);
  const std::size_t expected = static_cast<std::size_t>(std::count(text.begin(), text.end(), '\n')) + 1;
  log.t_ns.reserve(expected);
  for (auto& c : log.channels) c.reserve(expected);
  SkipCount non_finite;
  const char* p = text.data();
  const char* const end = p + text.size();
  for (std::size_t line = 1; p < end; ++line) {
    const char* eol = std::find(p, end, '\n');
    const char* line_end = eol > p && eol[-1] == '\r' ? eol - 1 : eol;
    const char* q = skip_spaces(p, line_end);
    const char* const line_start = p;
    p = eol == end ? end : eol + 1;
    if (q == line_end || *q == '#') continue;  // blank line or header
    TimestampNs t = 0;
    double v[6];
    bool ok = parse_field(q, line_end, t, false);
    for (int i = 0; ok && i < 6; ++i) ok = parse_field(q, line_end, v[i], i == 5);
    if (!ok)
      throw DataError(log.file, line,
                      "expected 7 numbers 't [ns], w_x, w_y, w_z [rad/s], a_x, a_y, a_z [m/s^2]', got '" +
                          std::string(line_start, std::min<std::size_t>(80, static_cast<std::size_t>(line_end - line_start))) + "'");
    if (!std::all_of(v, v + 6, [](double x) { return std::isfinite(x); })) {
      non_finite.add(line);
      continue;
    }
    if (!log.t_ns.empty() && t <= log.t_ns.back())
      throw DataError(log.file, line,
                      "timestamp " + std::to_string(t) + " is not after the previous one (" +
                          std::to_string(log.t_ns.back()) + "): stamps must increase");
    log.t_ns.push_back(t);
    for (int i = 0; i < 6; ++i) log.channels[static_cast<std::size_t>(i)].push_back(v[i]);
  }
  if (non_finite.count > 0)
    log.warnings.push_back(log.file.string() + ":" + std::to_string(non_finite.first_line) + ": " +
                           std::to_string(non_finite.count) +
                           " line(s) with a NaN or infinite value skipped (first: this line)");
  return log;
}

}  // namespace firebot::calib
