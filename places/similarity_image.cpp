#include "places/similarity_image.h"

#include <algorithm>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace firebot::places {
namespace {

double largest_off_diagonal(const cv::Mat& s) {
  double top = 0;
  for (int r = 0; r < s.rows; ++r)
    for (int c = 0; c < s.cols; ++c)
      if (r != c) top = std::max(top, s.at<double>(r, c));
  return top;
}

}  // namespace

cv::Mat similarity_heatmap(const cv::Mat& similarity, const std::vector<std::pair<int, int>>& marked, int target_px) {
  if (similarity.empty()) return cv::Mat(1, 1, CV_8UC3, cv::Scalar(0, 0, 0));
  if (similarity.type() != CV_64F || similarity.rows != similarity.cols)
    throw Error("similarity_heatmap: the matrix must be square CV_64F");
  const int n = similarity.rows;
  const double top = largest_off_diagonal(similarity);
  cv::Mat levels(n, n, CV_8U);
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) {
      const double v = top > 0 ? similarity.at<double>(r, c) / top : 0.0;
      levels.at<std::uint8_t>(r, c) = static_cast<std::uint8_t>(std::clamp(v, 0.0, 1.0) * 255.0 + 0.5);
    }
  const int block = std::max(1, target_px / n);
  cv::Mat big, image;
  cv::resize(levels, big, cv::Size(n * block, n * block), 0, 0, cv::INTER_NEAREST);
  cv::applyColorMap(big, image, cv::COLORMAP_VIRIDIS);
  const int pad = std::max(1, block / 2);
  for (const auto& [q, m] : marked)
    for (const auto& [row, col] : {std::pair{q, m}, std::pair{m, q}}) {
      const cv::Rect cell(col * block - pad, row * block - pad, block + 2 * pad, block + 2 * pad);
      cv::rectangle(image, cell, cv::Scalar(255, 255, 255), 1);
    }
  return image;
}

void write_image_png(const std::filesystem::path& file, const cv::Mat& image) {
  bool ok = false;
  try {
    ok = cv::imwrite(file.string(), image);
  } catch (const cv::Exception& e) {
    throw DataError(file, std::string("cannot write the image: ") + e.what());
  }
  if (!ok) throw DataError(file, "cannot write the image");
}

}  // namespace firebot::places
