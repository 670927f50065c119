#pragma once
// A dry run of the ASL reader over a whole sequence for `firebot doctor
// --dataset DIR`: everything a run would stop at (and what it would warn
// about), collected instead of thrown, so a user fixes a damaged recording in
// one pass rather than one error per run.

#include <filesystem>
#include <string>
#include <vector>

namespace firebot {

struct SequenceCheck {
  std::size_t pairs = 0;        // stereo pairs found by timestamp
  int bit_depth = 0;            // of the first readable image; 0 when none
  std::size_t imu_samples = 0;  // readable IMU lines
  // What would make a run fail or give wrong results, each naming the file.
  std::vector<std::string> problems;
  // What is missing but optional (no IMU, no ground truth), with what needs it.
  std::vector<std::string> notes;
};

// Reads every CSV, sensor.yaml and image of `root` (ASL layout,
// datasets/asl_dataset.h) and checks the pairing, bit depths, image sizes
// against the calibration, the calibration itself, the IMU stream (order,
// duplicates, NaN, gaps, malformed lines) and the ground truth.
SequenceCheck check_sequence(const std::filesystem::path& root);

}  // namespace firebot
