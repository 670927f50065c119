#pragma once
// The stereo frontend: one rectified, preprocessed pair in, the left image's
// keypoints with descriptors, scale levels and (where the right image has a
// partner on the same row band) a sub-pixel right column and a depth out.
//
//   detect (hot mask, budget over a grid) -> describe -> stereo search along
//   the row band (same or neighbouring level, descriptor distance + ratio)
//   -> SAD sub-pixel refinement on the 8-bit view -> depth = bf / disparity
//
// 16-bit frames reach the plugins unchanged (each picks img8 or raw16).

#include <opencv2/core.hpp>
#include <vector>

#include "core/frame.h"
#include "features/pipeline.h"
#include "slam/scale_levels.h"
#include "slam/slam_config.h"
#include "slam/stereo_camera.h"
#include "slam/stereo_rows.h"
#include "slam/stereo_self_calibration.h"

namespace firebot::slam {

// What the SLAM keeps of one frame's features (also inside keyframes).
struct FrameFeatures {
  TimestampNs t_ns = 0;
  std::size_t index = 0;
  std::vector<cv::KeyPoint> keypoints;  // left image
  cv::Mat descriptors;                  // one row per keypoint; float rows unit length
  DescriptorNorm norm = DescriptorNorm::Hamming;
  std::vector<int> levels;              // ScaleLevels::level(size)
  std::vector<float> right_u;           // right column, -1 when no stereo match
  std::vector<float> depth;             // metres, -1 when no stereo match (or too far)
  std::vector<std::uint8_t> intensity;  // 8-bit grey value at each keypoint
  std::size_t size() const { return keypoints.size(); }
  int stereo_count() const;
};

// The descriptor distance the SLAM's thresholds are written for: Hamming bits,
// or L2 between unit-length rows.
double descriptor_distance(const cv::Mat& a, const cv::Mat& b, DescriptorNorm norm);
// The largest distance a match may have for these descriptors.
double max_match_distance(const FrontendParams& params, const cv::Mat& descriptors, DescriptorNorm norm);

// Keypoints of an image bucketed in square cells, for radius searches.
class KeypointGrid {
 public:
  KeypointGrid() = default;
  KeypointGrid(const std::vector<cv::KeyPoint>& keypoints, cv::Size image_size, int cell_px = 16);
  // Indices of keypoints within `radius` of (u, v), increasing.
  void within(double u, double v, double radius, std::vector<int>& out) const;

 private:
  const std::vector<cv::KeyPoint>* keypoints_ = nullptr;
  int cell_ = 16, cols_ = 0, rows_ = 0;
  std::vector<std::vector<int>> cells_;
};

class StereoFrontend {
 public:
  StereoFrontend(const Pipeline& pipeline, const StereoCamera& camera, const FrontendParams& params);

  // Features of a prepared (rectified) pair.
  FrameFeatures process(const StereoFrame& pair);
  // Keypoints, descriptors and levels of one image, with the left or right
  // budget, no stereo search (process() = both sides + match_stereo()).
  FrameFeatures describe_only(const Frame& frame, std::size_t index, bool left);
  const ScaleLevels& levels() const { return levels_; }

  // The stereo search on given features of both images (exposed for tests):
  // fills right_u and depth of `left` from `right` (whose levels are
  // recomputed with this frontend's, so both sides use the same), and adds
  // each match's row difference to row_stats().
  void match_stereo(FrameFeatures& left, const FrameFeatures& right, const Frame& left_frame,
                    const Frame& right_frame);
  // The row differences of every stereo match so far (the calibration's fit).
  const StereoRowStats& row_stats() const { return row_stats_; }
  // Every later stereo match's keypoint positions are appended to `samples`
  // (the self-calibration's input, slam/stereo_self_calibration.h); null: none.
  void record_matches(std::vector<StereoMatchSample>* samples) { samples_ = samples; }

 private:
  FrameFeatures describe(const Frame& frame, int budget, std::size_t index);
  double refine_subpixel(const cv::Mat& left, const cv::Mat& right, const cv::KeyPoint& kp, double right_u,
                         bool& ok) const;

  const Pipeline& pipeline_;
  StereoCamera camera_;
  FrontendParams params_;
  ScaleLevels levels_;
  bool levels_set_ = false;
  StereoRowStats row_stats_;
  std::vector<StereoMatchSample>* samples_ = nullptr;
};

}  // namespace firebot::slam
