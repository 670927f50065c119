#pragma once
// The three plugin interfaces of the feature layer, used alike by the
// benchmark and the SLAM frontend. Each implementation lives in its own file
// under features/plugins/ and registers itself with Registry<T>; tests/test_contracts.cpp
// checks every registered plugin against the promises written here.
//
// What every plugin's cv::KeyPoint fields mean:
//   pt        position [px] in the image the plugin was given (the rectified
//             one in the benchmark and the SLAM), x right, y down.
//   size      diameter [px] of the region the detector measured, in pixels of
//             that image (not of a pyramid level); always > 0.
//   angle     orientation in degrees, [0, 360), from +x towards +y in image
//             coordinates (clockwise as displayed), or -1 when the extractor
//             computes none. Descriptors that are rotation invariant compute
//             their own unless a parameter says to reuse it.
//   response  detector strength: larger is stronger; comparable within one
//             extractor only. The keypoint budget keeps the largest.
//   octave    the scale level the keypoint was found on: 0 = the extractor's
//             finest level, each next level coarser by about
//             Extractor::scale_factor(); 0 for single-scale extractors.
//             Descriptors never read it (they may describe another
//             extractor's keypoints): a descriptor with a pyramid of its own
//             picks its level from `size`.
//   class_id  free for the extractor (SURF: the sign of the Laplacian).

#include <any>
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

// ---- extractors -----------------------------------------------------------------

// Per-call choices of the caller (the SLAM asks for other budgets and masks
// than the benchmark, frame by frame).
struct DetectOptions {
  // CV_8UC1 of the image's size, 0 = no keypoint here; applied on top of
  // frame.mask. Empty: only frame.mask.
  cv::Mat mask;
  // At most this many keypoints, the strongest by response (ties: top to
  // bottom, then left to right). 0 = no budget beyond the plugin's own
  // parameters (nFeatures, maxCorners), which cap before it.
  int max_keypoints = 0;
  // With a budget: cells (columns x rows) that share it evenly, so that
  // keypoints spread over the image; a cell with too few gives its share to
  // the strongest of the rest. Empty (0 x 0): no grid.
  cv::Size grid;
};

// What an extractor computed on the way and a descriptor of the same family
// may reuse for the same image (SURF's integral image), type-erased so that
// the interface names no plugin. Valid only for the frame it came from.
using DetectionScratch = std::any;

class Extractor {
 public:
  static constexpr const char* kind = "extractor";
  virtual ~Extractor() = default;

  // Keypoints of the frame: none where frame.mask or options.mask is 0, at
  // most options.max_keypoints, fields as documented at the top.
  std::vector<cv::KeyPoint> detect(const Frame& frame, const DetectOptions& options = {}) const;
  // The same, also returning the scratch a descriptor may reuse.
  std::vector<cv::KeyPoint> detect(const Frame& frame, const DetectOptions& options, DetectionScratch& scratch) const;

  virtual InputDepth input_depth() const = 0;
  // Size ratio between consecutive scale levels (KeyPoint::octave); 1 for
  // single-scale extractors.
  virtual double scale_factor() const { return 1.0; }

 protected:
  // The plugin's detection on `frame`, honouring detection_mask(frame) (which
  // already holds options.mask). The budget is applied afterwards.
  virtual std::vector<cv::KeyPoint> detect_keypoints(const Frame& frame, DetectionScratch& scratch) const = 0;
};

// ---- descriptors ----------------------------------------------------------------

struct DescriptorInfo {
  int length = 0;   // columns of the descriptor matrix (bytes for binary descriptors)
  int type = CV_8U; // CV_8U (binary) or CV_32F (float)
  DescriptorNorm norm = DescriptorNorm::Hamming;
  bool binary() const { return norm == DescriptorNorm::Hamming; }
  int bytes() const { return length * static_cast<int>(CV_ELEM_SIZE(type)); }
};

class Descriptor {
 public:
  static constexpr const char* kind = "descriptor";
  virtual ~Descriptor() = default;

  // One row per keypoint. May drop keypoints it cannot describe (too close to
  // the border; a centre outside the image, a size <= 0 or a non-finite field
  // always): `keypoints` is shrunk to the described ones, in their order,
  // and `kept` (when given) receives for each row the index the keypoint had
  // in the input. The matrix has info().length columns of info().type, also
  // when it has no rows. `scratch` is what the extractor left for this frame
  // (see detect_and_describe), or empty.
  cv::Mat compute(const Frame& frame, std::vector<cv::KeyPoint>& keypoints, std::vector<int>* kept = nullptr,
                  const DetectionScratch& scratch = {}) const;

  virtual DescriptorInfo info() const = 0;
  DescriptorNorm norm() const { return info().norm; }
  virtual InputDepth input_depth() const = 0;

 protected:
  // The plugin's description; fills `kept` with the input index of every
  // row (increasing). compute() checks the shape, type and indices.
  virtual cv::Mat describe(const Frame& frame, std::vector<cv::KeyPoint>& keypoints, std::vector<int>& kept,
                           const DetectionScratch& scratch) const = 0;
};

// Keypoints with their descriptors (empty for descriptor-free pipelines such as
// the gradient method) and the frame they came from.
struct FeatureSet {
  const Frame* frame = nullptr;
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
  DescriptorNorm norm = DescriptorNorm::L2;
};

// Detection then description of one frame, handing the extractor's scratch to
// the descriptor (a SURF detector + SURF descriptor build one integral image).
// With no descriptor (a tracking pipeline) only the keypoints are filled.
FeatureSet detect_and_describe(const Extractor& extractor, const Descriptor* descriptor, const Frame& frame,
                               const DetectOptions& options = {});

// ---- matchers -------------------------------------------------------------------

// Which train keypoints a query keypoint may match (SLAM: projection search,
// candidates from the map). Every restriction given applies.
struct MatchWindow {
  // CV_8UC1, query rows x train rows: nonzero = this pair may match. Empty: all.
  cv::Mat candidates;
  // Per query keypoint, where it is expected in the train image [px], and the
  // radius [px] around it that a train keypoint must lie in
  // (|train - predicted|^2 <= radius^2). Empty: anywhere. A query whose
  // prediction is not finite has no candidates.
  std::vector<cv::Point2f> predicted;
  float radius_px = 0.f;
};

class Matcher {
 public:
  static constexpr const char* kind = "matcher";
  virtual ~Matcher() = default;
  // The matcher's own protocol (the benchmark's): queryIdx indexes
  // left.keypoints, trainIdx right.keypoints.
  virtual std::vector<cv::DMatch> match(const FeatureSet& left, const FeatureSet& right) const = 0;

  // For every query row, its k nearest allowed train rows, nearest first
  // (ties by train index); fewer when fewer are allowed. The matcher's own
  // restrictions (the epipolar band) apply too. L2 pairs whose distance is not
  // finite (NaN descriptors) are never returned. The default compares only
  // the allowed pairs (train keypoints bucketed around each predicted
  // position) with the fast kernels of features/hamming.h and l2_match.h.
  // A mask or prediction of the wrong size, k < 1, or descriptors that cannot
  // be compared is a ConfigError; matchers without descriptors (tracks())
  // may refuse with a ConfigError.
  virtual std::vector<std::vector<cv::DMatch>> knn(const FeatureSet& query, const FeatureSet& train, int k,
                                                   const MatchWindow& window = {}) const;
  // Lowe's ratio test on knn(2): a query keeps its nearest train row when that
  // is closer than `ratio` times the second nearest (or is the only one).
  // No cross-check: several queries may keep the same train row.
  std::vector<cv::DMatch> match_ratio(const FeatureSet& query, const FeatureSet& train, double ratio,
                                      const MatchWindow& window = {}) const;

  // A tracking matcher (the gradient method's NCC tracker, sec. 4.2) finds
  // each left keypoint in the right image itself, so the right image needs
  // no detection: the benchmark and SLAM then call track() instead of match().
  virtual bool tracks() const { return false; }
  // Fills right_keypoints with the tracked positions (one per match, in the
  // order of the matches); queryIdx indexes left.keypoints, trainIdx
  // right_keypoints. `predicted` (one per left keypoint, or empty) is where
  // the search starts instead of the left position. Only for matchers whose
  // tracks() is true.
  virtual std::vector<cv::DMatch> track(const FeatureSet& left, const Frame& right_frame,
                                        std::vector<cv::KeyPoint>& right_keypoints,
                                        const std::vector<cv::Point2f>& predicted = {}) const;
};

// The mask a detector should honour: frame.mask, or an empty Mat (all usable).
// A mask of the wrong size or type is a ConfigError: it can only come from a
// broken pipeline, never from user data.
cv::Mat detection_mask(const Frame& frame);

// The strongest `budget` keypoints (see DetectOptions), spread over `grid`
// cells of an image of `image_size` when the grid is not empty. Keeps the
// input order among the kept ones. budget <= 0 keeps all.
void retain_strongest(std::vector<cv::KeyPoint>& keypoints, int budget, cv::Size grid, cv::Size image_size);

}  // namespace firebot
