#include "features/plugins/common/binary_pattern.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <random>
#include <sstream>
#include <stdexcept>

#include "core/data_paths.h"
#include "core/error.h"

namespace firebot::binary {

namespace {

constexpr const char* kMagic = "firebot-binary-pattern";

std::string hex64(std::uint64_t value) {
  std::ostringstream out;
  out << std::hex << std::setw(16) << std::setfill('0') << value;
  return out.str();
}

// "key=value key=value" -> map; tokens without '=' are ignored.
std::map<std::string, std::string> parse_header_fields(const std::string& text) {
  std::map<std::string, std::string> fields;
  std::istringstream in(text);
  std::string token;
  while (in >> token) {
    const auto eq = token.find('=');
    if (eq != std::string::npos) fields[token.substr(0, eq)] = token.substr(eq + 1);
  }
  return fields;
}

int header_int(const std::map<std::string, std::string>& fields, const std::string& key,
               const std::filesystem::path& file) {
  const auto found = fields.find(key);
  if (found == fields.end()) throw DataError(file, 1, "header has no '" + key + "='");
  try {
    std::size_t used = 0;
    const int value = std::stoi(found->second, &used);
    if (used != found->second.size()) throw std::invalid_argument(key);
    return value;
  } catch (const std::exception&) {
    throw DataError(file, 1, "header field '" + key + "' is not an integer: '" + found->second + "'");
  }
}

// Parses one data line into integers; DataError on anything else.
std::vector<int> parse_row(const std::string& line, std::size_t line_number, const std::filesystem::path& file) {
  std::vector<int> row;
  std::istringstream in(line);
  std::string token;
  while (in >> token) {
    try {
      std::size_t used = 0;
      const int value = std::stoi(token, &used);
      if (used != token.size()) throw std::invalid_argument(token);
      row.push_back(value);
    } catch (const std::exception&) {
      throw DataError(file, line_number, "not an integer: '" + token + "'");
    }
  }
  return row;
}

// Standard normal deviate by the Marsaglia polar method from uniform numbers
// in (-1, 1) built from the generator's 32-bit outputs (portable: mt19937's
// sequence is fixed by the C++ standard).
class PortableNormal {
 public:
  explicit PortableNormal(std::uint32_t seed) : engine_(seed) {}
  double next() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u = 0.0, v = 0.0, s = 0.0;
    do {
      u = uniform_symmetric();
      v = uniform_symmetric();
      s = u * u + v * v;
    } while (s >= 1.0 || s == 0.0);
    const double factor = std::sqrt(-2.0 * std::log(s) / s);
    spare_ = v * factor;
    has_spare_ = true;
    return u * factor;
  }

 private:
  double uniform_symmetric() { return (static_cast<double>(engine_()) + 0.5) / 4294967296.0 * 2.0 - 1.0; }
  std::mt19937 engine_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace

std::uint64_t fnv1a64(const std::vector<int>& numbers) {
  std::uint64_t hash = 14695981039346656037ull;  // FNV offset basis
  for (const int number : numbers) {
    const auto bits = static_cast<std::uint32_t>(number);
    for (int byte = 0; byte < 4; ++byte) {
      hash ^= (bits >> (8 * byte)) & 0xffu;
      hash *= 1099511628211ull;  // FNV prime
    }
  }
  return hash;
}

std::string format_binary_pattern(const std::string& kind, int version, int columns, const std::vector<int>& numbers,
                                  const std::vector<std::string>& comments) {
  std::ostringstream out;
  out << "# " << kMagic << " kind=" << kind << " version=" << version
      << " rows=" << numbers.size() / static_cast<std::size_t>(columns) << " columns=" << columns
      << " fnv1a64=" << hex64(fnv1a64(numbers)) << '\n';
  for (const auto& comment : comments) out << "# " << comment << '\n';
  for (std::size_t i = 0; i < numbers.size(); ++i)
    out << numbers[i] << ((i + 1) % static_cast<std::size_t>(columns) == 0 ? '\n' : ' ');
  return out.str();
}

void write_binary_pattern(const std::filesystem::path& file, const std::string& kind, int version, int columns,
                          const std::vector<int>& numbers, const std::vector<std::string>& comments) {
  if (columns <= 0 || numbers.size() % static_cast<std::size_t>(columns) != 0)
    throw Error("write_binary_pattern: " + std::to_string(numbers.size()) + " numbers do not fill rows of " +
                std::to_string(columns));
  if (file.has_parent_path()) std::filesystem::create_directories(file.parent_path());
  std::ofstream out(file);
  if (!out) throw DataError(file, "cannot open for writing");
  out << format_binary_pattern(kind, version, columns, numbers, comments);
  if (!out) throw DataError(file, "write failed");
}

BinaryPattern read_binary_pattern(const std::filesystem::path& file, const std::string& expected_kind,
                                  int expected_version, int expected_columns) {
  std::ifstream in(file);
  if (!in) throw DataError(file, std::string("cannot open ") + expected_kind + " pattern file (missing or unreadable)");
  std::string line;
  if (!std::getline(in, line) || line.rfind(std::string("# ") + kMagic, 0) != 0)
    throw DataError(file, 1, std::string("not a pattern file: the first line must start with '# ") + kMagic + "'");

  BinaryPattern pattern;
  pattern.header = parse_header_fields(line);
  pattern.kind = pattern.header.count("kind") ? pattern.header.at("kind") : "";
  pattern.version = header_int(pattern.header, "version", file);
  pattern.columns = header_int(pattern.header, "columns", file);
  const int rows = header_int(pattern.header, "rows", file);
  if (pattern.kind != expected_kind)
    throw DataError(file, 1, "pattern kind '" + pattern.kind + "', expected '" + expected_kind + "'");
  if (pattern.version != expected_version)
    throw DataError(file, 1, "pattern version " + std::to_string(pattern.version) + ", this build reads version " +
                                 std::to_string(expected_version));
  if (pattern.columns != expected_columns)
    throw DataError(file, 1, std::to_string(pattern.columns) + " columns, expected " + std::to_string(expected_columns));
  const auto checksum = pattern.header.find("fnv1a64");
  if (checksum == pattern.header.end()) throw DataError(file, 1, "header has no checksum 'fnv1a64='");

  std::size_t line_number = 1;
  while (std::getline(in, line)) {
    ++line_number;
    if (line.rfind('#', 0) == 0) {
      pattern.comments.push_back(line.size() > 2 ? line.substr(2) : "");
      continue;
    }
    const std::vector<int> row = parse_row(line, line_number, file);
    if (row.empty()) continue;
    if (static_cast<int>(row.size()) != pattern.columns)
      throw DataError(file, line_number,
                      std::to_string(row.size()) + " numbers, expected " + std::to_string(pattern.columns));
    pattern.numbers.insert(pattern.numbers.end(), row.begin(), row.end());
  }
  if (pattern.rows() != rows)
    throw DataError(file, std::to_string(pattern.rows()) + " rows, the header says " + std::to_string(rows));
  const std::string actual = hex64(fnv1a64(pattern.numbers));
  if (actual != checksum->second)
    throw DataError(file, "checksum mismatch: header fnv1a64=" + checksum->second + ", the numbers give " + actual +
                              " (the pattern was modified; restore the shipped file or regenerate it)");
  return pattern;
}

std::filesystem::path shipped_data_file(const std::string& name) {
  return find_data_file(std::filesystem::path("features") / "plugins" / "data" / name);
}

std::filesystem::path pattern_path(const std::string& configured, const std::string& shipped_name) {
  return configured.empty() ? shipped_data_file(shipped_name) : std::filesystem::path(configured);
}

std::vector<PointPair> generate_brief_pattern(int pairs, int patch_size, std::uint32_t seed) {
  const double sigma = patch_size / 5.0;  // sigma^2 = S^2 / 25
  const int limit = patch_size / 2 - 1;
  PortableNormal normal(seed);
  const auto draw = [&] {
    const long rounded = std::lround(normal.next() * sigma);
    return static_cast<int>(std::clamp<long>(rounded, -limit, limit));
  };
  std::vector<PointPair> pattern;
  pattern.reserve(static_cast<std::size_t>(pairs));
  while (static_cast<int>(pattern.size()) < pairs) {
    PointPair pair{};
    pair.x1 = draw();
    pair.y1 = draw();
    pair.x2 = draw();
    pair.y2 = draw();
    if (pair.x1 == pair.x2 && pair.y1 == pair.y2) continue;
    pattern.push_back(pair);
  }
  return pattern;
}

PairOffsets pair_offsets(const std::vector<PointPair>& pairs, int bits, std::size_t row_elements) {
  if (bits < 0 || bits % 8 != 0 || static_cast<std::size_t>(bits) > pairs.size())
    throw std::logic_error("brief: " + std::to_string(bits) + " bits from " + std::to_string(pairs.size()) + " pairs");
  PairOffsets offsets;
  const auto row = static_cast<std::ptrdiff_t>(row_elements);
  for (int i = 0; i < bits; ++i) {
    const PointPair& pair = pairs[static_cast<std::size_t>(i)];
    offsets.first.push_back(pair.y1 * row + pair.x1);
    offsets.second.push_back(pair.y2 * row + pair.x2);
  }
  return offsets;
}

namespace {

// Eight tests per byte, each bit set from a comparison without a branch (the
// outcomes are random, a branch per bit would be mispredicted half the time).
template <typename T>
void brief_tests_typed(const cv::Mat& smoothed, cv::Point centre, const PairOffsets& offsets, std::uint8_t* out) {
  const T* at = smoothed.ptr<T>(centre.y) + centre.x;
  const std::ptrdiff_t* first = offsets.first.data();
  const std::ptrdiff_t* second = offsets.second.data();
  const std::size_t bytes = offsets.first.size() / 8;
  for (std::size_t byte = 0; byte < bytes; ++byte, first += 8, second += 8) {
    unsigned value = 0;
    for (unsigned bit = 0; bit < 8; ++bit) value |= static_cast<unsigned>(at[first[bit]] < at[second[bit]]) << bit;
    out[byte] = static_cast<std::uint8_t>(value);
  }
}

}  // namespace

void brief_tests(const cv::Mat& smoothed, cv::Point centre, const PairOffsets& offsets, std::uint8_t* out) {
  if (smoothed.type() == CV_32FC1)
    brief_tests_typed<float>(smoothed, centre, offsets, out);
  else if (smoothed.type() == CV_16UC1)
    brief_tests_typed<std::uint16_t>(smoothed, centre, offsets, out);
  else
    throw std::logic_error("brief: smoothed image must be CV_32FC1 or CV_16UC1");
}

void brief_tests(const cv::Mat& smoothed, cv::Point centre, const std::vector<PointPair>& pairs, int bits,
                 std::uint8_t* out) {
  brief_tests(smoothed, centre, pair_offsets(pairs, bits, smoothed.step1()), out);
}

}  // namespace firebot::binary
