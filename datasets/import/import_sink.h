#pragma once
// Where every importer (ROS 1 bag, ROS 2 bag, image folders) sends what it
// decoded: images per camera, IMU samples, calibration. The sink pairs left
// and right images as they stream in (the dataset reader's tolerance), writes
// the pairs through AslWriter, checks sizes, bit depths and time order, and
// keeps a list of every problem. import.json next to the data says what was
// written and what was wrong; it is written with status "incomplete" when the
// first record arrives, so a run that dies half-way leaves a folder that
// says so (one refused before any record leaves no folder).
//
// Memory stays flat: at most `max_pending` images per camera wait for a
// partner; an image that waits longer is counted unpaired.
//
// This header is kept C++17-clean: the ROS 1 importer is compiled as C++17
// (the generated ROS 1 message headers do not compile as C++20).

#include <cstddef>
#include <cstdint>
#include <deque>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "core/calibration.h"
#include "core/frame.h"
#include "datasets/asl_dataset.h"

namespace firebot {

struct ImportOptions {
  std::filesystem::path out;                 // the ASL sequence folder to write
  TimestampNs pair_tolerance_ns = 5'000'000;  // as PairingOptions
  // Time window relative to the first stamp seen [s]; negative = unset.
  double start_s = 0.0;
  double duration_s = -1.0;
  std::size_t max_pending = 64;  // images per camera waiting for a partner
  // The command line or other description of the source, for import.json.
  std::string source;
};

// A count of one kind of problem with its first examples.
struct ImportProblem {
  std::string kind;
  std::size_t count = 0;
  std::vector<std::string> examples;  // the first few messages
};

struct ImportSummary {
  std::size_t images[2] = {0, 0};     // images received per camera (in the window)
  std::size_t pairs = 0;              // stereo pairs written
  std::size_t unpaired[2] = {0, 0};
  std::size_t dropped[2] = {0, 0};    // refused: out of order, other size/depth
  std::size_t imu_samples = 0;        // written
  double imu_rate_hz = 0.0;
  std::size_t imu_gaps = 0;
  int bit_depth = 0;                  // 8 or 16; 0 before the first pair
  cv::Size resolution;
  bool calibration_written = false;
  bool imu_calibration_written = false;
  std::vector<ImportProblem> problems;
  std::filesystem::path json_file;
};

class ImportSink {
 public:
  explicit ImportSink(ImportOptions options);
  ~ImportSink();
  ImportSink(const ImportSink&) = delete;
  ImportSink& operator=(const ImportSink&) = delete;

  // false once the stamp is past the time window: the importer may stop reading.
  bool before_window_end(TimestampNs t_ns) const;
  // camera 0 = left, 1 = right; image CV_8UC1 or CV_16UC1 (owned by the sink
  // from here); `where` names the message for problem reports.
  void add_image(int camera, TimestampNs t_ns, cv::Mat image, const std::string& where);
  void add_imu(const ImuSample& sample, const std::string& where);
  // Written at finish() when the image size matches, else listed as a problem.
  void set_calibration(const StereoCalibration& stereo, const std::string& source);
  void set_imu_calibration(const ImuModel& imu, const std::string& source);
  bool has_calibration() const { return calibration_.has_value(); }
  // Something wrong that the import survives (a problem of `kind`).
  void problem(const std::string& kind, const std::string& message);
  // Extra facts of the source for import.json (topics, encodings, ...).
  nlohmann::json& source_info() { return source_info_; }

  // Flushes the waiting images, writes the calibration and import.json with
  // status "ok" (or "failed" when no pair was written).
  ImportSummary finish();
  // import.json with status "failed" and the error; what was written stays.
  void fail(const std::string& error);

  const ImportSummary& summary() const { return summary_; }

 private:
  struct Pending {
    TimestampNs t_ns;
    cv::Mat image;
    std::string where;
  };
  void open_output();
  bool in_window(TimestampNs t_ns);
  void pair_waiting(bool flush);
  void write_pair(Pending& left, Pending& right);
  void write_json(const std::string& status, const std::string& error);
  nlohmann::json summary_json() const;

  ImportOptions options_;
  std::unique_ptr<AslWriter> writer_;
  std::deque<Pending> waiting_[2];
  std::optional<TimestampNs> first_stamp_;
  std::optional<TimestampNs> last_image_t_[2];
  std::optional<TimestampNs> last_imu_t_;
  TimestampNs first_imu_t_ = 0;
  std::vector<TimestampNs> first_imu_intervals_;  // the nominal period's estimate
  TimestampNs nominal_imu_period_ns_ = 0;
  std::optional<StereoCalibration> calibration_;
  std::string calibration_source_;
  std::optional<ImuModel> imu_calibration_;
  std::string imu_calibration_source_;
  std::map<std::string, ImportProblem> problems_;
  nlohmann::json source_info_ = nlohmann::json::object();
  ImportSummary summary_;
};

// One line per fact of the summary, for the terminal.
std::string format_import_summary(const ImportSummary& summary);

}  // namespace firebot
