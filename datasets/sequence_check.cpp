#include "datasets/sequence_check.h"

#include <cmath>
#include <optional>
#include <system_error>

#include "core/calibration.h"
#include "core/error.h"
#include "datasets/asl_dataset.h"

namespace firebot {
namespace fs = std::filesystem;
namespace {

// An IMU gap this long is a dropped stretch of the recording, not jitter
// (the simulator and the Boson logs run at 100-200 Hz).
constexpr TimestampNs kImuGapNs = 100'000'000;

bool present(const fs::path& path) {
  std::error_code ec;
  return fs::exists(path, ec);
}

std::optional<std::vector<ImageEntry>> camera_list(const fs::path& mav0, const char* camera, SequenceCheck& check) {
  const fs::path csv = mav0 / camera / "data.csv";
  if (!present(csv)) {
    check.problems.push_back(csv.string() + ": file not found (every sequence needs cam0 and cam1)");
    return std::nullopt;
  }
  try {
    return read_camera_csv(csv);
  } catch (const Error& e) {
    check.problems.push_back(e.what());
    return std::nullopt;
  }
}

void check_pairing(const PairingResult& pairing, SequenceCheck& check) {
  check.pairs = pairing.pairs.size();
  if (pairing.pairs.empty()) check.problems.push_back("no stereo pairs: no left and right images within 5 ms");
  for (const auto& image : pairing.unpaired_left)
    check.problems.push_back(image.file.string() + ": left image without a right image within 5 ms");
  for (const auto& image : pairing.unpaired_right)
    check.problems.push_back(image.file.string() + ": right image without a left image within 5 ms");
}

std::optional<StereoCalibration> check_calibration(const fs::path& mav0, SequenceCheck& check) {
  const fs::path left = mav0 / "cam0" / "sensor.yaml";
  const fs::path right = mav0 / "cam1" / "sensor.yaml";
  std::optional<CameraModel> cameras[2];
  for (int i = 0; i < 2; ++i) {
    const fs::path& file = i == 0 ? left : right;
    if (!present(file)) {
      check.problems.push_back(file.string() + ": calibration not found (rectification, bench and slam need it)");
      continue;
    }
    try {
      cameras[i] = read_euroc_camera(file);
    } catch (const Error& e) {
      check.problems.push_back(e.what());
    }
  }
  if (!cameras[0] || !cameras[1]) return std::nullopt;
  try {
    StereoCalibration stereo = stereo_from_euroc(*cameras[0], *cameras[1]);
    validate(stereo, left.string() + " + " + right.string());
    return stereo;
  } catch (const Error& e) {
    check.problems.push_back(e.what());
    return std::nullopt;
  }
}

// Loads every image as a run would: readable, 8 or 16 bits, one depth for
// the whole sequence, left and right of one size, the calibrated size.
void check_images(const PairingResult& pairing, const std::optional<StereoCalibration>& calibration,
                  SequenceCheck& check) {
  for (const auto& pair : pairing.pairs) {
    std::optional<Frame> frames[2];
    for (int i = 0; i < 2; ++i) {
      const ImageEntry& image = i == 0 ? pair.left : pair.right;
      try {
        frames[i] = load_thermal_png(image.file, image.t_ns);
      } catch (const Error& e) {
        check.problems.push_back(e.what());
        continue;
      }
      const int depth = frames[i]->source_bit_depth;
      if (check.bit_depth == 0) check.bit_depth = depth;
      if (depth != check.bit_depth)
        check.problems.push_back(image.file.string() + ": " + std::to_string(depth) + "-bit image in a " +
                                 std::to_string(check.bit_depth) + "-bit sequence");
      if (calibration) {
        const cv::Size expected = i == 0 ? calibration->left.resolution : calibration->right.resolution;
        const cv::Size size = frames[i]->raw16.size();
        if (size != expected)
          check.problems.push_back(image.file.string() + ": " + std::to_string(size.width) + "x" +
                                   std::to_string(size.height) + " image, the calibration says " +
                                   std::to_string(expected.width) + "x" + std::to_string(expected.height));
      }
    }
    if (frames[0] && frames[1] && frames[0]->raw16.size() != frames[1]->raw16.size())
      check.problems.push_back(pair.right.file.string() + ": not the size of its left image " +
                               pair.left.file.string());
  }
}

// The tolerant reader skips malformed lines with a warning; the rest (order,
// duplicates, NaN, gaps) is what the strict reader and the SLAM's IMU stream
// would refuse or drop, listed sample by sample here.
void check_imu(const fs::path& mav0, SequenceCheck& check) {
  const fs::path csv = mav0 / "imu0" / "data.csv";
  const fs::path yaml = mav0 / "imu0" / "sensor.yaml";
  if (!present(csv) && !present(yaml)) {
    check.notes.push_back("no IMU (mav0/imu0): only `firebot slam --imu` needs one");
    return;
  }
  if (!present(yaml)) check.problems.push_back(yaml.string() + ": IMU noise model not found (slam --imu needs it)");
  else {
    try {
      validate(read_euroc_imu(yaml), yaml.string());
    } catch (const Error& e) {
      check.problems.push_back(e.what());
    }
  }
  if (!present(csv)) {
    check.problems.push_back(csv.string() + ": file not found (mav0/imu0 has a sensor.yaml)");
    return;
  }
  std::vector<ImuSample> samples;
  try {
    std::vector<std::string> warnings;
    samples = read_imu_csv_tolerant(csv, warnings);
    check.problems.insert(check.problems.end(), warnings.begin(), warnings.end());
  } catch (const Error& e) {
    check.problems.push_back(e.what());
    return;
  }
  check.imu_samples = samples.size();
  const auto at = [&](std::size_t i) { return csv.string() + ": sample " + std::to_string(i + 1) + " (t " +
                                               std::to_string(samples[i].t_ns) + " ns): "; };
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const ImuSample& s = samples[i];
    bool finite = true;
    for (int k = 0; k < 3; ++k) finite = finite && std::isfinite(s.gyro[k]) && std::isfinite(s.accel[k]);
    if (!finite) check.problems.push_back(at(i) + "NaN or infinite value");
    if (i == 0) continue;
    const TimestampNs previous = samples[i - 1].t_ns;
    if (s.t_ns < previous) check.problems.push_back(at(i) + "earlier than the sample before");
    else if (s.t_ns == previous) check.problems.push_back(at(i) + "the stamp of the sample before (duplicate)");
    else if (s.t_ns - previous > kImuGapNs)
      check.problems.push_back(at(i) + "no IMU sample for " + std::to_string(ns_to_seconds(s.t_ns - previous)) + " s");
  }
}

void check_groundtruth(const fs::path& root, const std::optional<StereoCalibration>& calibration,
                       SequenceCheck& check) {
  try {
    const auto truth = read_sequence_groundtruth(root, calibration ? calibration->left.T_BS : cv::Matx44d::eye());
    if (truth.camera.empty() && truth.body.empty())
      check.notes.push_back("no ground truth: `firebot eval` and the bench's true precision need one");
  } catch (const Error& e) {
    check.problems.push_back(e.what());
  }
}

}  // namespace

SequenceCheck check_sequence(const fs::path& root) {
  SequenceCheck check;
  std::error_code ec;
  if (!fs::is_directory(root, ec)) {
    check.problems.push_back(root.string() + ": sequence folder not found");
    return check;
  }
  const fs::path mav0 = root / "mav0";
  const auto left = camera_list(mav0, "cam0", check);
  const auto right = camera_list(mav0, "cam1", check);
  const auto calibration = check_calibration(mav0, check);
  if (left && right) {
    const PairingResult pairing = pair_by_timestamp(*left, *right);
    check_pairing(pairing, check);
    check_images(pairing, calibration, check);
  }
  check_imu(mav0, check);
  check_groundtruth(root, calibration, check);
  return check;
}

}  // namespace firebot
