#pragma once
// Description with an OpenCV Feature2D (ORB, SIFT, BRISK) that also reports
// which keypoints it kept. OpenCV drops keypoints near the border and may
// reorder nothing, but it does not say which it dropped; it does carry each
// kept keypoint's fields through, so every keypoint is tagged with its input
// index in class_id for the call and given its own class_id back afterwards.

#include <opencv2/features2d.hpp>
#include <string>
#include <vector>

namespace firebot {

// Runs feature2d.compute(image, keypoints, descriptors); `kept` receives the
// input index of every row. OpenCV's exceptions become Error naming `who`.
cv::Mat compute_with_opencv(cv::Feature2D& feature2d, const cv::Mat& image, std::vector<cv::KeyPoint>& keypoints,
                            std::vector<int>& kept, const std::string& who);

}  // namespace firebot
