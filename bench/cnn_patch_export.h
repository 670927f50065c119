#pragma once
// The exporter of CNN training pairs (thesis sec. 4.3): patches of the
// features layer's geometry (features/cnn_patch.h) at exact stereo
// correspondences from the simulator's ground-truth depth
// (bench/ground_truth.h), written as .npy for cnn/train.py.

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "core/params.h"
#include "core/thermal.h"
#include "datasets/asl_dataset.h"
#include "features/cnn_patch.h"

namespace firebot::cnn {

// ---- training pairs -----------------------------------------------------------

struct PatchExportOptions {
  std::vector<std::filesystem::path> datasets;  // simulator sequences with depth (depth_every)
  std::filesystem::path out;                    // folder: left/right/group/position.npy, meta.json
  std::vector<std::string> extractors = {"surf", "orb"};  // registered defaults = thesis settings
  PatchGeometry geometry;
  FrameSelection selection;           // which pairs; only those with a depth image are used
  std::size_t max_per_pair = 300;     // keypoints drawn per pair and extractor
  std::uint64_t seed = 1;             // the draw
  ThermalParams thermal;
  double rectification_alpha = 0.2;
  int progress = -1;
};

struct PatchExportResult {
  std::size_t pairs_used = 0;    // stereo pairs with depth that gave patches
  std::size_t patches = 0;       // matching (left, right) patch pairs written
  std::size_t no_truth = 0;      // keypoints without a trustworthy true position
  std::size_t outside = 0;       // keypoints whose left or right window leaves the image or mask
};

// For every selected pair with ground-truth depth: AGC, hot mask and
// rectification as in the benchmark; keypoints of each extractor on the left
// image; the right patch at the true position from the depth
// (bench/ground_truth.h), at the same keypoint size. Writes
//   left.npy, right.npy  uint8 (N, size, size): row i of both is a match
//   group.npy            int32 (N): the stereo pair a row comes from (the
//                        trainer draws non-matches by shuffling within a group)
//   position.npy         int32 (N, 2): the left keypoint, rounded x y [px] (the
//                        trainer keeps shuffled non-matches a few px apart)
//   meta.json            options, counts, datasets and their heat levels
// DataError when a dataset has no calibration or no depth at all, or when
// nothing could be exported.
PatchExportResult export_training_patches(const PatchExportOptions& options);

// A C-order .npy (format 1.0) of uint8 or int32 with the given shape.
void write_npy(const std::filesystem::path& file, const std::vector<std::uint8_t>& data,
               const std::vector<std::size_t>& shape);
void write_npy(const std::filesystem::path& file, const std::vector<std::int32_t>& data,
               const std::vector<std::size_t>& shape);

}  // namespace firebot::cnn
