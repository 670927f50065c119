#include "features/features.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "core/error.h"

namespace firebot {

const cv::Mat& input_image(const Frame& frame, InputDepth depth) {
  const cv::Mat& image = depth == InputDepth::Bits8 ? frame.img8 : frame.raw16;
  if (image.empty())
    throw ConfigError(std::string("frame has no ") + to_string(depth) +
                      " image (was the AGC run before the 8-bit plugins?)");
  const int expected = depth == InputDepth::Bits8 ? CV_8UC1 : CV_16UC1;
  if (image.type() != expected)
    throw ConfigError(std::string("frame's ") + to_string(depth) + " image has the wrong type (" +
                      std::to_string(image.channels()) + " channel(s), depth code " + std::to_string(image.depth()) +
                      ")");
  return image;
}

namespace {

cv::Size frame_size(const Frame& frame) { return !frame.img8.empty() ? frame.img8.size() : frame.raw16.size(); }

// frame.mask and the caller's mask as one, in a shallow copy of the frame.
Frame with_caller_mask(const Frame& frame, const cv::Mat& extra) {
  Frame masked = frame;
  if (extra.empty()) return masked;
  if (extra.size() != frame_size(frame) || extra.type() != CV_8UC1)
    throw ConfigError("detection mask must be CV_8UC1 and the size of the image (" +
                      std::to_string(frame_size(frame).width) + " x " + std::to_string(frame_size(frame).height) +
                      ")");
  if (frame.mask.empty()) {
    masked.mask = extra;
  } else {
    cv::bitwise_and(detection_mask(frame), extra, masked.mask);
  }
  return masked;
}

// Strongest first; ties top to bottom, then left to right, then by input
// index, so the choice never depends on the sort's implementation.
void sort_by_strength(std::vector<int>& order, const std::vector<cv::KeyPoint>& keypoints) {
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    const cv::KeyPoint& p = keypoints[static_cast<std::size_t>(a)];
    const cv::KeyPoint& q = keypoints[static_cast<std::size_t>(b)];
    if (p.response != q.response) return p.response > q.response;
    if (p.pt.y != q.pt.y) return p.pt.y < q.pt.y;
    if (p.pt.x != q.pt.x) return p.pt.x < q.pt.x;
    return a < b;
  });
}

int grid_cell(const cv::Point2f& pt, cv::Size grid, cv::Size image_size) {
  const int cx = std::clamp(static_cast<int>(pt.x * static_cast<float>(grid.width) / static_cast<float>(image_size.width)),
                            0, grid.width - 1);
  const int cy = std::clamp(
      static_cast<int>(pt.y * static_cast<float>(grid.height) / static_cast<float>(image_size.height)), 0,
      grid.height - 1);
  return cy * grid.width + cx;
}

}  // namespace

void retain_strongest(std::vector<cv::KeyPoint>& keypoints, int budget, cv::Size grid, cv::Size image_size) {
  if (budget <= 0 || keypoints.size() <= static_cast<std::size_t>(budget)) return;
  std::vector<int> order(keypoints.size());
  std::iota(order.begin(), order.end(), 0);
  sort_by_strength(order, keypoints);
  std::vector<char> keep(keypoints.size(), 0);
  int kept = 0;
  if (grid.width > 0 && grid.height > 0 && image_size.area() > 0) {
    // First pass: each cell keeps up to its share, strongest first.
    const int cells = grid.area();
    const int share = std::max(1, budget / cells);
    std::vector<int> per_cell(static_cast<std::size_t>(cells), 0);
    for (const int i : order) {
      if (kept == budget) break;
      int& n = per_cell[static_cast<std::size_t>(grid_cell(keypoints[static_cast<std::size_t>(i)].pt, grid, image_size))];
      if (n < share) {
        ++n;
        keep[static_cast<std::size_t>(i)] = 1;
        ++kept;
      }
    }
  }
  // Second pass (and the whole choice without a grid): the strongest of the rest.
  for (const int i : order) {
    if (kept == budget) break;
    if (!keep[static_cast<std::size_t>(i)]) {
      keep[static_cast<std::size_t>(i)] = 1;
      ++kept;
    }
  }
  std::size_t out = 0;
  for (std::size_t i = 0; i < keypoints.size(); ++i)
    if (keep[i]) keypoints[out++] = keypoints[i];
  keypoints.resize(out);
}

std::vector<cv::KeyPoint> Extractor::detect(const Frame& frame, const DetectOptions& options) const {
  DetectionScratch unused;
  return detect(frame, options, unused);
}

std::vector<cv::KeyPoint> Extractor::detect(const Frame& frame, const DetectOptions& options,
                                            DetectionScratch& scratch) const {
  if (options.max_keypoints < 0) throw ConfigError("keypoint budget must be >= 0 (0 = none)");
  if (options.grid.width < 0 || options.grid.height < 0) throw ConfigError("keypoint grid must not be negative");
  input_image(frame, input_depth());  // a frame without the image the plugin reads is a ConfigError
  detection_mask(frame);              // and so is a mask of the wrong size or type
  std::vector<cv::KeyPoint> keypoints = detect_keypoints(with_caller_mask(frame, options.mask), scratch);
  retain_strongest(keypoints, options.max_keypoints, options.grid, frame_size(frame));
  return keypoints;
}

namespace {

// Keypoints no descriptor can describe: centre outside the image, a size that
// is not positive, anything not finite. Dropped here so that no plugin ever
// samples outside the image for them (OpenCV's SIFT would describe them
// from clamped pixels). Returns the input indices of the rest.
std::vector<int> drop_undescribable(std::vector<cv::KeyPoint>& keypoints, cv::Size size) {
  std::vector<int> index;
  index.reserve(keypoints.size());
  std::size_t out = 0;
  for (std::size_t i = 0; i < keypoints.size(); ++i) {
    const cv::KeyPoint& k = keypoints[i];
    const bool inside = k.pt.x >= 0.f && k.pt.y >= 0.f && k.pt.x <= static_cast<float>(size.width - 1) &&
                        k.pt.y <= static_cast<float>(size.height - 1);  // false for NaN too
    if (!inside || !(k.size > 0.f) || !std::isfinite(k.size) || !std::isfinite(k.angle)) continue;
    keypoints[out++] = k;
    index.push_back(static_cast<int>(i));
  }
  keypoints.resize(out);
  return index;
}

}  // namespace

cv::Mat Descriptor::compute(const Frame& frame, std::vector<cv::KeyPoint>& keypoints, std::vector<int>* kept,
                            const DetectionScratch& scratch) const {
  const std::vector<int> describable = drop_undescribable(keypoints, input_image(frame, input_depth()).size());
  const std::size_t given = keypoints.size();
  std::vector<int> rows;
  rows.reserve(given);
  cv::Mat descriptors = describe(frame, keypoints, rows, scratch);
  const DescriptorInfo expected = info();
  if (descriptors.empty()) descriptors = cv::Mat(0, expected.length, expected.type);
  // A plugin that breaks its contract is a bug: fail loudly, never match garbage.
  if (descriptors.cols != expected.length || descriptors.type() != expected.type ||
      static_cast<std::size_t>(descriptors.rows) != keypoints.size() || rows.size() != keypoints.size())
    throw std::logic_error("descriptor returned " + std::to_string(descriptors.rows) + " x " +
                           std::to_string(descriptors.cols) + " (type " + std::to_string(descriptors.type()) +
                           ") for " + std::to_string(keypoints.size()) + " keypoints and " +
                           std::to_string(rows.size()) + " kept indices; declared " + std::to_string(expected.length) +
                           " columns of type " + std::to_string(expected.type));
  for (std::size_t i = 0; i < rows.size(); ++i)
    if (rows[i] < 0 || static_cast<std::size_t>(rows[i]) >= given || (i > 0 && rows[i] <= rows[i - 1]))
      throw std::logic_error("descriptor returned kept indices that are not increasing indices of the input");
  if (kept != nullptr) {
    for (int& row : rows) row = describable[static_cast<std::size_t>(row)];
    *kept = std::move(rows);
  }
  return descriptors;
}

FeatureSet detect_and_describe(const Extractor& extractor, const Descriptor* descriptor, const Frame& frame,
                               const DetectOptions& options) {
  FeatureSet set;
  set.frame = &frame;
  DetectionScratch scratch;
  set.keypoints = extractor.detect(frame, options, scratch);
  if (descriptor != nullptr) {
    set.norm = descriptor->norm();
    set.descriptors = descriptor->compute(frame, set.keypoints, nullptr, scratch);
  }
  return set;
}

cv::Mat detection_mask(const Frame& frame) {
  if (frame.mask.empty()) return {};
  const cv::Mat& image = !frame.img8.empty() ? frame.img8 : frame.raw16;
  if (frame.mask.size() != image.size() || frame.mask.type() != CV_8UC1)
    throw ConfigError("frame mask must be CV_8UC1 and the size of the image");
  return frame.mask;
}

}  // namespace firebot
