#pragma once
// The thermal frame: the raw radiometric image, its 8-bit view and a mask of
// the pixels that are usable for feature detection.

#include <cstdint>
#include <opencv2/core.hpp>

namespace firebot {

// Timestamps are int64 nanoseconds everywhere (as in the ASL/EuRoC layout);
// convert to seconds only at the edges (TUM trajectories, plots).
using TimestampNs = std::int64_t;

inline double ns_to_seconds(TimestampNs t) { return static_cast<double>(t) * 1e-9; }

struct Frame {
  TimestampNs t_ns = 0;
  // Raw radiometric data, CV_16UC1 (14-bit data shifted to 16 bits on a FLIR
  // Boson). For an 8-bit sequence it holds the 8-bit values widened to 16 bits.
  cv::Mat raw16;
  // The 8-bit view (CV_8UC1) that 8-bit plugins read: the AGC output for a
  // 16-bit source, the image itself for an 8-bit source.
  cv::Mat img8;
  // CV_8UC1, 255 = usable for detection, 0 = not (hot region, outside the
  // rectified image). Empty means "all usable".
  cv::Mat mask;
  // Bit depth of the source image on disk: 8 or 16.
  int source_bit_depth = 16;
  // True when the camera stream froze (flat-field correction / NUC): the
  // image repeats the previous one and says nothing about motion.
  bool frozen = false;
};

struct StereoFrame {
  TimestampNs t_ns = 0;
  std::size_t index = 0;  // index of the pair in the whole sequence
  Frame left;
  Frame right;
};

}  // namespace firebot
