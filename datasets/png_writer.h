#pragma once
// A fast PNG encoder for greyscale 8- and 16-bit images: the simulator's and
// the dataset writer's output path.
//
// Why not cv::imwrite: on a 640 x 512 16-bit thermal image it spends about
// 11 ms, mostly in zlib's LZ77 search (already its fastest setting), a
// quarter of what the simulator spent per image. Sensor noise leaves LZ77
// little to find: after PNG's "Sub" filter, Huffman coding alone gets within
// 6 % of its size (BM_Simulator_EncodePng16_640_*: 353 vs 332 KB on a
// garage-warm image, 2.0 vs 11.2 ms). So this writes one PNG with one
// IDAT chunk holding a zlib stream of one dynamic-Huffman deflate block of
// literals only (RFC 1950/1951), falling back to stored blocks where Huffman
// coding would not shrink the data. Any PNG reader opens the result.

#include <cstdint>
#include <filesystem>
#include <opencv2/core.hpp>
#include <vector>

namespace firebot {

// The PNG file's bytes for a CV_8UC1 or CV_16UC1 image (ConfigError otherwise).
std::vector<std::uint8_t> encode_png(const cv::Mat& image);

// Writes encode_png(image) to `file`; DataError naming the file on failure.
void write_png(const std::filesystem::path& file, const cv::Mat& image);

}  // namespace firebot
