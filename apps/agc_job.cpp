#include "apps/agc_job.h"

#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/progress.h"
#include "features/frame_preparation.h"

namespace firebot {
namespace {

Json frame_record(const ThermalStats& stats) {
  return {{"low", stats.agc.low},
          {"high", stats.agc.high},
          {"gain", stats.agc.gain},
          {"mean_brightness", stats.agc.mean_brightness},
          {"masked_fraction", stats.masked_fraction},
          {"frozen", stats.frozen},
          {"range_collapsed", stats.agc.range_collapsed}};
}

void add_to_histogram(const cv::Mat& raw16, std::size_t bin_width, std::vector<std::uint64_t>& histogram) {
  for (int r = 0; r < raw16.rows; ++r) {
    const auto* row = raw16.ptr<std::uint16_t>(r);
    for (int c = 0; c < raw16.cols; ++c) ++histogram[row[c] / bin_width];
  }
}

void write_png(const std::filesystem::path& file, const cv::Mat& image) {
  bool ok = false;
  try {
    ok = cv::imwrite(file.string(), image);
  } catch (const cv::Exception& e) {
    throw DataError(file, std::string("cannot write PNG: ") + e.what());
  }
  if (!ok) throw DataError(file, "cannot write PNG");
}

void write_json(const std::filesystem::path& file, const Json& json) {
  std::ofstream out(file);
  out << json.dump(1) << '\n';
  if (!out) throw DataError(file, "cannot write JSON");
}

void write_camera_images(const std::filesystem::path& camera_dir, const Frame& frame) {
  const std::string name = std::to_string(frame.t_ns) + ".png";
  write_png(camera_dir / "preview" / name, frame.img8);
  write_png(camera_dir / "overlay" / name, mask_overlay(frame.img8, frame.mask));
}

}  // namespace

cv::Mat mask_overlay(const cv::Mat& img8, const cv::Mat& mask) {
  cv::Mat bgr;
  cv::cvtColor(img8, bgr, cv::COLOR_GRAY2BGR);
  if (mask.empty()) return bgr;
  for (int r = 0; r < bgr.rows; ++r) {
    const auto* m = mask.ptr<std::uint8_t>(r);
    auto* p = bgr.ptr<cv::Vec3b>(r);
    for (int c = 0; c < bgr.cols; ++c)
      if (m[c] == 0) p[c] = cv::Vec3b(p[c][0] / 2, p[c][1] / 2, static_cast<std::uint8_t>(128 + p[c][2] / 2));
  }
  return bgr;
}

AgcJobSummary run_agc_job(const AgcJobOptions& options) {
  const AslDataset dataset(options.dataset, options.pairing);
  const auto indices = dataset.select(options.selection);
  if (options.histogram_bin_width == 0 || 65536 % options.histogram_bin_width != 0)
    throw ConfigError("agc: histogram bin width must divide 65536");

  std::error_code ec;
  std::filesystem::create_directories(options.out, ec);
  if (ec) throw DataError(options.out, "cannot create output folder: " + ec.message());
  if (options.write_images)
    for (const char* cam : {"cam0", "cam1"})
      for (const char* kind : {"preview", "overlay"}) std::filesystem::create_directories(options.out / cam / kind);

  AgcJobSummary summary;
  summary.unpaired_left = dataset.pairing().unpaired_left.size();
  summary.unpaired_right = dataset.pairing().unpaired_right.size();
  summary.json_file = options.out / "agc.json";

  Json frames = Json::array();
  std::vector<std::uint64_t> histogram(65536 / options.histogram_bin_width, 0);
  FramePreparation preparation(options.thermal);  // the cameras' geometry: no rectification
  std::string error;

  try {
    PrefetchingReader reader(dataset, indices);
    Progress progress("agc", indices.size(), options.progress);
    while (auto pair = reader.next()) {
      const ThermalStats left = preparation.prepare(pair->left, Side::Left);
      const ThermalStats right = preparation.prepare(pair->right, Side::Right);
      add_to_histogram(pair->left.raw16, options.histogram_bin_width, histogram);
      add_to_histogram(pair->right.raw16, options.histogram_bin_width, histogram);
      if (options.write_images) {
        write_camera_images(options.out / "cam0", pair->left);
        write_camera_images(options.out / "cam1", pair->right);
      }
      frames.push_back({{"index", pair->index},
                        {"t_ns", pair->t_ns},
                        {"cam0", frame_record(left)},
                        {"cam1", frame_record(right)}});
      summary.frozen_frames += static_cast<std::size_t>(left.frozen) + static_cast<std::size_t>(right.frozen);
      ++summary.pairs_processed;
      progress.advance();
    }
  } catch (const Error& e) {
    error = e.what();  // keep what was done; write it below, then report
  }

  std::uint64_t total = 0;
  for (auto count : histogram) total += count;
  Json unpaired_left = Json::array(), unpaired_right = Json::array();
  for (const auto& entry : dataset.pairing().unpaired_left) unpaired_left.push_back(entry.t_ns);
  for (const auto& entry : dataset.pairing().unpaired_right) unpaired_right.push_back(entry.t_ns);
  const Json report = {
      {"schema", "firebot.agc/1"},
      {"dataset", std::filesystem::absolute(options.dataset).string()},
      {"config", to_json(options.thermal)},
      {"pairs_selected", indices.size()},
      {"pairs_processed", summary.pairs_processed},
      {"completed", error.empty()},
      {"error", error.empty() ? Json() : Json(error)},
      {"unpaired", {{"cam0_t_ns", unpaired_left}, {"cam1_t_ns", unpaired_right}}},
      {"frames", frames},
      {"histogram", {{"bin_width", options.histogram_bin_width}, {"total", total}, {"counts", histogram}}},
  };
  write_json(summary.json_file, report);
  if (!error.empty()) throw DataError(options.dataset, "agc stopped after " + std::to_string(summary.pairs_processed) +
                                                           " pairs (partial results in " + summary.json_file.string() +
                                                           "): " + error);
  return summary;
}

}  // namespace firebot
