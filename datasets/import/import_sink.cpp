#include "datasets/import/import_sink.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include "core/error.h"

namespace firebot {
namespace fs = std::filesystem;

namespace {

constexpr std::size_t kExamplesPerProblem = 5;
// An IMU interval longer than this many nominal periods is a gap.
constexpr double kImuGapPeriods = 5.0;
constexpr std::size_t kImuPeriodSamples = 200;  // intervals that set the nominal period

std::string size_text(const cv::Size& s) { return std::to_string(s.width) + "x" + std::to_string(s.height); }

int bit_depth_of(const cv::Mat& image) { return image.depth() == CV_16U ? 16 : 8; }

std::string seconds_text(TimestampNs t) {
  std::ostringstream out;
  out.precision(3);
  out << std::fixed << ns_to_seconds(t) << " s";
  return out.str();
}

}  // namespace

ImportSink::ImportSink(ImportOptions options) : options_(std::move(options)) {
  if (options_.out.empty()) throw ConfigError("import: --out is required");
  std::error_code ec;
  if (fs::exists(options_.out / "mav0", ec))
    throw DataError(options_.out, "already holds a sequence (mav0/); choose an empty folder");
  summary_.json_file = options_.out / "import.json";
}

// The folder is made when the first record arrives: an import refused
// before that (a missing topic, frame numbers for stamps) leaves nothing to
// clean up, and a retry can use the same --out.
void ImportSink::open_output() {
  if (writer_) return;
  std::error_code ec;
  fs::create_directories(options_.out, ec);
  if (ec) throw DataError(options_.out, "cannot create the output folder: " + ec.message());
  write_json("incomplete", "");
  writer_ = std::make_unique<AslWriter>(options_.out);
}

ImportSink::~ImportSink() = default;

bool ImportSink::before_window_end(TimestampNs t_ns) const {
  if (!first_stamp_ || options_.duration_s < 0) return true;
  const double rel_s = ns_to_seconds(t_ns - *first_stamp_);
  return rel_s <= options_.start_s + options_.duration_s;
}

bool ImportSink::in_window(TimestampNs t_ns) {
  if (!first_stamp_) first_stamp_ = t_ns;
  const double rel_s = ns_to_seconds(t_ns - *first_stamp_);
  // A stamp before the first one is not "before the window": it goes on to
  // the order check, which reports it.
  if (options_.start_s > 0 && rel_s < options_.start_s) return false;
  return options_.duration_s < 0 || rel_s <= options_.start_s + options_.duration_s;
}

void ImportSink::problem(const std::string& kind, const std::string& message) {
  ImportProblem& p = problems_[kind];
  p.kind = kind;
  ++p.count;
  if (p.examples.size() < kExamplesPerProblem) p.examples.push_back(message);
}

void ImportSink::add_image(int camera, TimestampNs t_ns, cv::Mat image, const std::string& where) {
  if (!in_window(t_ns)) return;
  ++summary_.images[camera];
  if (image.empty() || image.channels() != 1 || (image.depth() != CV_8U && image.depth() != CV_16U)) {
    ++summary_.dropped[camera];
    problem("not a thermal image", where + ": not a single-channel 8- or 16-bit image");
    return;
  }
  std::optional<TimestampNs>& last = last_image_t_[camera];
  if (last && t_ns <= *last) {
    ++summary_.dropped[camera];
    problem("stamps going backwards", where + ": stamp " + std::to_string(t_ns) + " is not after the previous " +
                                          std::to_string(*last) + " of this camera; image dropped");
    return;
  }
  last = t_ns;
  open_output();
  waiting_[camera].push_back({t_ns, std::move(image), where});
  pair_waiting(false);
}

// Both queues are in time order; the older of the two front images either
// finds its partner at the other front or never will.
void ImportSink::pair_waiting(bool flush) {
  auto& left = waiting_[0];
  auto& right = waiting_[1];
  while (!left.empty() && !right.empty()) {
    Pending& a = left.front();
    Pending& b = right.front();
    const TimestampNs dt = a.t_ns - b.t_ns;
    if (std::llabs(dt) <= options_.pair_tolerance_ns) {
      write_pair(a, b);
      left.pop_front();
      right.pop_front();
    } else if (dt < 0) {
      ++summary_.unpaired[0];
      left.pop_front();
    } else {
      ++summary_.unpaired[1];
      right.pop_front();
    }
  }
  for (int cam = 0; cam < 2; ++cam) {
    const std::size_t keep = flush ? 0 : options_.max_pending;
    while (waiting_[cam].size() > keep) {
      ++summary_.unpaired[cam];
      waiting_[cam].pop_front();
    }
  }
}

void ImportSink::write_pair(Pending& left, Pending& right) {
  const cv::Size size = left.image.size();
  const int depth = bit_depth_of(left.image);
  if (right.image.size() != size || bit_depth_of(right.image) != depth) {
    ++summary_.dropped[0];
    ++summary_.dropped[1];
    problem("left/right differ", left.where + " is " + size_text(size) + " " + std::to_string(depth) + "-bit, " +
                                     right.where + " is " + size_text(right.image.size()) + " " +
                                     std::to_string(bit_depth_of(right.image)) + "-bit; pair dropped");
    return;
  }
  if (summary_.bit_depth == 0) {
    summary_.bit_depth = depth;
    summary_.resolution = size;
  } else if (size != summary_.resolution || depth != summary_.bit_depth) {
    ++summary_.dropped[0];
    ++summary_.dropped[1];
    problem("size or depth changed", left.where + " is " + size_text(size) + " " + std::to_string(depth) +
                                         "-bit, the sequence " + size_text(summary_.resolution) + " " +
                                         std::to_string(summary_.bit_depth) + "-bit; pair dropped");
    return;
  }
  writer_->add_image(0, left.t_ns, left.image);
  writer_->add_image(1, right.t_ns, right.image);
  ++summary_.pairs;
}

void ImportSink::add_imu(const ImuSample& sample, const std::string& where) {
  if (!in_window(sample.t_ns)) return;
  bool finite = true;
  for (int k = 0; k < 3; ++k) finite = finite && std::isfinite(sample.gyro[k]) && std::isfinite(sample.accel[k]);
  if (!finite) {
    problem("IMU not finite", where + ": NaN or infinite value; sample dropped");
    return;
  }
  if (last_imu_t_ && sample.t_ns <= *last_imu_t_) {
    problem("IMU stamps going backwards", where + ": stamp " + std::to_string(sample.t_ns) +
                                               " is not after the previous " + std::to_string(*last_imu_t_) +
                                               "; sample dropped");
    return;
  }
  if (last_imu_t_) {
    const TimestampNs dt = sample.t_ns - *last_imu_t_;
    if (nominal_imu_period_ns_ == 0) {
      first_imu_intervals_.push_back(dt);
      if (first_imu_intervals_.size() == kImuPeriodSamples) {
        std::nth_element(first_imu_intervals_.begin(), first_imu_intervals_.begin() + kImuPeriodSamples / 2,
                         first_imu_intervals_.end());
        nominal_imu_period_ns_ = first_imu_intervals_[kImuPeriodSamples / 2];
        first_imu_intervals_.clear();
      }
    } else if (static_cast<double>(dt) > kImuGapPeriods * static_cast<double>(nominal_imu_period_ns_)) {
      ++summary_.imu_gaps;
      problem("IMU gap", where + ": " + seconds_text(dt) + " without samples after " +
                             std::to_string(*last_imu_t_));
    }
  } else {
    first_imu_t_ = sample.t_ns;
  }
  last_imu_t_ = sample.t_ns;
  open_output();
  writer_->add_imu(sample);
  ++summary_.imu_samples;
}

void ImportSink::set_calibration(const StereoCalibration& stereo, const std::string& source) {
  calibration_ = stereo;
  calibration_source_ = source;
}

void ImportSink::set_imu_calibration(const ImuModel& imu, const std::string& source) {
  imu_calibration_ = imu;
  imu_calibration_source_ = source;
}

ImportSummary ImportSink::finish() {
  open_output();
  pair_waiting(true);
  if (summary_.imu_samples > 1 && last_imu_t_ && *last_imu_t_ > first_imu_t_)
    summary_.imu_rate_hz = static_cast<double>(summary_.imu_samples - 1) / ns_to_seconds(*last_imu_t_ - first_imu_t_);
  if (calibration_) {
    const cv::Size& l = calibration_->left.resolution;
    if (summary_.pairs > 0 && (l != summary_.resolution || calibration_->right.resolution != summary_.resolution)) {
      problem("calibration does not fit", calibration_source_ + ": calibrated for " + size_text(l) + " / " +
                                              size_text(calibration_->right.resolution) + ", the images are " +
                                              size_text(summary_.resolution) + "; no sensor.yaml written");
    } else {
      try {
        validate(*calibration_, calibration_source_);
        writer_->write_calibration(*calibration_);
        summary_.calibration_written = true;
      } catch (const Error& e) {
        problem("calibration invalid", std::string(e.what()) + "; no sensor.yaml written");
      }
    }
  } else {
    problem("no calibration", "no stereo calibration in the source and none given (--calib): cam0/cam1 sensor.yaml "
                              "not written; `firebot bench` without ground truth and `firebot slam` need them");
  }
  if (imu_calibration_ && summary_.imu_samples > 0) {
    try {
      ImuModel imu = *imu_calibration_;
      if (imu.rate_hz <= 0) imu.rate_hz = summary_.imu_rate_hz;
      validate(imu, imu_calibration_source_);
      writer_->write_imu_model(imu);
      summary_.imu_calibration_written = true;
    } catch (const Error& e) {
      problem("IMU calibration invalid", std::string(e.what()) + "; no imu0/sensor.yaml written");
    }
  } else if (summary_.imu_samples > 0) {
    problem("no IMU calibration", "imu0/data.csv written without imu0/sensor.yaml (noise densities, T_BS): pass "
                                  "--imu-calib FILE for `firebot slam --imu`");
  }
  writer_->flush();
  for (auto& [kind, p] : problems_) summary_.problems.push_back(p);
  if (summary_.pairs == 0) {
    write_json("failed", "no stereo pair written");
    throw DataError(options_.out, "no stereo pair written (" + std::to_string(summary_.images[0]) + " left, " +
                                      std::to_string(summary_.images[1]) +
                                      " right images received); see import.json for the problems");
  }
  write_json("ok", "");
  return summary_;
}

void ImportSink::fail(const std::string& error) {
  if (!writer_) return;  // nothing written: the error alone says it
  try {
    writer_->flush();
  } catch (const Error&) {
    // The error being reported matters more than a second one from flushing.
  }
  summary_.problems.clear();
  for (auto& [kind, p] : problems_) summary_.problems.push_back(p);
  write_json("failed", error);
}

nlohmann::json ImportSink::summary_json() const {
  nlohmann::json j;
  j["pairs"] = summary_.pairs;
  j["images"] = {{"left", summary_.images[0]}, {"right", summary_.images[1]}};
  j["unpaired"] = {{"left", summary_.unpaired[0]}, {"right", summary_.unpaired[1]}};
  j["dropped"] = {{"left", summary_.dropped[0]}, {"right", summary_.dropped[1]}};
  j["bit_depth"] = summary_.bit_depth;
  j["resolution"] = {summary_.resolution.width, summary_.resolution.height};
  j["pair_tolerance_ms"] = static_cast<double>(options_.pair_tolerance_ns) * 1e-6;
  j["imu"] = {{"samples", summary_.imu_samples}, {"rate_hz", summary_.imu_rate_hz}, {"gaps", summary_.imu_gaps}};
  j["calibration"] = {{"written", summary_.calibration_written}, {"source", calibration_source_},
                      {"imu_written", summary_.imu_calibration_written}, {"imu_source", imu_calibration_source_}};
  nlohmann::json problems = nlohmann::json::array();
  for (const auto& [kind, p] : problems_)
    problems.push_back({{"kind", p.kind}, {"count", p.count}, {"examples", p.examples}});
  j["problems"] = problems;
  return j;
}

void ImportSink::write_json(const std::string& status, const std::string& error) {
  nlohmann::json j;
  j["status"] = status;
  if (!error.empty()) j["error"] = error;
  j["source"] = options_.source;
  j["source_info"] = source_info_;
  j["summary"] = summary_json();
  // Written beside and renamed over, so a reader never sees half a file.
  const fs::path tmp = summary_.json_file.string() + ".tmp";
  {
    std::ofstream out(tmp);
    out << j.dump(2) << '\n';
    if (!out) throw DataError(tmp, "cannot write");
  }
  std::error_code ec;
  fs::rename(tmp, summary_.json_file, ec);
  if (ec) throw DataError(summary_.json_file, "cannot write: " + ec.message());
}

std::string format_import_summary(const ImportSummary& s) {
  std::ostringstream out;
  out << "import: " << s.pairs << " stereo pairs (" << s.resolution.width << "x" << s.resolution.height << ", "
      << s.bit_depth << "-bit) from " << s.images[0] << " left and " << s.images[1] << " right images\n";
  if (s.unpaired[0] + s.unpaired[1] > 0)
    out << "  unpaired: " << s.unpaired[0] << " left, " << s.unpaired[1] << " right\n";
  if (s.dropped[0] + s.dropped[1] > 0) out << "  dropped: " << s.dropped[0] << " left, " << s.dropped[1] << " right\n";
  if (s.imu_samples > 0) {
    out.precision(1);
    out << std::fixed << "  IMU: " << s.imu_samples << " samples at " << s.imu_rate_hz << " Hz, " << s.imu_gaps
        << " gaps\n";
  }
  out << "  calibration: " << (s.calibration_written ? "written" : "not written")
      << (s.imu_samples > 0 ? std::string(", IMU calibration: ") + (s.imu_calibration_written ? "written" : "not written")
                            : std::string())
      << '\n';
  for (const ImportProblem& p : s.problems)
    out << "  problem: " << p.kind << " (" << p.count << "x), e.g. " << p.examples.front() << '\n';
  out << "  wrote " << s.json_file.string() << '\n';
  return out.str();
}

}  // namespace firebot
