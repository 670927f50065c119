#pragma once
// The image statistics of bench/image_statistics.h over ASL sequences, on
// the 8-bit AGC output and hot mask exactly as the frame preparation makes
// them for the benchmark (features/frame_preparation.h), but not rectified:
// rectification resamples (bilinear), which lowers the noise and steepens the
// spectrum by an amount that depends on the calibration, and these numbers
// should describe the camera and the AGC. Every stride-th pair is measured;
// the temporal noise pairs each measured frame with the next one of the
// sequence. Frozen (FFC) frames are skipped, as in the benchmark: a repeated
// image has no temporal noise. Temporal, column and row noise leave out the
// pixels the AGC clipped to 0 or 255 (they show no noise); the gradients,
// spectrum and intensities take every usable pixel, as a detector does.
// The AGC rounds twice (eq. 9, then the gain of eq. 11, about 1.6-1.9 on the
// simulated garages), so its output levels lie about g apart: when two
// consecutive frames' AGC parameters differ, the 8-bit temporal noise holds
// that coarse rounding (0.5-0.7 grey levels where the sensor's noise is 0.3),
// and when they agree the rounding repeats and hides part of the noise. The
// raw counts' figure is the sensor's own.
// Used by `firebot image-stats` and the simulator's realism report
// (scripts/sim_realism.sh).

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "bench/image_statistics.h"
#include "core/params.h"
#include "core/thermal.h"
#include "datasets/asl_dataset.h"

namespace firebot {

struct ImageStatsOptions {
  std::vector<std::filesystem::path> datasets;
  FrameSelection selection{0, std::nullopt, 10};
  bool right = false;  // also the right camera (a row of its own)
  ThermalParams thermal;
  SpectrumBand band;
  double low_gradient_percentile = 50.0;  // pixels the temporal noise is taken over
  bool skip_frozen = true;
  int progress = -1;  // core/progress.h
};

// Mean and sample standard deviation over the frames (or frame pairs) that
// gave a finite value; n = 0 (mean and std NaN) when none did.
struct Spread {
  std::size_t n = 0;
  double mean = 0.0;
  double stddev = 0.0;
};

struct ImageStatsRow {
  std::string dataset;  // folder name
  std::string path;
  std::string camera;  // "left" or "right"
  int source_bit_depth = 0;
  std::size_t frames = 0;          // measured frames
  std::size_t frozen_skipped = 0;  // selected frames left out as frozen
  Spread spectrum_slope, peak_ratio, peak_cycles_per_px;
  Spread gradient_p50, gradient_p90, gradient_p99;         // grey levels per pixel, Sobel
  Spread temporal_noise;                                   // grey levels, one frame's sigma
  Spread temporal_noise_raw;                               // raw counts; n = 0 for 8-bit sources
  Spread column_noise, row_noise;                          // grey levels
  Spread saturated_fraction, zero_fraction, mean, stddev;  // AGC output, whole image
  Spread masked_fraction;                                  // share of pixels the hot mask removes
};

// One row per sequence and camera, in the order given. DataError naming the
// file for a missing or corrupt sequence, or one with no pair selected.
std::vector<ImageStatsRow> survey_image_stats(const ImageStatsOptions& options);

// Schema "firebot.image-stats/1": the method (bands, filters, estimators),
// the selection and thermal parameters, and per row every statistic as
// {"n", "mean", "std"} (null mean/std when n = 0).
Json to_json(const std::vector<ImageStatsRow>& rows, const ImageStatsOptions& options);

}  // namespace firebot
