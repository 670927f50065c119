#include "features/plugins/common/opencv_compute.h"

#include <algorithm>

#include "core/error.h"

namespace firebot {

cv::Mat compute_with_opencv(cv::Feature2D& feature2d, const cv::Mat& image, std::vector<cv::KeyPoint>& keypoints,
                            std::vector<int>& kept, const std::string& who) {
  kept.clear();
  cv::Mat descriptors;
  if (keypoints.empty()) return descriptors;
  std::vector<int> class_ids(keypoints.size());
  for (std::size_t i = 0; i < keypoints.size(); ++i) {
    class_ids[i] = keypoints[i].class_id;
    keypoints[i].class_id = static_cast<int>(i);
  }
  try {
    feature2d.compute(image, keypoints, descriptors);
  } catch (const cv::Exception& e) {
    throw Error(who + ": OpenCV failed: " + e.what());
  }
  // Usually the order is kept (SIFT, BRISK): restore the class ids in place,
  // without copying the descriptors.
  bool in_order = true;
  for (std::size_t r = 0; r < keypoints.size() && in_order; ++r) {
    const int index = keypoints[r].class_id;
    in_order = index >= 0 && static_cast<std::size_t>(index) < class_ids.size() && (r == 0 || index > kept.back());
    if (in_order) kept.push_back(index);
  }
  if (in_order) {
    for (std::size_t r = 0; r < keypoints.size(); ++r)
      keypoints[r].class_id = class_ids[static_cast<std::size_t>(kept[r])];
    return descriptors;
  }
  kept.clear();
  // OpenCV may also reorder (ORB groups keypoints by pyramid level): rows go
  // back to the input order.
  std::vector<int> rows(keypoints.size());
  for (std::size_t r = 0; r < rows.size(); ++r) rows[r] = static_cast<int>(r);
  std::sort(rows.begin(), rows.end(), [&](int a, int b) {
    return keypoints[static_cast<std::size_t>(a)].class_id < keypoints[static_cast<std::size_t>(b)].class_id;
  });
  std::vector<cv::KeyPoint> ordered;
  ordered.reserve(rows.size());
  cv::Mat ordered_descriptors(static_cast<int>(rows.size()), descriptors.cols, descriptors.type());
  kept.reserve(rows.size());
  for (std::size_t r = 0; r < rows.size(); ++r) {
    cv::KeyPoint kp = keypoints[static_cast<std::size_t>(rows[r])];
    const int index = kp.class_id;
    if (index < 0 || static_cast<std::size_t>(index) >= class_ids.size() || (r > 0 && index == kept.back()))
      throw std::logic_error(who + ": OpenCV changed a keypoint's class_id");
    kept.push_back(index);
    kp.class_id = class_ids[static_cast<std::size_t>(index)];
    ordered.push_back(kp);
    descriptors.row(rows[r]).copyTo(ordered_descriptors.row(static_cast<int>(r)));
  }
  keypoints = std::move(ordered);
  return ordered_descriptors;
}

}  // namespace firebot
