#include "datasets/import/ros_images.h"

#include <cstring>
#include <opencv2/imgcodecs.hpp>

#include "core/error.h"

namespace firebot {

namespace {

int bytes_per_pixel(const std::string& encoding) {
  if (encoding == "mono8" || encoding == "8UC1") return 1;
  if (encoding == "mono16" || encoding == "16UC1") return 2;
  return 0;
}

bool host_is_little_endian() {
  const std::uint16_t probe = 1;
  std::uint8_t first = 0;
  std::memcpy(&first, &probe, 1);
  return first == 1;
}

}  // namespace

bool is_thermal_encoding(const std::string& encoding) { return bytes_per_pixel(encoding) > 0; }

cv::Mat decode_ros_image(const RosImageView& image, const std::string& where) {
  const int bpp = bytes_per_pixel(image.encoding);
  if (bpp == 0)
    throw DataError(where, "encoding '" + image.encoding +
                               "' is not a thermal image; expected mono8, 8UC1, mono16 or 16UC1 (is this the right topic?)");
  if (image.width == 0 || image.height == 0) throw DataError(where, "image has no pixels (0 width or height)");
  const std::size_t row_bytes = static_cast<std::size_t>(image.width) * static_cast<std::size_t>(bpp);
  if (image.step < row_bytes)
    throw DataError(where, "step " + std::to_string(image.step) + " is shorter than a row of " +
                               std::to_string(row_bytes) + " bytes");
  if (image.size < static_cast<std::size_t>(image.height) * image.step)
    throw DataError(where, "data holds " + std::to_string(image.size) + " bytes, height x step needs " +
                               std::to_string(static_cast<std::size_t>(image.height) * image.step));
  cv::Mat out(static_cast<int>(image.height), static_cast<int>(image.width), bpp == 1 ? CV_8UC1 : CV_16UC1);
  for (int r = 0; r < out.rows; ++r)
    std::memcpy(out.ptr(r), image.data + static_cast<std::size_t>(r) * image.step, row_bytes);
  if (bpp == 2 && image.big_endian == host_is_little_endian()) {
    for (int r = 0; r < out.rows; ++r) {
      auto* p = out.ptr<std::uint16_t>(r);
      for (int c = 0; c < out.cols; ++c) p[c] = static_cast<std::uint16_t>((p[c] >> 8) | (p[c] << 8));
    }
  }
  return out;
}

cv::Mat decode_ros_compressed(const std::string& format, const std::uint8_t* data, std::size_t size,
                              const std::string& where) {
  static const std::uint8_t kPng[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  // compressed_depth_image_transport puts a 12-byte header before the PNG.
  std::size_t offset = 0;
  if (size >= 20 && std::memcmp(data, kPng, 8) != 0 && std::memcmp(data + 12, kPng, 8) == 0) offset = 12;
  if (size <= offset) throw DataError(where, "compressed image ('" + format + "') has no data");
  cv::Mat decoded;
  try {
    const cv::Mat buffer(1, static_cast<int>(size - offset), CV_8UC1, const_cast<std::uint8_t*>(data + offset));
    decoded = cv::imdecode(buffer, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    throw DataError(where, "compressed image ('" + format + "') does not decode: " + e.msg);
  }
  if (decoded.empty()) throw DataError(where, "compressed image ('" + format + "') does not decode");
  if (decoded.channels() != 1 || (decoded.depth() != CV_8U && decoded.depth() != CV_16U))
    throw DataError(where, "compressed image ('" + format + "') holds " + std::to_string(decoded.channels()) +
                               " channels of depth " + std::to_string(decoded.depth()) +
                               "; a thermal topic has one channel of 8 or 16 bits");
  return decoded;
}

}  // namespace firebot
