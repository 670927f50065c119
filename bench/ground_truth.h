#pragma once
// True stereo correspondences from ground-truth depth (beyond the thesis,
// which could only use RANSAC): the simulator writes the z-depth of the left
// camera as mav0/depth0/data/<left t_ns>.png (uint16, millimetres, 0 = none)
// every N-th pair. A left keypoint of the rectified pair is taken back to the
// original left image, given its depth, moved into the right camera and
// projected into the rectified right image.
//
// When the dataset also has truth/cam0_sensor.yaml and truth/cam1_sensor.yaml
// (the simulator's calibration_error_*: sensor.yaml is then not the lens the
// images were rendered with), the pixel's ray, the move into the right camera
// and its projection use the truth, while the way back from the rectified
// images uses the calibration they were rectified with.

#include <filesystem>
#include <optional>

#include "core/calibration.h"
#include "core/frame.h"

namespace firebot {

class StereoGroundTruth {
 public:
  StereoGroundTruth(const std::filesystem::path& dataset_root, const StereoCalibration& calibration,
                    const Rectification& rectification);

  // True when mav0/depth0/data exists and holds at least one image.
  bool available() const { return available_; }
  // The depth image (metres, CV_32FC1) of the pair whose left stamp is t_ns;
  // empty when there is none for this pair. A depth file that exists but is
  // not a 16-bit single-channel PNG of the left image's size is a DataError.
  cv::Mat depth_for(TimestampNs t_ns) const;
  // Where the rectified left point truly lies in the rectified right image;
  // nullopt without a trustworthy depth (none, or a depth edge in the 3x3
  // neighbourhood, where a keypoint may belong to either surface).
  std::optional<cv::Point2f> right_position(const cv::Mat& depth_m, const cv::Point2f& left_rectified) const;

 private:
  std::optional<cv::Point2f> right_position_through_truth(const cv::Point2d& left_raw, double z) const;

  std::filesystem::path depth_dir_;
  bool available_ = false;
  StereoCalibration calibration_;
  Rectification rectification_;
  std::optional<StereoCalibration> truth_;  // the rendered lenses, when they differ from the files
};

}  // namespace firebot
