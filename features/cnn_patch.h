#pragma once
// Patches for the CNN descriptor (thesis sec. 4.3): the one patch geometry
// that training (`firebot cnn-patches` through bench/cnn_patch_export.h,
// cnn/train.py) and the `cnn` descriptor plugin share.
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

#include <opencv2/core.hpp>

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

}  // namespace firebot::cnn
