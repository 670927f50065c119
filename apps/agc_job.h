#pragma once
// `firebot agc`: runs the thermal preprocessing (AGC, hot mask, frozen-frame
// detection) over a sequence and writes what it did:
//
//   <out>/cam0/preview/<t_ns>.png   8-bit AGC output
//   <out>/cam0/overlay/<t_ns>.png   the same with unusable (masked) pixels in red
//   <out>/cam1/...                  right camera
//   <out>/agc.json                  per-frame dynamic range, gain, masked fraction,
//                                   frozen flag, and the sequence histogram (fig. 5.1)
//
// agc.json is written even when a frame fails to load: it then holds the frames
// done so far, "completed": false and the error, and the error is rethrown.

#include <filesystem>
#include <functional>

#include "core/thermal.h"
#include "datasets/asl_dataset.h"

namespace firebot {

struct AgcJobOptions {
  std::filesystem::path dataset;
  std::filesystem::path out;
  ThermalParams thermal;
  Json thermal_config = Json::object();  // as given, recorded in agc.json
  FrameSelection selection;
  PairingOptions pairing;
  bool write_images = true;
  int progress = -1;  // -1 auto (TTY), 0 off, 1 on
  std::size_t histogram_bin_width = 64;  // raw counts per histogram bin
};

struct AgcJobSummary {
  std::size_t pairs_processed = 0;
  std::size_t frozen_frames = 0;
  std::size_t unpaired_left = 0;
  std::size_t unpaired_right = 0;
  std::filesystem::path json_file;
};

AgcJobSummary run_agc_job(const AgcJobOptions& options);

// The red-tinted overlay of a frame's unusable pixels (BGR).
cv::Mat mask_overlay(const cv::Mat& img8, const cv::Mat& mask);

}  // namespace firebot
