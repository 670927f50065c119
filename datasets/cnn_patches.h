#pragma once
// Patches for the CNN descriptor (thesis sec. 4.3): the one patch geometry
// that training (`firebot cnn-patches`, cnn/train.py) and the `cnn`
// descriptor plugin share, and the exporter of training pairs with exact
// stereo correspondences from the simulator's ground-truth depth.
//
// Geometry: a square window centred on the keypoint, of side
// max(size, round(scale * keypoint.size)) pixels capped at max_window,
// resampled to size x size (area averaging when it shrinks). The angle is
// ignored: the benchmark's pairs are rectified and upright, like BRIEF's.
// A keypoint whose window leaves the image has no patch.
//
// Normalisation: zero mean and unit (population) deviation per patch, the
// deviation floored at 1 grey level / count so that a flat patch maps to
// zeros. It removes the AGC's gain and offset, which follow the scene's heat.

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "core/params.h"
#include "core/thermal.h"
#include "datasets/asl_dataset.h"

namespace firebot::cnn {

struct PatchGeometry {
  int size = 32;          // patch side [px], the network's input (32 or 64)
  double scale = 1.5;     // window side / keypoint size
  int max_window = 128;   // window side cap [px]: huge blobs still get a patch
};

// The side of the window [px] that a keypoint's patch covers.
int window_side(const cv::KeyPoint& keypoint, const PatchGeometry& geometry);

// The patch (CV_32FC1, size x size) of an 8- or 16-bit single-channel image;
// false when the window leaves the image. For an 8-bit image the values are
// rounded to whole grey levels, so the plugin sees exactly what the exporter
// wrote as uint8 for training.
bool extract_patch(const cv::Mat& image, const cv::KeyPoint& keypoint, const PatchGeometry& geometry,
                   cv::Mat& patch);

// Writes the standardised patch (see above) to out[0 .. size*size).
void standardise_patch(const cv::Mat& patch, float* out);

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
