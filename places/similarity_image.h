#pragma once
// The similarity matrix of a loop benchmark as a heatmap, like the thesis's
// fig. 5.20: one square block of pixels per image, image 0 top left, the
// matrix symmetric about its diagonal, colours by cv::applyColorMap.

#include <filesystem>
#include <opencv2/core.hpp>
#include <utility>
#include <vector>

namespace firebot::places {

// A CV_8UC3 (BGR) image of a square CV_64F matrix. Colours span 0 to the
// largest score off the diagonal: the scores of different images are low
// (fig. 5.20: below 0.3), and the diagonal's 1.0 would otherwise leave them
// all in the darkest colours; the diagonal takes the top colour. Each
// `marked` pair (query, match) gets a white outline at both of its cells.
// Blocks are as large as fit `target_px` (at least 1 pixel).
cv::Mat similarity_heatmap(const cv::Mat& similarity, const std::vector<std::pair<int, int>>& marked = {},
                           int target_px = 800);

// Writes the image as PNG; DataError naming the file when that fails.
void write_image_png(const std::filesystem::path& file, const cv::Mat& image);

}  // namespace firebot::places
