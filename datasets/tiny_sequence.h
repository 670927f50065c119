#pragma once
// A tiny synthetic thermal stereo sequence in the ASL layout, written in a
// fraction of a second. It stands in for real data in tests and in the
// README's main command until the garage simulator exists: a smooth warm
// scene with blobs (20500-33000 counts, sec. 5.1), a hot smoke band under the
// ceiling and a fire blob above I_max = 40000, a constant true disparity
// between left and right, sideways motion, IMU and ground truth, and one
// frozen (repeated) pair that mimics a flat-field correction.

#include <filesystem>

#include "core/frame.h"

namespace firebot {

struct TinySequenceOptions {
  int width = 160;
  int height = 128;
  int pairs = 12;
  int bit_depth = 16;          // 16 or 8 (8: the scene scaled to 0-255, no hot band above I_max)
  int disparity_px = 6;        // right(x, y) = left(x + disparity, y)
  int frozen_pair = 7;         // this pair repeats the previous one; -1 for none
  double fps = 20.0;
  unsigned seed = 1;
  TimestampNs start_ns = 1'000'000'000;  // 1 s
};

// Writes the sequence under `root` (root/mav0/...). Deterministic for a given
// seed and options.
void write_tiny_sequence(const std::filesystem::path& root, const TinySequenceOptions& options = {});

}  // namespace firebot
