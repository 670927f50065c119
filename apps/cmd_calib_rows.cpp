// `firebot calib rows`: checks a stereo calibration against a recording of
// any scene, from the rows of the stereo matches (slam/stereo_self_calibration.h,
// what `firebot slam` does before every run), and writes the corrected
// calibration: OUT/cam0/sensor.yaml (as it was), OUT/cam1/sensor.yaml (the
// right lens's k1/k2 and the right camera's rotation corrected when the fit
// explains the rows), OUT/rows.json (every number). A calibration a little
// off is fixed for every tool that reads sensor.yaml; one far off is reported,
// for `firebot calib stereo` with a board.

#include <cstdio>
#include <iostream>

#include "apps/commands.h"
#include "core/calibration.h"
#include "core/data_paths.h"
#include "core/error.h"
#include "datasets/asl_dataset.h"
#include "features/pipeline.h"
#include "slam/point_cloud.h"  // write_file_atomically
#include "slam/slam_config.h"
#include "slam/stereo_self_calibration.h"

namespace firebot::cli {
namespace {

namespace fs = std::filesystem;

struct CalibRowsArgs {
  std::string dataset;
  std::string out = "out/calib_rows";
  std::string config;
  int frames = 40;
  bool quiet = false;
};

int run(const CalibRowsArgs& args) {
  const std::string config_file =
      args.config.empty() ? find_data_file("configs/slam/default.json").string() : args.config;
  slam::SlamConfig config = slam::load_slam_config(config_file);
  config.self_calibration.frames = args.frames;
  config.self_calibration.span_frames = 100000;  // the whole recording
  const AslDataset dataset(args.dataset);
  if (!dataset.calibration())
    throw DataError(fs::path(args.dataset) / "mav0/cam0/sensor.yaml",
                    "no stereo calibration to check (cam0 and cam1 sensor.yaml with intrinsics and T_BS)");
  if (dataset.pairs().empty()) throw DataError(args.dataset, "no stereo pairs (cam0 and cam1 share no timestamps)");
  const StereoCalibration stereo = *dataset.calibration();  // calibration() returns a copy
  const Rectification rect = build_rectification(stereo, config.rectification_alpha);
  const Pipeline pipeline(config.pipeline, config_file + ": pipeline");
  std::vector<std::size_t> indices(dataset.pairs().size());
  for (std::size_t i = 0; i < indices.size(); ++i) indices[i] = i;
  const slam::StereoSelfCalibration result = slam::self_calibrate(dataset, indices, config, pipeline, rect);

  const fs::path out = args.out;
  fs::create_directories(out / "cam0");
  fs::create_directories(out / "cam1");
  const CameraModel right = result.applied ? slam::corrected_right_camera(stereo.right, result.correction) : stereo.right;
  const std::string comment = result.applied ? "firebot calib rows: right lens and rotation corrected from the stereo "
                                               "matches of " + args.dataset
                                             : "firebot calib rows: unchanged (" + result.reason + ")";
  write_euroc_camera(out / "cam0" / "sensor.yaml", stereo.left, "firebot calib rows: unchanged");
  write_euroc_camera(out / "cam1" / "sensor.yaml", right, comment);
  Json j = result.to_json(true);
  j["schema"] = "firebot.calib_rows/1";
  j["dataset"] = args.dataset;
  j["slam_config"] = config_file;
  j["elapsed_ms"] = result.elapsed_ms;
  slam::write_file_atomically(out / "rows.json", j.dump(2) + "\n");
  if (!args.quiet) {
    std::printf("calib rows: %zu pairs, %zu stereo matches, median |row difference| %.2f px -> %.2f px\n",
                result.frames, result.matches, result.median_abs_before_px, result.median_abs_after_px);
    std::printf("calib rows: %s: %s\n", result.applied ? "corrected" : "not corrected", result.reason.c_str());
    if (result.applied) std::printf("calib rows: right camera %s\n", result.correction.text().c_str());
    std::printf("calib rows: wrote %s/cam0|cam1/sensor.yaml, rows.json\n", args.out.c_str());
  }
  return 0;
}

void add_rows_command(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand(
      "rows",
      "Check a stereo calibration on a recording of any scene: the rows of its stereo matches must meet after "
      "rectification. Fits the right lens's k1/k2 and the right camera's pitch/roll to them (what `firebot slam` "
      "does before a run) and writes cam0|cam1/sensor.yaml with the correction when it explains the rows, and "
      "rows.json");
  auto args = std::make_shared<CalibRowsArgs>();
  cmd->add_option("--dataset", args->dataset, "ASL sequence with mav0/cam0|cam1 images and sensor.yaml")->required();
  cmd->add_option("--out", args->out, "Output folder")->capture_default_str();
  cmd->add_option("--config", args->config, "SLAM config: pipeline, thermal settings, frontend and the fit's limits "
                                            "(default configs/slam/default.json)");
  cmd->add_option("--frames", args->frames, "Pairs spread over the recording whose stereo matches are fitted")
      ->check(CLI::Range(3, 1000))
      ->capture_default_str();
  cmd->add_flag("--quiet", args->quiet, "No summary");
  cmd->callback([&action, args] { action = [args] { return run(*args); }; });
}

const ChildCommandRegistrar kRegisterCalibRows("calib", "rows", add_rows_command);

}  // namespace
}  // namespace firebot::cli
