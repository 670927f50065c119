// `firebot calib`: without a subcommand, validates a stereo calibration,
// builds the rectification and writes it (R1 R2 P1 P2 Q, baseline) as OpenCV
// FileStorage. Its subcommands calibrate a rig from recordings (calib/):
// `calib stereo` (circle-grid board), `calib imu` (Allan variance,
// six-position), `calib cam-imu` (rotation and time offset), each in its own
// apps/cmd_calib_<name>.cpp.

#include <iostream>

#include "apps/commands.h"
#include "core/calibration.h"
#include "core/error.h"
#include "datasets/asl_dataset.h"

namespace firebot::cli {
namespace {

struct CalibArgs {
  std::string dataset;
  std::string opencv;
  std::string out;
  double alpha = 0.2;
};

int run(const CalibArgs& args) {
  if (args.dataset.empty() == args.opencv.empty())
    throw ConfigError(
        "calib: give exactly one of --dataset (EuRoC sensor.yaml files) or --opencv (K1 D1 K2 D2 R T file), or a "
        "subcommand (stereo, imu, cam-imu) to calibrate from recordings");
  if (args.out.empty()) throw ConfigError("calib: --out FILE is required to check a calibration");
  StereoCalibration stereo;
  if (!args.opencv.empty()) {
    stereo = read_opencv_stereo(args.opencv);
  } else {
    const auto mav0 = std::filesystem::path(args.dataset) / "mav0";
    stereo = stereo_from_euroc(read_euroc_camera(mav0 / "cam0" / "sensor.yaml"),
                               read_euroc_camera(mav0 / "cam1" / "sensor.yaml"));
  }
  const Rectification rect = build_rectification(stereo, args.alpha);
  write_rectification(args.out, rect);
  std::cout << "calib: " << rect.size.width << "x" << rect.size.height << ", alpha " << rect.alpha << ", baseline "
            << rect.baseline << " m, rectified f = " << rect.P1(0, 0) << " px; wrote " << args.out << '\n';
  return 0;
}

void add_calib_command(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand(
      "calib", "Check a stereo calibration and write its rectification; with a subcommand, calibrate a rig");
  auto args = std::make_shared<CalibArgs>();
  cmd->add_option("--dataset", args->dataset, "ASL sequence with mav0/cam0|cam1/sensor.yaml");
  cmd->add_option("--opencv", args->opencv, "OpenCV FileStorage stereo calibration (K1 D1 K2 D2 R T)");
  cmd->add_option("--out", args->out, "Output file (.yaml, .xml or .json)");
  cmd->add_option("--alpha", args->alpha, "Free scaling: 0 only valid pixels, 1 all source pixels")
      ->check(CLI::Range(0.0, 1.0));
  add_child_commands("calib", *cmd, action);
  // CLI11 runs a chosen subcommand's callback first: leave its action.
  cmd->callback([&action, args, cmd] {
    if (cmd->get_subcommands().empty()) action = [args] { return run(*args); };
  });
}

const CommandRegistrar kRegisterCalib("calib", add_calib_command);

}  // namespace
}  // namespace firebot::cli
