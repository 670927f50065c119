#include "bench/cnn_patch_export.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <memory>
#include <random>

#include <opencv2/imgproc.hpp>

#include "bench/ground_truth.h"
#include "core/error.h"
#include "features/features.h"
#include "core/progress.h"
#include "features/frame_preparation.h"
#include "core/registry.h"

namespace firebot::cnn {
namespace fs = std::filesystem;

// ---- .npy --------------------------------------------------------------------

namespace {

template <class T>
void write_npy_impl(const fs::path& file, const std::vector<T>& data, const std::vector<std::size_t>& shape,
                    const char* descr) {
  std::size_t count = 1;
  std::string dims;
  for (const std::size_t d : shape) {
    count *= d;
    dims += std::to_string(d) + ", ";
  }
  if (count != data.size()) throw Error("write_npy: shape does not match the data size");
  // "(N, S, S)" drops the last ", "; a 1-d shape keeps its comma: "(N,)".
  if (!dims.empty()) dims.resize(dims.size() - (shape.size() > 1 ? 2 : 1));
  std::string header = std::string("{'descr': '") + descr + "', 'fortran_order': False, 'shape': (" + dims + "), }";
  // Magic (6) + version (2) + length (2) + header, padded to 64 bytes, ending in '\n'.
  const std::size_t unpadded = 10 + header.size() + 1;
  header.append((64 - unpadded % 64) % 64, ' ');
  header += '\n';
  std::ofstream out(file, std::ios::binary);
  if (!out) throw DataError(file, "cannot create file");
  const auto length = static_cast<std::uint16_t>(header.size());
  out.write("\x93NUMPY\x01\x00", 8);
  const char length_le[2] = {static_cast<char>(length & 0xff), static_cast<char>(length >> 8)};
  out.write(length_le, 2);
  out.write(header.data(), static_cast<std::streamsize>(header.size()));
  out.write(reinterpret_cast<const char*>(data.data()), static_cast<std::streamsize>(data.size() * sizeof(T)));
  if (!out) throw DataError(file, "cannot write file");
}

}  // namespace

void write_npy(const fs::path& file, const std::vector<std::uint8_t>& data, const std::vector<std::size_t>& shape) {
  write_npy_impl(file, data, shape, "|u1");
}

void write_npy(const fs::path& file, const std::vector<std::int32_t>& data, const std::vector<std::size_t>& shape) {
  static_assert(sizeof(std::int32_t) == 4);
  write_npy_impl(file, data, shape, "<i4");  // x86-64 and arm64 are little-endian
}

// ---- exporter ----------------------------------------------------------------

namespace {

bool usable_at(const cv::Mat& mask, const cv::Point2f& p) {
  const int x = cvRound(p.x), y = cvRound(p.y);
  if (x < 0 || y < 0 || x >= mask.cols || y >= mask.rows) return false;
  return mask.empty() || mask.at<std::uint8_t>(y, x) != 0;
}

void append_patch(const cv::Mat& patch, std::vector<std::uint8_t>& out) {
  cv::Mat bytes;
  patch.convertTo(bytes, CV_8U);
  out.insert(out.end(), bytes.datastart, bytes.dataend);
}

struct Collected {
  std::vector<std::uint8_t> left, right;
  std::vector<std::int32_t> group, position;
  PatchExportResult counts;
  Json datasets = Json::array();
};

void collect_dataset(const fs::path& root, const PatchExportOptions& options,
                     const std::vector<std::unique_ptr<Extractor>>& extractors, Collected& c) {
  const AslDataset dataset(root);
  if (!dataset.calibration()) throw DataError(root, "no camera calibration: patches need rectified pairs");
  const Rectification rect = build_rectification(*dataset.calibration(), options.rectification_alpha);
  const StereoGroundTruth truth(root, *dataset.calibration(), rect);
  if (!truth.available())
    throw DataError(root, "no ground-truth depth (mav0/depth0): simulate with {\"depth_every\": N}");
  std::vector<std::size_t> indices;
  for (const std::size_t i : dataset.select(options.selection))
    if (!truth.depth_for(dataset.pairs()[i].t_ns).empty()) indices.push_back(i);

  FramePreparation preparation(options.thermal, rect);  // the benchmark's view of the pair
  const std::size_t patches_before = c.counts.patches;
  Progress progress("cnn-patches " + root.filename().string(), indices.size(), options.progress);
  for (const std::size_t index : indices) {
    progress.advance();
    StereoFrame pair = preparation.load(dataset, index);
    if (pair.left.frozen || pair.right.frozen) continue;  // a repeated image, not a new view
    const cv::Mat depth = truth.depth_for(pair.t_ns);
    const auto group = static_cast<std::int32_t>(c.counts.pairs_used);
    const std::size_t before = c.counts.patches;
    for (std::size_t e = 0; e < extractors.size(); ++e) {
      std::vector<cv::KeyPoint> keypoints = extractors[e]->detect(pair.left);
      // A seeded draw per (pair, extractor): the same options give the same file.
      std::mt19937_64 rng(options.seed * 0x9E3779B97F4A7C15ULL + index * 16 + e);
      std::shuffle(keypoints.begin(), keypoints.end(), rng);
      if (keypoints.size() > options.max_per_pair) keypoints.resize(options.max_per_pair);
      cv::Mat left_patch, right_patch;
      for (const cv::KeyPoint& kp : keypoints) {
        const auto right = truth.right_position(depth, kp.pt);
        if (!right) {
          ++c.counts.no_truth;
          continue;
        }
        cv::KeyPoint right_kp = kp;
        right_kp.pt = *right;
        if (!usable_at(pair.right.mask, *right) || !extract_patch(pair.left.img8, kp, options.geometry, left_patch) ||
            !extract_patch(pair.right.img8, right_kp, options.geometry, right_patch)) {
          ++c.counts.outside;
          continue;
        }
        append_patch(left_patch, c.left);
        append_patch(right_patch, c.right);
        c.group.push_back(group);
        c.position.push_back(static_cast<std::int32_t>(std::lround(kp.pt.x)));
        c.position.push_back(static_cast<std::int32_t>(std::lround(kp.pt.y)));
        ++c.counts.patches;
      }
    }
    if (c.counts.patches > before) ++c.counts.pairs_used;
  }
  progress.finish();
  Json scene;
  const fs::path scene_file = root / "scene.json";
  if (fs::exists(scene_file)) scene = read_json_file(scene_file.string());
  c.datasets.push_back({{"path", root.string()},
                        {"heat_level", scene.is_object() ? scene.value("heat_level", Json()) : Json()},
                        {"seed", scene.is_object() ? scene.value("seed", Json()) : Json()},
                        {"pairs_with_depth", indices.size()},
                        {"patches", c.counts.patches - patches_before}});
}

}  // namespace

PatchExportResult export_training_patches(const PatchExportOptions& options) {
  if (options.datasets.empty()) throw ConfigError("cnn-patches: no dataset");
  if (options.geometry.size != 32 && options.geometry.size != 64)
    throw ConfigError("cnn-patches: patch size " + std::to_string(options.geometry.size) + " is not 32 or 64");
  if (!(options.geometry.scale > 0.0)) throw ConfigError("cnn-patches: scale must be > 0");
  std::vector<std::unique_ptr<Extractor>> extractors;
  for (const auto& type : options.extractors) extractors.push_back(Registry<Extractor>::instance().create(type));
  if (extractors.empty()) throw ConfigError("cnn-patches: no extractor");

  Collected c;
  for (const auto& root : options.datasets) collect_dataset(root, options, extractors, c);
  if (c.counts.patches == 0) throw DataError(options.out, "no patch pairs found in the datasets");

  std::error_code ec;
  fs::create_directories(options.out, ec);
  if (ec) throw DataError(options.out, "cannot create folder: " + ec.message());
  const auto n = c.counts.patches, s = static_cast<std::size_t>(options.geometry.size);
  write_npy(options.out / "left.npy", c.left, {n, s, s});
  write_npy(options.out / "right.npy", c.right, {n, s, s});
  write_npy(options.out / "group.npy", c.group, {n});
  write_npy(options.out / "position.npy", c.position, {n, 2});
  const Json meta = {
      {"schema", "firebot.cnn_patches/1"},
      {"patch", {{"size", options.geometry.size}, {"scale", options.geometry.scale},
                 {"max_window", options.geometry.max_window}}},
      {"extractors", options.extractors},
      {"max_per_pair", options.max_per_pair},
      {"seed", options.seed},
      {"selection", {{"first", options.selection.first},
                     {"count", options.selection.count ? Json(*options.selection.count) : Json(0)},
                     {"stride", options.selection.stride}}},
      {"thermal", to_json(options.thermal)},
      {"datasets", c.datasets},
      {"pairs_used", c.counts.pairs_used},
      {"patches", c.counts.patches},
      {"skipped_no_truth", c.counts.no_truth},
      {"skipped_outside", c.counts.outside},
  };
  std::ofstream out(options.out / "meta.json");
  out << meta.dump(1) << '\n';
  if (!out) throw DataError(options.out / "meta.json", "cannot write file");
  return c.counts;
}

}  // namespace firebot::cnn
