// `firebot import rosbag|ros2bag|images`: recordings into the ASL layout that
// every other command reads (datasets/import/).

#include <iostream>
#include <memory>

#include "apps/commands.h"
#include "core/calibration_formats.h"
#include "core/error.h"
#include "datasets/import/image_folder.h"
#include "datasets/import/import_sink.h"
#include "datasets/import/ros1_bag.h"
#include "datasets/import/ros2_bag.h"

namespace firebot::cli {
namespace {
namespace fs = std::filesystem;

struct CommonArgs {
  std::string out;
  std::vector<std::string> calib;
  std::string imu_calib;
  double pair_tolerance_ms = 5.0;
  double start_s = 0.0;
  double duration_s = -1.0;
  bool quiet = false;
};

struct BagArgs {
  std::vector<std::string> bags;
  BagTopics topics;
  bool list = false;
};

struct FolderArgs {
  ImageFolderOptions folders;
  std::string left, right, stamps, imu;
};

void add_common_options(CLI::App* cmd, CommonArgs& args) {
  cmd->add_option("--out", args.out, "Output ASL sequence folder (must not hold a sequence yet)");
  cmd->add_option("--calib", args.calib,
                  "Stereo calibration: one OpenCV stereo file or Kalibr camchain.yaml, or two files (left right) "
                  "of ROS camera_info YAML or EuRoC sensor.yaml; wins over camera_info in a bag")
      ->expected(1, 2);
  cmd->add_option("--imu-calib", args.imu_calib, "IMU noise: EuRoC imu0/sensor.yaml or Kalibr imu.yaml");
  cmd->add_option("--pair-tolerance-ms", args.pair_tolerance_ms, "Max left/right time difference of a pair [ms]")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--start", args.start_s, "Skip this many seconds after the first message")->check(CLI::NonNegativeNumber);
  cmd->add_option("--duration", args.duration_s, "Import this many seconds (default: all)")->check(CLI::NonNegativeNumber);
  cmd->add_flag("--quiet", args.quiet, "No progress and no summary");
}

ImportOptions import_options(const CommonArgs& args, const std::string& source) {
  if (args.out.empty()) throw ConfigError("import: --out DIR is required");
  ImportOptions options;
  options.out = args.out;
  options.pair_tolerance_ns = static_cast<TimestampNs>(args.pair_tolerance_ms * 1e6);
  options.start_s = args.start_s;
  options.duration_s = args.duration_s;
  options.source = source;
  return options;
}

// Runs one importer into a sink; any error is recorded in import.json first.
template <typename Importer>
int run_import(const CommonArgs& args, const std::string& source, Importer importer) {
  // Calibration files are read before anything is written: a bad file is
  // a usage mistake, not a half-done import.
  std::optional<StereoCalibration> stereo;
  std::vector<fs::path> calib_files(args.calib.begin(), args.calib.end());
  if (!calib_files.empty()) stereo = read_stereo_calibration_files(calib_files);
  std::optional<ImuModel> imu;
  if (!args.imu_calib.empty()) imu = read_imu_noise_yaml(args.imu_calib);

  ImportSink sink(import_options(args, source));
  try {
    if (stereo) sink.set_calibration(*stereo, args.calib.size() == 1 ? args.calib[0] : args.calib[0] + " + " + args.calib[1]);
    if (imu) sink.set_imu_calibration(*imu, args.imu_calib);
    importer(sink, args.quiet ? 0 : -1);
    const ImportSummary summary = sink.finish();
    if (!args.quiet) std::cout << format_import_summary(summary);
  } catch (const Error& e) {
    sink.fail(e.what());
    throw;
  }
  return 0;
}

std::string space_joined(const std::vector<std::string>& parts) {
  std::string s;
  for (const std::string& p : parts) s += (s.empty() ? "" : " ") + p;
  return s;
}

void add_topic_options(CLI::App* cmd, BagArgs& args) {
  cmd->add_option("--left", args.topics.left, "Left camera topic (sensor_msgs Image or CompressedImage)");
  cmd->add_option("--right", args.topics.right, "Right camera topic");
  cmd->add_option("--imu", args.topics.imu, "IMU topic (sensor_msgs Imu)");
  cmd->add_option("--left-info", args.topics.left_info, "Left CameraInfo topic (calibration)");
  cmd->add_option("--right-info", args.topics.right_info, "Right CameraInfo topic (calibration and extrinsics)");
  cmd->add_flag("--receive-time", args.topics.receive_time, "Stamp with the bag's receive time, not the header stamp");
  cmd->add_flag("--list", args.list, "Print the topics with types, counts and rates, import nothing");
}

void print_topics(const std::vector<BagTopicStats>& topics) { std::cout << format_topic_table(topics); }

void add_import_command(CLI::App& app, Action& action) {
  auto* import = app.add_subcommand("import", "Recordings (ROS 1/2 bags, image folders) into the ASL layout");
  import->require_subcommand(1);

  auto common_bag = std::make_shared<CommonArgs>();
  auto bag = std::make_shared<BagArgs>();
  auto* rosbag = import->add_subcommand("rosbag", "ROS 1 bags (mono8/mono16/16UC1 Image, PNG CompressedImage, Imu, CameraInfo)");
  rosbag->add_option("bags", bag->bags, "One or more .bag files (merged in time order)")->required()->check(CLI::ExistingFile);
  add_topic_options(rosbag, *bag);
  add_common_options(rosbag, *common_bag);
  rosbag->callback([&action, common_bag, bag] {
    action = [common_bag, bag] {
      const std::vector<fs::path> files(bag->bags.begin(), bag->bags.end());
      if (bag->list) {
        print_topics(list_ros1_bags(files));
        return 0;
      }
      return run_import(*common_bag, "firebot import rosbag " + space_joined(bag->bags),
                        [&](ImportSink& sink, int progress) { import_ros1_bags(files, bag->topics, sink, progress); });
    };
  });

  auto common_bag2 = std::make_shared<CommonArgs>();
  auto bag2 = std::make_shared<BagArgs>();
  auto* ros2bag = import->add_subcommand("ros2bag", "ROS 2 bags in sqlite3 storage (folder with metadata.yaml and .db3)");
  ros2bag->add_option("bag", bag2->bags, "The rosbag2 folder or one .db3 file")->required()->expected(1);
  add_topic_options(ros2bag, *bag2);
  add_common_options(ros2bag, *common_bag2);
  ros2bag->callback([&action, common_bag2, bag2] {
    action = [common_bag2, bag2] {
      const fs::path folder = bag2->bags.at(0);
      if (bag2->list) {
        print_topics(list_ros2_bag(folder));
        return 0;
      }
      return run_import(*common_bag2, "firebot import ros2bag " + folder.string(),
                        [&](ImportSink& sink, int progress) { import_ros2_bag(folder, bag2->topics, sink, progress); });
    };
  });

  auto common_images = std::make_shared<CommonArgs>();
  auto folders = std::make_shared<FolderArgs>();
  auto* images = import->add_subcommand("images", "Folders of 8/16-bit PNG or TIFF frames, one per camera");
  images->add_option("--left", folders->left, "Folder of the left camera's images")->required();
  images->add_option("--right", folders->right, "Folder of the right camera's images")->required();
  images->add_option("--imu", folders->imu, "IMU CSV in EuRoC's imu0/data.csv columns");
  auto* stamps = images->add_option("--stamps", folders->stamps,
                                    "Timestamps: one per line in file-name order, or 'timestamp,filename' lines");
  images->add_option("--rate", folders->folders.rate_hz, "Frame rate [Hz]: t = index / rate")
      ->check(CLI::PositiveNumber)
      ->excludes(stamps);
  add_common_options(images, *common_images);
  images->callback([&action, common_images, folders] {
    action = [common_images, folders] {
      ImageFolderOptions options = folders->folders;
      options.left = folders->left;
      options.right = folders->right;
      options.stamps_file = folders->stamps;
      options.imu_csv = folders->imu;
      return run_import(*common_images, "firebot import images --left " + folders->left + " --right " + folders->right,
                        [&](ImportSink& sink, int progress) { import_image_folders(options, sink, progress); });
    };
  });
}

const CommandRegistrar kRegisterImport("import", add_import_command);

}  // namespace
}  // namespace firebot::cli
