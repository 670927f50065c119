#pragma once
// The three plugin interfaces of the feature pipeline. Each implementation
// lives in its own file under plugins/ and registers itself with Registry<T>.

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/frame.h"

namespace firebot {

// Which image of a Frame a plugin reads.
enum class InputDepth { Bits8, Bits16 };

// How descriptors are compared. Carried with every descriptor matrix so a
// float descriptor is never matched with Hamming (and vice versa).
enum class DescriptorNorm { Hamming, L2 };

inline const char* to_string(InputDepth depth) { return depth == InputDepth::Bits8 ? "8-bit" : "16-bit"; }
inline const char* to_string(DescriptorNorm norm) { return norm == DescriptorNorm::Hamming ? "hamming" : "l2"; }

// The image a plugin should read from a frame (img8 or raw16).
const cv::Mat& input_image(const Frame& frame, InputDepth depth);

class Extractor {
 public:
  static constexpr const char* kind = "extractor";
  virtual ~Extractor() = default;
  // Keypoints of the frame, none where frame.mask is 0.
  virtual std::vector<cv::KeyPoint> detect(const Frame& frame) const = 0;
  virtual InputDepth input_depth() const = 0;
};

class Descriptor {
 public:
  static constexpr const char* kind = "descriptor";
  virtual ~Descriptor() = default;
  // One row per keypoint. May drop keypoints it cannot describe (too close to
  // the border): `keypoints` is updated to match the rows.
  virtual cv::Mat compute(const Frame& frame, std::vector<cv::KeyPoint>& keypoints) const = 0;
  virtual DescriptorNorm norm() const = 0;
  virtual InputDepth input_depth() const = 0;
};

// Keypoints with their descriptors (empty for descriptor-free pipelines such as
// the gradient method) and the frame they came from.
struct FeatureSet {
  const Frame* frame = nullptr;
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
  DescriptorNorm norm = DescriptorNorm::L2;
};

class Matcher {
 public:
  static constexpr const char* kind = "matcher";
  virtual ~Matcher() = default;
  // queryIdx indexes left.keypoints, trainIdx right.keypoints.
  virtual std::vector<cv::DMatch> match(const FeatureSet& left, const FeatureSet& right) const = 0;

  // A tracking matcher (the gradient method's NCC tracker, sec. 4.2) finds
  // each left keypoint in the right image itself, so the right image needs
  // no detection: the benchmark and SLAM then call track() instead of match().
  virtual bool tracks() const { return false; }
  // Fills right_keypoints with the tracked positions (one per match, in the
  // order of the matches); queryIdx indexes left.keypoints, trainIdx
  // right_keypoints. Only for matchers whose tracks() is true.
  virtual std::vector<cv::DMatch> track(const FeatureSet& left, const Frame& right_frame,
                                        std::vector<cv::KeyPoint>& right_keypoints) const;
};

// The mask a detector should honour: frame.mask, or an empty Mat (all usable).
// A mask of the wrong size or type is a ConfigError: it can only come from a
// broken pipeline, never from user data.
cv::Mat detection_mask(const Frame& frame);

}  // namespace firebot
