#pragma once
// SIFT's scale levels in OpenCV's packed form and in ours.
//
// OpenCV packs a SIFT keypoint's octave o (signed byte, -1 = the doubled
// image) and layer l (1 .. nOctaveLayers) into KeyPoint::octave as
// o & 255 | l << 8 | sub-layer << 16, and its size is
// 2 sigma 2^(o + (l + xi) / n) with |xi| < 0.5 (n = nOctaveLayers).
// features/features.h wants a plain level instead: level = n (o + 1) + l - 1,
// coarser by 2^(1/n) per level. The descriptor recovers (o, l) from the
// size alone, since it may be given any extractor's keypoints.

#include <opencv2/core.hpp>

namespace firebot::sift {

// Our level of an OpenCV-packed SIFT keypoint.
int level_from_packed(int packed_octave, int octave_layers);

// OpenCV's packed octave/layer code for describing a keypoint of this size
// with the given pyramid (sigma, layers), on an image of image_size; the
// octave is clamped to the ones such an image has, the layer to 1 .. n.
int packed_from_size(float size, double sigma, int octave_layers, cv::Size image_size);

}  // namespace firebot::sift
