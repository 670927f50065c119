#pragma once
// Reading and writing sequences in the ASL/EuRoC layout:
//
//   <seq>/mav0/cam0/data/<t_ns>.png   16-bit (or 8-bit) left images
//   <seq>/mav0/cam0/data.csv          #timestamp [ns],filename
//   <seq>/mav0/cam0/sensor.yaml
//   <seq>/mav0/cam1/...               right camera
//   <seq>/mav0/imu0/data.csv          t_ns, w_x w_y w_z [rad/s], a_x a_y a_z [m/s^2]
//   <seq>/mav0/imu0/sensor.yaml
//   <seq>/mav0/state_groundtruth_estimate0/data.csv  body (IMU) state, EuRoC's columns
//   <seq>/groundtruth.tum             left camera poses (TUM)
//
// Frames (EuRoC): every sensor.yaml's T_BS is the sensor in the body frame;
// in EuRoC and the simulator the body is the IMU (imu0 T_BS = identity), in
// older firebot sequences it was the left camera (cam0 T_BS = identity).
// The ASL ground truth is the body, groundtruth.tum the left camera; when a
// sequence has only one of them the other is derived through cam0's T_BS:
// T_w_cam0 = T_w_body * T_BS_cam0.
//
// Every error is a DataError naming the file (and the line for CSV files).

#include <condition_variable>
#include <deque>
#include <exception>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "core/calibration.h"
#include "core/frame.h"

namespace firebot {

struct ImuSample {
  TimestampNs t_ns = 0;
  cv::Vec3d gyro;   // rad/s
  cv::Vec3d accel;  // m/s^2
};

// A pose of a frame (the body or a camera) in the world frame at time t.
struct PoseStamped {
  TimestampNs t_ns = 0;
  cv::Vec3d position;
  cv::Vec4d quaternion_wxyz{1, 0, 0, 0};  // unit quaternion w, x, y, z
};

// One row of an ASL/EuRoC ground truth: the body pose, and where the file
// has EuRoC's 17 columns, its velocity in the world and the IMU biases.
struct BodyState {
  TimestampNs t_ns = 0;
  cv::Vec3d position;
  cv::Vec4d quaternion_wxyz{1, 0, 0, 0};
  cv::Vec3d velocity;    // world frame [m/s]
  cv::Vec3d gyro_bias;   // IMU frame [rad/s]
  cv::Vec3d accel_bias;  // IMU frame [m/s^2]
  bool has_velocity = false;
  bool has_bias = false;
  PoseStamped pose() const { return {t_ns, position, quaternion_wxyz}; }
};

// T_w_s = T_w_p * T_ps: a pose composed with a rigid transform on the right
// (e.g. the body pose with cam0's T_BS gives the camera pose).
PoseStamped compose(const PoseStamped& pose, const cv::Matx44d& T);

// One image listed in a camera's data.csv.
struct ImageEntry {
  TimestampNs t_ns = 0;
  std::filesystem::path file;  // absolute path to the PNG
};

// A stereo pair matched by timestamp.
struct StereoEntry {
  TimestampNs t_ns = 0;  // the left timestamp
  ImageEntry left;
  ImageEntry right;
};

struct PairingOptions {
  // Left and right images closer than this in time form a pair.
  TimestampNs tolerance_ns = 5'000'000;  // 5 ms, well below a 20 fps period
};

struct PairingResult {
  std::vector<StereoEntry> pairs;
  std::vector<ImageEntry> unpaired_left;   // reported, never silently dropped
  std::vector<ImageEntry> unpaired_right;
};

// Which pairs of a sequence to use.
struct FrameSelection {
  std::size_t first = 0;              // index of the first pair
  std::optional<std::size_t> count;   // number of pairs after stride; all when empty
  std::size_t stride = 1;             // every stride-th pair
};

// CSV readers. Lines starting with '#' and blank lines are skipped; any other
// line that does not parse, and any timestamp that does not increase, is a
// DataError with the 1-based line number.
std::vector<ImageEntry> read_camera_csv(const std::filesystem::path& data_csv);
std::vector<ImuSample> read_imu_csv(const std::filesystem::path& data_csv);
// The same for a recording that may be damaged: malformed lines (a last line
// cut short by an interrupted recording, mostly) are skipped with one
// warning naming the file and line; the order and non-finite values are left
// to the consumer (slam/imu_stream.h sorts, de-duplicates and drops them,
// each with a warning).
std::vector<ImuSample> read_imu_csv_tolerant(const std::filesystem::path& data_csv, std::vector<std::string>& warnings);
// ASL ground truth: 't_ns, p, q_wxyz' and more columns; with 17 or more,
// columns 9-17 are EuRoC's velocity, gyro bias and accelerometer bias.
std::vector<BodyState> read_body_groundtruth_asl(const std::filesystem::path& data_csv);
// The poses of read_body_groundtruth_asl().
std::vector<PoseStamped> read_groundtruth_asl(const std::filesystem::path& data_csv);
std::vector<PoseStamped> read_groundtruth_tum(const std::filesystem::path& tum_file);

PairingResult pair_by_timestamp(const std::vector<ImageEntry>& left, const std::vector<ImageEntry>& right,
                                const PairingOptions& options = {});

// Loads one thermal PNG as a Frame: raw16 always filled (8-bit values widened),
// img8 filled only for 8-bit sources (the AGC fills it for 16-bit ones).
// Throws DataError for a missing, unreadable or corrupt file, or a file that is
// not single-channel 8- or 16-bit.
Frame load_thermal_png(const std::filesystem::path& file, TimestampNs t_ns);

// An opened ASL sequence.
// The ground truth of a sequence folder in both frames, and where each came
// from (a file of that frame, or derived from the other through T_BS_cam0).
// Missing files give empty lists; malformed ones throw DataError.
struct SequenceGroundTruth {
  std::vector<PoseStamped> camera;  // left camera
  std::vector<BodyState> body;
  std::filesystem::path camera_file, body_file;  // the file each was read or derived from
  bool camera_derived = false, body_derived = false;
};
SequenceGroundTruth read_sequence_groundtruth(const std::filesystem::path& root, const cv::Matx44d& T_BS_cam0);
// cam0's T_BS of a sequence folder (mav0/cam0/sensor.yaml), identity
// without that file: the body is then taken to be the left camera.
cv::Matx44d read_cam0_T_BS(const std::filesystem::path& root);

class AslDataset {
 public:
  // Throws DataError when <root>/mav0/cam0 or cam1 (or their data.csv) is
  // missing or malformed. Calibration, IMU and ground truth are optional.
  explicit AslDataset(const std::filesystem::path& root, const PairingOptions& pairing = {});

  const std::filesystem::path& root() const { return root_; }
  const PairingResult& pairing() const { return pairing_; }
  const std::vector<StereoEntry>& pairs() const { return pairing_.pairs; }

  std::optional<StereoCalibration> calibration() const { return calibration_; }
  std::optional<ImuModel> imu_model() const { return imu_model_; }
  // Samples in file order (read_imu_csv_tolerant); what was skipped; and why
  // the IMU could not be read at all (empty when it could).
  const std::vector<std::string>& imu_warnings() const { return imu_warnings_; }
  const std::string& imu_error() const { return imu_error_; }
  const std::vector<ImuSample>& imu() const { return imu_; }
  // The left camera in the world: groundtruth.tum, else the ASL body ground
  // truth through cam0's T_BS. Empty without ground truth.
  const std::vector<PoseStamped>& camera_groundtruth() const { return groundtruth_.camera; }
  // The body (IMU) in the world: the ASL file (with velocity and biases when
  // it has EuRoC's columns), else groundtruth.tum through cam0's T_BS^-1.
  const std::vector<BodyState>& body_groundtruth() const { return groundtruth_.body; }

  // Indices into pairs() selected by `selection` (range and stride).
  std::vector<std::size_t> select(const FrameSelection& selection) const;

  // Loads pair `index` (left and right), checking that both images have the
  // same size, that the size matches the calibration when there is one, and
  // that the bit depth equals the depth of the sequence (the first pair's).
  StereoFrame load_pair(std::size_t index) const;

 private:
  std::filesystem::path root_;
  PairingResult pairing_;
  std::optional<StereoCalibration> calibration_;
  std::optional<ImuModel> imu_model_;
  std::vector<std::string> imu_warnings_;
  std::string imu_error_;
  std::vector<ImuSample> imu_;
  struct GroundTruth {
    std::vector<PoseStamped> camera;
    std::vector<BodyState> body;
  } groundtruth_;
  mutable std::mutex depth_mutex_;
  mutable int sequence_bit_depth_ = 0;  // set by the first pair loaded
};

// Iterates the selected pairs in order while a background thread loads the
// next `prefetch` pairs. An error while loading a pair is rethrown by next()
// when the consumer reaches that pair, so no error is lost or reordered.
class PrefetchingReader {
 public:
  PrefetchingReader(const AslDataset& dataset, std::vector<std::size_t> indices, std::size_t prefetch = 4);
  ~PrefetchingReader();
  PrefetchingReader(const PrefetchingReader&) = delete;
  PrefetchingReader& operator=(const PrefetchingReader&) = delete;

  std::size_t size() const { return indices_.size(); }
  // The next pair, or std::nullopt after the last one.
  std::optional<StereoFrame> next();

 private:
  void worker();
  struct Slot {
    std::optional<StereoFrame> frame;
    std::exception_ptr error;
  };
  const AslDataset& dataset_;
  std::vector<std::size_t> indices_;
  std::size_t prefetch_;
  std::size_t consumed_ = 0;
  std::deque<Slot> ready_;
  bool stop_ = false;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::thread thread_;
};

// Writes a sequence in the same layout (used by the simulator, converters and
// tests). Creates the folders; add images in time order per camera.
class AslWriter {
 public:
  explicit AslWriter(const std::filesystem::path& root);
  ~AslWriter();  // closes the CSV files
  AslWriter(const AslWriter&) = delete;
  AslWriter& operator=(const AslWriter&) = delete;

  // camera = 0 (left) or 1 (right); image CV_8UC1 or CV_16UC1.
  void add_image(int camera, TimestampNs t_ns, const cv::Mat& image);
  void add_imu(const ImuSample& sample);
  void write_calibration(const StereoCalibration& stereo);  // cam0/cam1 sensor.yaml
  void write_imu_model(const ImuModel& imu);                // imu0/sensor.yaml
  // Both ground-truth files with the same poses: only for sequences whose
  // body is the left camera (cam0 T_BS = identity).
  void write_groundtruth(const std::vector<PoseStamped>& poses);
  // groundtruth.tum: the left camera.
  void write_camera_groundtruth(const std::vector<PoseStamped>& poses);
  // state_groundtruth_estimate0/data.csv: EuRoC's 17 columns when every
  // state has velocity and bias, else the 8 pose columns.
  void write_body_groundtruth(const std::vector<BodyState>& states);
  void flush();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace firebot
