#pragma once
// Folders of 8- or 16-bit PNG/TIFF frames (FLIR tools write 16-bit TIFF), one
// folder per camera, into an ASL sequence through the import sink.
// Timestamps come from, in this order of preference:
// - a stamps file: one timestamp per line in the order of each folder's
//   sorted file names, or "timestamp,filename" lines matched by file name;
// - a fixed rate (t = index / rate);
// - the file names (the longest number in each name).
// The unit of numbers without a decimal point is detected and stated: the
// unit whose median frame interval is that of a thermal camera (1-400 Hz;
// ns tried first, then us, ms, s), the digits for a single image.
// Numbers with a decimal point are seconds. File names 0, 1, 2, ... are
// frame numbers, not stamps: the import then asks for --rate or --stamps.

#include <filesystem>
#include <string>
#include <vector>

#include "datasets/import/import_sink.h"

namespace firebot {

struct ImageFolderOptions {
  std::filesystem::path left, right;
  std::filesystem::path stamps_file;  // optional
  double rate_hz = 0.0;               // optional, > 0 to use
  std::filesystem::path imu_csv;      // optional, EuRoC imu0/data.csv columns
};

struct StampsGuess {
  std::vector<TimestampNs> stamps;
  std::string unit;  // "ns", "us", "ms", "s"; how they were read, for the summary
};

// Numbers (as written, e.g. "1403636579763555584" or "12.25") to stamps, the
// unit detected as above; ConfigError naming `where` for frame numbers or
// values that fit no unit.
StampsGuess stamps_from_numbers(const std::vector<std::string>& numbers, const std::string& where);
// The longest run of digits (with one optional decimal point) in a file name's stem.
std::string number_in_name(const std::filesystem::path& file);

void import_image_folders(const ImageFolderOptions& options, ImportSink& sink, int progress = -1);

}  // namespace firebot
