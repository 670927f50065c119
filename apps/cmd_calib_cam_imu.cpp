// `firebot calib cam-imu`: the rotation and time offset between the left
// camera and the IMU from a recording of the rig turned about all three
// axes (calib/camera_imu.h; thesis sec. 4.1.5). Writes OUT/cam0|cam1/
// sensor.yaml with the new T_BS, OUT/cam_imu.json (every number),
// OUT/cam_imu.md and OUT/cam_imu_rates.svg. The translation is not
// estimated: kept from the dataset's T_BS, or --translation (CAD, eq. 53).

#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>

#include "apps/commands.h"
#include "calib/cam_imu_extrinsics.h"
#include "calib/camera_imu.h"
#include "calib/camera_tracking.h"
#include "core/data_paths.h"
#include "core/error.h"
#include "reports/cam_imu_report.h"
#include "slam/imu_stream.h"
#include "slam/slam_config.h"
#include "slam/point_cloud.h"  // write_file_atomically

namespace firebot::cli {
namespace {

namespace fs = std::filesystem;

struct CamImuArgs {
  std::string dataset;
  std::string out = "out/calib_cam_imu";
  std::string translation;
  std::string config;
  double max_offset_s = 0.5;
  int rate_window = calib::CamImuOptions{}.rate_window_frames;
  bool quiet = false;
};

// "x,y,z" in metres.
Eigen::Vector3d parse_translation(const std::string& text) {
  std::istringstream in(text);
  Eigen::Vector3d t;
  char c1 = 0, c2 = 0;
  std::string rest;
  if (!(in >> t[0] >> c1 >> t[1] >> c2 >> t[2]) || c1 != ',' || c2 != ',' || (in >> rest) || !t.allFinite())
    throw ConfigError("--translation '" + text + "': expected x,y,z in metres (the IMU's origin in cam0's frame, eq. 53)");
  return t;
}

Json rows(const cv::Matx44d& T) {
  Json j = Json::array();
  for (int r = 0; r < 4; ++r) j.push_back(Json::array({T(r, 0), T(r, 1), T(r, 2), T(r, 3)}));
  return j;
}

// The IMU fit for the calibration, before the long tracking: sorted, finite.
std::vector<ImuSample> dataset_imu(const AslDataset& dataset) {
  const fs::path csv = dataset.root() / "mav0" / "imu0" / "data.csv";
  if (!dataset.imu_error().empty()) throw Error("calib cam-imu: " + dataset.imu_error());
  if (dataset.imu().empty())
    throw DataError(csv, "no IMU samples: the camera-IMU calibration compares the camera's rotation with the gyroscope's");
  const slam::ImuStream stream(dataset.imu(), csv.string());
  for (const auto& w : dataset.imu_warnings()) std::cerr << "warning: " << w << "\n";
  for (const auto& w : stream.warnings()) std::cerr << "warning: " << w << "\n";
  return stream.samples();
}

std::string fixed_ms(double seconds) {
  char text[32];
  std::snprintf(text, sizeof text, "%.2f", seconds * 1e3);
  return text;
}

void print_result(const calib::CamImuResult& r) {
  std::printf("calib cam-imu: %d of %d frames tracked, %d rate intervals, %d IMU samples\n", r.tracked, r.frames,
              r.rate_samples, r.imu_samples);
  const char* second = r.peak.second_correlation > -1 ? "next alignment" : "no other alignment";
  std::printf("calib cam-imu: time offset %.2f ms (IMU stamp - camera stamp; %s): |omega| FFT %.2f ms (correlation "
              "%.3f, %s %.3f), SLAM estimator %s\n",
              r.offset_s * 1e3, r.offset_refined ? "refined by the SLAM's estimator" : "the FFT's", r.peak.lag_s * 1e3,
              r.peak.correlation, second, r.peak.second_correlation,
              r.check.ok ? (fixed_ms(r.check.offset_s) + " ms").c_str() : "found no clear minimum");
  std::printf("calib cam-imu: R_cam0_imu (p_cam0 = R p_imu), residual RMS %.4f rad/s of %.3f rad/s:\n",
              r.residual_rms_rad_s, r.rate_rms_rad_s);
  for (int i = 0; i < 3; ++i)
    std::printf("    [%9.5f %9.5f %9.5f]\n", r.R_cam_imu(i, 0), r.R_cam_imu(i, 1), r.R_cam_imu(i, 2));
  for (const auto& w : r.warnings) std::cerr << "warning: " << w << "\n";
}

int run(const CamImuArgs& args) {
  const auto start = std::chrono::steady_clock::now();
  std::optional<Eigen::Vector3d> translation;
  if (!args.translation.empty()) translation = parse_translation(args.translation);
  const std::string config_file =
      args.config.empty() ? find_data_file("configs/slam/default.json").string() : args.config;
  const slam::SlamConfig config = slam::load_slam_config(config_file);

  const AslDataset dataset(args.dataset);
  const std::vector<ImuSample> imu = dataset_imu(dataset);
  const calib::CameraTrack track = calib::track_camera(dataset, config, args.quiet ? 0 : -1);
  calib::CamImuOptions options;
  options.max_offset_s = args.max_offset_s;
  options.rate_window_frames = args.rate_window;
  calib::CamImuResult result = calib::calibrate_camera_imu(track.orientations, imu, options, args.dataset);
  result.frames = track.frames;

  const StereoCalibration stereo = *dataset.calibration();
  const cv::Matx44d T_b_imu = dataset.imu_model() ? dataset.imu_model()->T_BS : cv::Matx44d::eye();
  report::CamImuReport rep;
  rep.dataset = args.dataset;
  rep.T_BS_cam0 = calib::cam0_body_pose(result.R_cam_imu, T_b_imu, stereo.left.T_BS, translation);
  rep.T_BS_cam1 = calib::cam1_body_pose(rep.T_BS_cam0, stereo);
  rep.translation_source = translation ? "from --translation " + args.translation + " (the IMU's origin in cam0, m)"
                                       : "cam0's position in the body frame kept from the dataset's cam0 T_BS";
  rep.tracking_s = track.seconds;

  const fs::path out = args.out;
  fs::create_directories(out / "cam0");
  fs::create_directories(out / "cam1");
  const std::string comment = "firebot calib cam-imu: T_BS rotation estimated from " + args.dataset +
                              " (offset " + std::to_string(result.offset_s) + " s); translation not estimated";
  CameraModel left = stereo.left, right = stereo.right;
  left.T_BS = rep.T_BS_cam0;
  right.T_BS = rep.T_BS_cam1;
  write_euroc_camera(out / "cam0" / "sensor.yaml", left, comment);
  write_euroc_camera(out / "cam1" / "sensor.yaml", right, comment);

  rep.total_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  Json j = calib::to_json(result);
  j["schema"] = "firebot.calib_cam_imu/1";
  j["dataset"] = args.dataset;
  j["slam_config"] = config_file;
  j["translation"] = {{"estimated", false},
                      {"source", rep.translation_source},
                      {"t_cam0_imu_m", translation ? Json::array({(*translation)[0], (*translation)[1], (*translation)[2]})
                                                   : Json()}};
  j["T_BS_cam0"] = rows(rep.T_BS_cam0);
  j["T_BS_cam1"] = rows(rep.T_BS_cam1);
  j["tracking"] = {{"lost_frames", track.lost}, {"frozen_frames", track.frozen}, {"seconds", track.seconds}};
  j["total_seconds"] = rep.total_s;
  slam::write_file_atomically(out / "cam_imu.json", j.dump(2) + "\n");
  slam::write_file_atomically(out / "cam_imu.md", report::cam_imu_markdown(result, rep));
  slam::write_file_atomically(out / "cam_imu_rates.svg", report::cam_imu_rates_svg(result));
  if (!args.quiet) {
    print_result(result);
    std::printf("calib cam-imu: translation not estimated (%s); wrote %s/cam0|cam1/sensor.yaml, cam_imu.json, "
                "cam_imu.md, cam_imu_rates.svg in %.1f s\n",
                rep.translation_source.c_str(), args.out.c_str(), rep.total_s);
  }
  return 0;
}

void add_cam_imu_command(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand(
      "cam-imu",
      "Camera-IMU rotation and time offset from a recording of the rig turned about all three axes (thesis sec. "
      "4.1.5): stereo tracking gives the camera's rates, |omega| correlation by FFT the offset, Procrustes (SVD) "
      "the rotation; writes cam0|cam1/sensor.yaml with the new T_BS, cam_imu.json, cam_imu.md, cam_imu_rates.svg");
  auto args = std::make_shared<CamImuArgs>();
  cmd->add_option("--dataset", args->dataset, "ASL sequence with a stereo calibration and mav0/imu0")->required();
  cmd->add_option("--out", args->out, "Output folder")->capture_default_str();
  cmd->add_option("--translation", args->translation,
                  "x,y,z: the IMU's origin in cam0's frame [m] (CAD, eq. 53); default: keep cam0's position in the "
                  "dataset's T_BS (the translation is never estimated)");
  cmd->add_option("--config", args->config, "SLAM config for the tracking (default configs/slam/default.json)");
  cmd->add_option("--max-offset", args->max_offset_s, "Time offsets searched: +- this many seconds")
      ->check(CLI::Range(0.02, 5.0))
      ->capture_default_str();
  cmd->add_option("--rate-window", args->rate_window,
                  "Camera rates over this many frame intervals (1: consecutive poses, as eqs. 30-33 in the thesis; "
                  "longer: less pose noise per rate, the IMU averaged alike)")
      ->check(CLI::Range(1, 20))
      ->capture_default_str();
  cmd->add_flag("--quiet", args->quiet, "No progress and no summary");
  cmd->callback([&action, args] { action = [args] { return run(*args); }; });
}

const ChildCommandRegistrar kRegisterCalibCamImu("calib", "cam-imu", add_cam_imu_command);

}  // namespace
}  // namespace firebot::cli
