// `firebot calib stereo`: the stereo pair calibrated from a recording of a
// heated circle-grid board (calib/stereo_calibration.h), written as EuRoC
// sensor.yaml for cam0/cam1 and OpenCV FileStorage, with its report.

#include <iostream>
#include <optional>

#include "apps/commands.h"
#include "calib/stereo_calibration.h"
#include "core/calibration_formats.h"
#include "core/error.h"
#include "core/progress.h"
#include "reports/stereo_calibration_report.h"

namespace firebot::cli {
namespace {
namespace fs = std::filesystem;

struct CalibStereoArgs {
  std::string dataset;
  std::string out;
  std::string grid = "4x11";
  double spacing = 0.043;
  std::string distortion = "k3";
  bool mono_first = false;
  int max_frames = 60;
  double alpha = 0.2;
  bool no_table4 = false;
  std::vector<std::string> compare;
  int threads = 0;
  bool quiet = false;
};

cv::Size parse_grid(const std::string& text) {
  const auto x = text.find('x');
  try {
    if (x != std::string::npos) {
      std::size_t used = 0;
      const int w = std::stoi(text.substr(0, x), &used);
      std::size_t used2 = 0;
      const int h = std::stoi(text.substr(x + 1), &used2);
      if (used == x && used2 == text.size() - x - 1 && w >= 2 && h >= 3) return {w, h};
    }
  } catch (const std::exception&) {
  }
  throw ConfigError("calib stereo: --grid '" + text + "' is not COLUMNSxROWS (circles per row x rows, e.g. 4x11)");
}

// The cameras' T_BS: cam0 at the body origin (a calibration recording knows
// no IMU; `calib cam-imu` sets the body later), cam1 where R, T put it.
StereoCalibration with_body_frames(StereoCalibration s) {
  s.left.T_BS = cv::Matx44d::eye();
  s.right.T_BS = right_T_BS(s);
  return s;
}

int run(const CalibStereoArgs& args) {
  calib::StereoCalibrationOptions options;
  options.pattern = parse_grid(args.grid);
  options.step_m = args.spacing;
  options.distortion = args.distortion;
  options.mono_first = args.mono_first;
  options.max_frames = args.max_frames;
  options.alpha = args.alpha;
  options.table4 = !args.no_table4;
  options.threads = args.threads;
  std::optional<StereoCalibration> reference;
  if (!args.compare.empty()) {
    std::vector<fs::path> files(args.compare.begin(), args.compare.end());
    reference = read_stereo_calibration_files(files);
  }
  calib::StereoCalibrationResult result;
  {
    std::optional<Progress> progress;
    result = calib::calibrate_stereo_dataset(args.dataset, options, [&](std::size_t done, std::size_t total) {
      if (!progress) progress.emplace("calib stereo: detecting", total, args.quiet ? 0 : -1);
      (void)done;
      progress->advance(1);
    });
  }
  const StereoCalibration calibration = with_body_frames(result.result.calibration);
  const fs::path out(args.out);
  fs::create_directories(out / "cam0");
  fs::create_directories(out / "cam1");
  write_euroc_camera(out / "cam0" / "sensor.yaml", calibration.left, "firebot calib stereo: left thermal camera");
  write_euroc_camera(out / "cam1" / "sensor.yaml", calibration.right, "firebot calib stereo: right thermal camera");
  write_opencv_stereo(out / "stereo.yaml", calibration);
  write_rectification(out / "rectification.yaml", result.rectification);
  report::write_stereo_calibration_report(out, result, options, reference);
  if (!args.quiet) {
    const auto& f = result.result;
    std::cout << "calib stereo: " << result.selected.size() << " of " << result.observations.size()
              << " pairs fitted; reprojection RMS " << f.reprojection_rms_px << " px; held-out eq. 16 RMS "
              << f.held_out_epipolar.rms_eq16 << " (" << f.held_out_epipolar.rms_line_distance_px
              << " px from the epipolar lines), eq. 19 dy RMS " << f.held_out_rows.rms_px << " px; baseline "
              << cv::norm(f.calibration.T) * 1000 << " mm\n";
    if (reference) {
      const auto d = calib::compare_calibrations(f.calibration, *reference);
      std::cout << "calib stereo: against " << args.compare.front() << ": fx " << d.fx_percent[0] << " / "
                << d.fx_percent[1] << " %, cy " << d.cy_percent[0] << " / " << d.cy_percent[1] << " %, baseline "
                << d.baseline_percent << " %, rotation " << d.rotation_deg << " deg\n";
    }
    std::cout << "calib stereo: detection " << result.seconds_detection << " s, calibration "
              << result.seconds_calibration << " s; wrote " << (out / "cam0" / "sensor.yaml").string() << ", cam1, "
              << "stereo.yaml, rectification.yaml and the report " << (out / "stereo_calibration.md").string() << '\n';
  }
  return 0;
}

void add_calib_stereo_command(CLI::App& parent, Action& action) {
  auto* cmd = parent.add_subcommand("stereo", "Calibrate the stereo pair from a recording of a heated circle-grid board");
  auto args = std::make_shared<CalibStereoArgs>();
  cmd->add_option("--dataset", args->dataset, "ASL recording of the board (mav0/cam0|cam1; no calibration needed)")
      ->required();
  cmd->add_option("--out", args->out, "Output folder: cam0|cam1/sensor.yaml, stereo.yaml, rectification.yaml, report")
      ->required();
  cmd->add_option("--grid", args->grid, "Asymmetric circle grid, circles per row x rows (OpenCV's pattern size)");
  cmd->add_option("--spacing", args->spacing, "Grid step [m] (OpenCV's square size; the thesis's board: 0.043)")
      ->check(CLI::Range(1e-4, 10.0));
  cmd->add_option("--distortion", args->distortion, "Lens model: k2, k3, k4 (rational) or k3p (k3 + thin prism)")
      ->check(CLI::IsMember(calib::distortion_choices()));
  cmd->add_flag("--mono-first", args->mono_first,
                "Intrinsics from two monocular calibrations (all frames each camera saw), then only R, T");
  cmd->add_option("--max-frames", args->max_frames, "Board views chosen for each fit (by spread of position, size, tilt)")
      ->check(CLI::Range(6, 1000));
  cmd->add_option("--alpha", args->alpha, "Free scaling of the rectification: 0 only valid pixels, 1 all")
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_flag("--no-table4", args->no_table4, "Skip the comparison of table 4's four settings");
  cmd->add_option("--compare", args->compare,
                  "A known calibration to compare with (any format firebot import --calib reads; one or two files)")
      ->expected(1, 2);
  cmd->add_option("--threads", args->threads, "Detection threads (0 = all cores)")->check(CLI::NonNegativeNumber);
  cmd->add_flag("--quiet", args->quiet, "No progress and no summary");
  cmd->callback([&action, args] { action = [args] { return run(*args); }; });
}

const ChildCommandRegistrar kRegisterCalibStereo("calib", "stereo", add_calib_stereo_command);

}  // namespace
}  // namespace firebot::cli
