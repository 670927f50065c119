#pragma once
// Versioned pattern files of the binary descriptors (BRIEF's test pairs,
// FREAK's trained pairs) and the pieces both descriptors share.
//
// A pattern is DATA that ships with the code: a changed number changes every
// descriptor and silently breaks stored vocabularies and baselines, so each
// file carries its kind, version and a checksum of its numbers, and loading a
// file whose numbers do not match the checksum is an error.
//
// File format (text, one row of integers per line):
//
//   # firebot-binary-pattern kind=brief version=1 rows=512 columns=4 fnv1a64=0123456789abcdef
//   # any further comment lines (provenance: generator, seed, training set)
//   -3 5 12 -7
//   ...
//
// The checksum is FNV-1a 64 over the numbers in file order, each taken as its
// 4-byte two's-complement little-endian representation (independent of the
// text layout, so re-indenting the file does not change it).

#include <cstdint>
#include <filesystem>
#include <map>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace firebot::binary {

struct BinaryPattern {
  std::string kind;                           // "brief", "freak"
  int version = 0;
  int columns = 0;                            // integers per row
  std::vector<int> numbers;                   // rows * columns, row-major
  std::map<std::string, std::string> header;  // every key=value of the first line
  std::vector<std::string> comments;          // further '#' lines, without the '# '
  int rows() const { return columns == 0 ? 0 : static_cast<int>(numbers.size()) / columns; }
  int at(int row, int column) const { return numbers[static_cast<std::size_t>(row * columns + column)]; }
};

// FNV-1a 64 of the numbers (see the file comment).
std::uint64_t fnv1a64(const std::vector<int>& numbers);

// The text of a pattern file; the header gets rows and the checksum.
std::string format_binary_pattern(const std::string& kind, int version, int columns, const std::vector<int>& numbers,
                                  const std::vector<std::string>& comments);
void write_binary_pattern(const std::filesystem::path& file, const std::string& kind, int version, int columns,
                          const std::vector<int>& numbers, const std::vector<std::string>& comments);

// Reads and verifies a pattern file. DataError naming the file when it is
// missing, malformed, of another kind/version/width than expected, or when its
// numbers do not match the header's checksum.
BinaryPattern read_binary_pattern(const std::filesystem::path& file, const std::string& expected_kind,
                                  int expected_version, int expected_columns);

// features/plugins/data/<name> among the data roots (core/data_paths.h):
// where shipped patterns live; DataError naming every place looked if absent.
std::filesystem::path shipped_data_file(const std::string& name);
// `configured` when not empty, else the shipped file `name`.
std::filesystem::path pattern_path(const std::string& configured, const std::string& shipped_name);

// ---- BRIEF --------------------------------------------------------------

// One BRIEF test: compare the smoothed image at (x1, y1) and (x2, y2), offsets
// from the keypoint in pixels.
struct PointPair {
  int x1, y1, x2, y2;
};

// BRIEF's G II sampling (Calonder et al. 2010): both points of each pair drawn
// independently from an isotropic Gaussian N(0, S^2/25), rounded to whole
// pixels and clipped to |offset| <= S/2 - 1. Pairs whose two points coincide
// are drawn again (such a test is always 0). Uses std::mt19937 (its output is
// fixed by the standard) and the Marsaglia polar method written here, because
// std::normal_distribution differs between standard libraries.
std::vector<PointPair> generate_brief_pattern(int pairs, int patch_size, std::uint32_t seed);

// The first `bits` pairs (a multiple of 8) as element offsets from the
// keypoint in an image with `row_elements` elements per row: computed once
// per image, so each test is two loads.
struct PairOffsets {
  std::vector<std::ptrdiff_t> first, second;
};
PairOffsets pair_offsets(const std::vector<PointPair>& pairs, int bits, std::size_t row_elements);

// BRIEF's test tau(p; x, y) = 1 if p(x) < p(y), for every pair of `offsets`
// around `centre` of `smoothed` (CV_32FC1, or CV_16UC1 for box sums of 8-bit
// images; its row length must be the one the offsets were made for). Bit i
// goes to bit (i % 8) of byte i / 8 (least significant first), as eq. 72's
// sum of 2^(i-1) tau_i. The caller guarantees every point lies inside the image.
void brief_tests(const cv::Mat& smoothed, cv::Point centre, const PairOffsets& offsets, std::uint8_t* out);
// The same for pairs[0 .. bits) (offsets made on the fly).
void brief_tests(const cv::Mat& smoothed, cv::Point centre, const std::vector<PointPair>& pairs, int bits,
                 std::uint8_t* out);

// Sets bit `index` (LSB-first within each byte) of a descriptor row.
inline void set_bit(std::uint8_t* row, int index, bool value) {
  if (value) row[index / 8] = static_cast<std::uint8_t>(row[index / 8] | (1u << (index % 8)));
}

}  // namespace firebot::binary
