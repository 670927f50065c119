// `firebot calib imu`: the IMU's noise from a static log (Allan deviation
// per axis, the defect check, a conservative EuRoC sensor.yaml) and, with
// --six-position, its bias, scale factor and misalignment (thesis sec. 4.1.4).

#include <fstream>
#include <iostream>

#include "apps/commands.h"
#include "calib/imu_calibration.h"
#include "calib/imu_calibration_document.h"
#include "core/calibration.h"
#include "core/error.h"
#include "core/progress.h"
#include "reports/allan_plot.h"
#include "slam/point_cloud.h"  // write_file_atomically

namespace firebot::cli {
namespace {
namespace fs = std::filesystem;

struct CalibImuArgs {
  calib::ImuCalibrationOptions options;
  std::string static_log, six_position, datasheet, out;
  bool quiet = false;
};

void write_outputs(const calib::ImuCalibrationResult& r, const fs::path& out) {
  std::error_code ec;
  fs::create_directories(out / "imu0", ec);
  if (ec) throw DataError(out / "imu0", "cannot create folder: " + ec.message());
  write_euroc_imu(out / "imu0" / "sensor.yaml", r.model,
                  "firebot calib imu from " + r.log_file.string() + ": the maximum over the good axes");
  slam::write_file_atomically(out / "allan.svg", report::allan_plot_svg(r));
  slam::write_file_atomically(out / "imu_calibration.json", calib::to_json(r).dump(2) + "\n");
  slam::write_file_atomically(out / "imu_calibration.md", calib::to_markdown(r));
}

int run(CalibImuArgs& args) {
  args.options.static_log = args.static_log;
  args.options.six_position_dir = args.six_position;
  args.options.datasheet = args.datasheet;
  calib::ImuCalibrationResult result;
  {
    Progress progress("calib imu: Allan deviation", 6, args.quiet ? 0 : -1);
    result = calib::calibrate_imu(args.options, [&](const std::string& label, std::size_t, std::size_t) {
      if (label == "allan") progress.advance();
    });
  }
  for (const auto& w : result.warnings) std::cerr << "warning: " << w << '\n';
  if (!args.quiet) {
    std::cout << "calib imu: " << result.log_file.string() << ", " << result.samples << " samples, "
              << result.duration_s << " s at " << result.rate_hz << " Hz (read " << result.read_seconds
              << " s, Allan " << result.allan_seconds << " s)\n"
              << calib::noise_summary(result);
    for (const auto& d : result.defects) std::cout << "flagged: " << d.reason << '\n';
    if (result.defects.empty()) std::cout << "defect check: no axis flagged\n";
    if (result.six_position)
      for (const auto& n : result.six_position->notes) std::cout << "six-position: " << n << '\n';
  }
  if (!args.out.empty()) {
    write_outputs(result, args.out);
    if (!args.quiet)
      std::cout << "wrote " << (fs::path(args.out) / "imu0" / "sensor.yaml").string()
                << ", allan.svg, imu_calibration.json, imu_calibration.md\n";
  }
  return 0;
}

void add_calib_imu_command(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand(
      "imu", "IMU noise (Allan deviation of a static log), defect check and six-position bias/scale/misalignment");
  auto args = std::make_shared<CalibImuArgs>();
  cmd->add_option("--static", args->static_log,
                  "Static log (hours at rest): an ASL folder (mav0/imu0/data.csv) or the data.csv itself")
      ->required();
  cmd->add_option("--six-position", args->six_position,
                  "Folder with x_up x_down y_up y_down z_up z_down, each an ASL folder (eqs. 20-27)");
  cmd->add_option("--datasheet", args->datasheet, "EuRoC or Kalibr imu yaml with the datasheet's noise (plotted, checked)");
  cmd->add_option("--out", args->out, "Output folder: imu0/sensor.yaml, allan.svg, imu_calibration.json/.md");
  cmd->add_option("--defect-factor", args->options.defect_factor,
                  "Flag an axis whose N or K exceeds this times the other axes' median (or the datasheet)")
      ->capture_default_str();
  cmd->add_option("--gravity", args->options.gravity_mps2, "Local gravity g_l [m/s^2]")->capture_default_str();
  cmd->add_option("--latitude", args->options.latitude_deg, "Latitude psi_l [deg] for the Earth rate (eqs. 25, 27)")
      ->check(CLI::Range(-90.0, 90.0))
      ->capture_default_str();
  cmd->add_option("--min-duration", args->options.min_duration_s, "Refuse static logs shorter than this [s]")
      ->capture_default_str();
  cmd->add_flag("--quiet", args->quiet, "No progress and no summary");
  cmd->callback([&action, args] { action = [args] { return run(*args); }; });
}

const ChildCommandRegistrar kRegisterCalibImu("calib", "imu", add_calib_imu_command);

}  // namespace
}  // namespace firebot::cli
