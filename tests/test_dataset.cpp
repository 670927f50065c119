// Tests of the ASL/EuRoC dataset reader and writer: round trips through
// AslWriter -> AslDataset, pairing, frame selection, prefetching and every
// error a user can run into with a broken sequence.

#include <catch2/catch.hpp>

#include <cmath>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <random>

#include "core/error.h"
#include "datasets/asl_dataset.h"
#include "tests/tests_support.h"

namespace fs = std::filesystem;
using namespace firebot;
using firebot::testing::TempDir;
using firebot::testing::write_text;

namespace {

constexpr TimestampNs kStart = 1'403'636'579'763'555'584;  // EuRoC-like: needs all 64 bits
constexpr TimestampNs kFramePeriod = 50'000'000;              // 20 fps
constexpr TimestampNs kRightOffset = 2'000;                   // right camera 2 us later
constexpr TimestampNs kImuPeriod = 10'000'000;                // 100 Hz
constexpr int kWidth = 64;
constexpr int kHeight = 48;

// A deterministic 16-bit thermal-looking image with values in 20000..33000.
cv::Mat image16(int seed, cv::Size size = {kWidth, kHeight}) {
  cv::Mat m(size, CV_16UC1);
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x)
      m.at<std::uint16_t>(y, x) = static_cast<std::uint16_t>(20000 + (x * 37 + y * 101 + seed * 977) % 13001);
  return m;
}

cv::Mat image8(int seed, cv::Size size = {kWidth, kHeight}) {
  cv::Mat m(size, CV_8UC1);
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x)
      m.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>((x * 7 + y * 3 + seed * 11) % 256);
  return m;
}

cv::Mat image_of_depth(int depth, int seed, cv::Size size = {kWidth, kHeight}) {
  return depth == 16 ? image16(seed, size) : image8(seed, size);
}

bool same_pixels(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::countNonZero(a != b) == 0;
}

CameraModel pinhole(cv::Size size) {
  CameraModel cam;
  cam.resolution = size;
  cam.K = cv::Matx33d(50, 0, size.width / 2.0, 0, 50, size.height / 2.0, 0, 0, 1);
  cam.distortion = {0, 0, 0, 0};
  cam.rate_hz = 20;
  return cam;
}

StereoCalibration stereo_calibration(cv::Size size = {kWidth, kHeight}) {
  StereoCalibration stereo;
  stereo.left = pinhole(size);
  stereo.right = pinhole(size);
  stereo.T = cv::Vec3d(-0.1, 0, 0);  // 10 cm baseline, right camera to the right
  return stereo;
}

TimestampNs left_t(int i) { return kStart + i * kFramePeriod; }
TimestampNs right_t(int i) { return left_t(i) + kRightOffset; }

ImuSample imu_sample(int k) {
  ImuSample s;
  s.t_ns = kStart + k * kImuPeriod;
  s.gyro = {0.01 * k, -0.1 / 3.0, std::sqrt(2.0) * 1e-3};
  s.accel = {0.2 + 1e-9 * k, 9.80665, -1.0 / 7.0};
  return s;
}

std::vector<PoseStamped> groundtruth_poses() {
  std::vector<PoseStamped> poses;
  for (int k = 0; k < 12; ++k) {
    PoseStamped p;
    p.t_ns = kStart + k * 5'000'000 + 123;  // 200 Hz, not on round seconds
    p.position = {0.1 * k, -2.0 / 3.0, 1e-7 * k};
    // A quaternion whose components all differ, so a w/x swap cannot pass.
    const cv::Vec4d q(0.9, 0.1 * (k + 1), -0.2, 0.05);
    p.quaternion_wxyz = q / cv::norm(q);
    poses.push_back(p);
  }
  return poses;
}

struct SequenceOptions {
  int pairs = 6;
  int depth = 16;
  bool calibration = true;
  bool imu = true;
  bool groundtruth = true;
};

// Writes a small sequence; returns the images written per pair (left, right).
std::vector<std::pair<cv::Mat, cv::Mat>> write_sequence(const fs::path& root, const SequenceOptions& options = {}) {
  AslWriter writer(root);
  std::vector<std::pair<cv::Mat, cv::Mat>> images;
  for (int i = 0; i < options.pairs; ++i) {
    images.emplace_back(image_of_depth(options.depth, 2 * i), image_of_depth(options.depth, 2 * i + 1));
    writer.add_image(0, left_t(i), images.back().first);
    writer.add_image(1, right_t(i), images.back().second);
  }
  if (options.imu) {
    for (int k = 0; k <= (options.pairs - 1) * 5; ++k) writer.add_imu(imu_sample(k));
    ImuModel imu;
    imu.gyroscope_noise_density = 1.7e-4;
    imu.gyroscope_random_walk = 1.9e-5;
    imu.accelerometer_noise_density = 2.0e-3;
    imu.accelerometer_random_walk = 3.0e-3;
    imu.rate_hz = 100;
    writer.write_imu_model(imu);
  }
  if (options.calibration) writer.write_calibration(stereo_calibration());
  if (options.groundtruth) writer.write_groundtruth(groundtruth_poses());
  writer.flush();
  return images;
}

fs::path left_png(const fs::path& root, int i) {
  return root / "mav0" / "cam0" / "data" / (std::to_string(left_t(i)) + ".png");
}
fs::path right_png(const fs::path& root, int i) {
  return root / "mav0" / "cam1" / "data" / (std::to_string(right_t(i)) + ".png");
}

void check_pose_equal(const PoseStamped& got, const PoseStamped& expected) {
  CHECK(got.t_ns == expected.t_ns);
  for (int k = 0; k < 3; ++k) CHECK(got.position[k] == expected.position[k]);
  // Normalising a unit quaternion again can move the last bit.
  for (int k = 0; k < 4; ++k) CHECK(got.quaternion_wxyz[k] == Approx(expected.quaternion_wxyz[k]).margin(1e-15));
}

}  // namespace

// ---- round trips --------------------------------------------------------------

TEST_CASE("a 16-bit sequence round-trips through AslWriter and AslDataset", "[dataset]") {
  TempDir dir("firebot-dataset");
  const auto images = write_sequence(dir.path());
  const AslDataset dataset(dir.path());

  REQUIRE(dataset.pairs().size() == 6);
  CHECK(dataset.pairing().unpaired_left.empty());
  CHECK(dataset.pairing().unpaired_right.empty());
  for (std::size_t i = 0; i < 6; ++i) {
    const int n = static_cast<int>(i);
    CHECK(dataset.pairs()[i].t_ns == left_t(n));
    CHECK(dataset.pairs()[i].left.t_ns == left_t(n));
    CHECK(dataset.pairs()[i].right.t_ns == right_t(n));
    CHECK(dataset.pairs()[i].left.file.is_absolute());

    const StereoFrame frame = dataset.load_pair(i);
    CHECK(frame.index == i);
    CHECK(frame.t_ns == left_t(n));
    CHECK(frame.left.t_ns == left_t(n));
    CHECK(frame.right.t_ns == right_t(n));
    CHECK(frame.left.source_bit_depth == 16);
    CHECK(frame.right.source_bit_depth == 16);
    CHECK(frame.left.img8.empty());
    CHECK(same_pixels(frame.left.raw16, images[i].first));
    CHECK(same_pixels(frame.right.raw16, images[i].second));
  }
}

TEST_CASE("IMU samples, IMU model and calibration round-trip", "[dataset]") {
  TempDir dir("firebot-dataset");
  write_sequence(dir.path());
  const AslDataset dataset(dir.path());

  REQUIRE(dataset.imu().size() == 26);
  for (std::size_t k = 0; k < dataset.imu().size(); ++k) {
    const ImuSample expected = imu_sample(static_cast<int>(k));
    const ImuSample& got = dataset.imu()[k];
    CHECK(got.t_ns == expected.t_ns);
    for (int c = 0; c < 3; ++c) {
      CHECK(got.gyro[c] == expected.gyro[c]);  // %.17g is exact
      CHECK(got.accel[c] == expected.accel[c]);
    }
  }
  REQUIRE(dataset.imu_model().has_value());
  CHECK(dataset.imu_model()->gyroscope_noise_density == Approx(1.7e-4));
  CHECK(dataset.imu_model()->rate_hz == Approx(100));

  REQUIRE(dataset.calibration().has_value());
  const StereoCalibration cal = *dataset.calibration();
  CHECK(cal.left.resolution == cv::Size(kWidth, kHeight));
  CHECK(cal.right.resolution == cv::Size(kWidth, kHeight));
  CHECK(cal.left.K(0, 0) == Approx(50));
  CHECK(cal.left.K(0, 2) == Approx(32));
  CHECK(cal.left.K(1, 2) == Approx(24));
  // The baseline survives although EuRoC stores only each camera's T_BS.
  CHECK(cal.T[0] == Approx(-0.1).margin(1e-9));
  CHECK(cal.T[1] == Approx(0).margin(1e-9));
  CHECK(cal.T[2] == Approx(0).margin(1e-9));
  CHECK(cv::norm(cal.R - cv::Matx33d::eye()) < 1e-9);
}

TEST_CASE("ground truth round-trips in ASL and TUM form with their quaternion orders", "[dataset]") {
  TempDir dir("firebot-dataset");
  write_sequence(dir.path());
  const auto expected = groundtruth_poses();
  const fs::path asl = dir.path() / "mav0" / "state_groundtruth_estimate0" / "data.csv";
  const fs::path tum = dir.path() / "groundtruth.tum";
  REQUIRE(fs::exists(asl));
  REQUIRE(fs::exists(tum));

  SECTION("ASL file read directly, the dataset's body ground truth") {
    const auto poses = read_groundtruth_asl(asl);
    REQUIRE(poses.size() == expected.size());
    for (std::size_t k = 0; k < poses.size(); ++k) check_pose_equal(poses[k], expected[k]);
    const AslDataset dataset(dir.path());
    REQUIRE(dataset.body_groundtruth().size() == expected.size());
    check_pose_equal(dataset.body_groundtruth()[3].pose(), expected[3]);
    CHECK_FALSE(dataset.body_groundtruth()[3].has_velocity);  // 8 columns
  }
  SECTION("TUM file read directly, timestamps exact to the nanosecond, the dataset's camera ground truth") {
    const auto poses = read_groundtruth_tum(tum);
    REQUIRE(poses.size() == expected.size());
    for (std::size_t k = 0; k < poses.size(); ++k) check_pose_equal(poses[k], expected[k]);
    const AslDataset dataset(dir.path());
    REQUIRE(dataset.camera_groundtruth().size() == expected.size());
    check_pose_equal(dataset.camera_groundtruth()[3], expected[3]);
  }
  SECTION("either file alone gives both (cam0 T_BS = identity here)") {
    fs::remove(GENERATE(true, false) ? asl : tum);
    const AslDataset dataset(dir.path());
    REQUIRE(dataset.camera_groundtruth().size() == expected.size());
    REQUIRE(dataset.body_groundtruth().size() == expected.size());
    for (std::size_t k = 0; k < expected.size(); ++k) {
      check_pose_equal(dataset.camera_groundtruth()[k], expected[k]);
      check_pose_equal(dataset.body_groundtruth()[k].pose(), expected[k]);
    }
  }
  SECTION("no ground truth at all is fine") {
    fs::remove(asl);
    fs::remove(tum);
    CHECK(AslDataset(dir.path()).camera_groundtruth().empty());
    CHECK(AslDataset(dir.path()).body_groundtruth().empty());
  }
}

TEST_CASE("hand-written TUM and ASL ground truth use their own quaternion orders", "[dataset]") {
  TempDir dir("firebot-dataset");
  const fs::path tum = dir.path() / "gt.tum";
  write_text(tum, "# timestamp tx ty tz qx qy qz qw\n1.5 1 2 3 0 0 0 2\n\n1.75\t4 5 6  0 1 0 0\r\n2e0 0 0 0 0 0 1 0\n");
  const auto poses = read_groundtruth_tum(tum);
  REQUIRE(poses.size() == 3);
  CHECK(poses[0].t_ns == 1'500'000'000);
  CHECK(poses[0].position == cv::Vec3d(1, 2, 3));
  CHECK(poses[0].quaternion_wxyz == cv::Vec4d(1, 0, 0, 0));  // normalised, w last in TUM
  CHECK(poses[1].t_ns == 1'750'000'000);
  CHECK(poses[1].quaternion_wxyz == cv::Vec4d(0, 0, 1, 0));  // qy = 1
  CHECK(poses[2].t_ns == 2'000'000'000);
  CHECK(poses[2].quaternion_wxyz == cv::Vec4d(0, 0, 0, 1));

  const fs::path asl = dir.path() / "gt.csv";
  // EuRoC's 17 columns: position, quaternion w x y z, velocity, biases.
  write_text(asl,
             "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], q_RS_z [], "
             "v_x, v_y, v_z, bw_x, bw_y, bw_z, ba_x, ba_y, ba_z\n"
             "100, 1, 2, 3, 0, 0, 3, 0, 0.1, 0.2, 0.3, 0, 0, 0, 0, 0, 0\n");
  const auto asl_poses = read_groundtruth_asl(asl);
  REQUIRE(asl_poses.size() == 1);
  CHECK(asl_poses[0].t_ns == 100);
  CHECK(asl_poses[0].quaternion_wxyz == cv::Vec4d(0, 0, 1, 0));  // w first in ASL
}

TEST_CASE("an 8-bit sequence loads with img8 and widened raw16", "[dataset]") {
  TempDir dir("firebot-dataset");
  SequenceOptions options;
  options.depth = 8;
  const auto images = write_sequence(dir.path(), options);
  const AslDataset dataset(dir.path());
  REQUIRE(dataset.pairs().size() == 6);
  for (std::size_t i = 0; i < 6; ++i) {
    const StereoFrame frame = dataset.load_pair(i);
    CHECK(frame.left.source_bit_depth == 8);
    CHECK(same_pixels(frame.left.img8, images[i].first));
    CHECK(same_pixels(frame.right.img8, images[i].second));
    cv::Mat widened;
    images[i].first.convertTo(widened, CV_16U);
    CHECK(same_pixels(frame.left.raw16, widened));
  }
}

TEST_CASE("CSV readers skip comments and blank lines and tolerate spaces and CR", "[dataset]") {
  TempDir dir("firebot-dataset");
  const fs::path cam = dir.path() / "cam0" / "data.csv";
  write_text(cam, "#timestamp [ns],filename\r\n\r\n  100 , 100.png\r\n# a comment\n200,200.png");
  const auto entries = read_camera_csv(cam);
  REQUIRE(entries.size() == 2);
  CHECK(entries[0].t_ns == 100);
  CHECK(entries[0].file == fs::absolute(dir.path() / "cam0" / "data" / "100.png"));
  CHECK(entries[1].t_ns == 200);

  const fs::path imu = dir.path() / "imu.csv";
  write_text(imu, "#t,wx,wy,wz,ax,ay,az\n1, 0.5, -1e-3, 2, 3, 4, +5\r\n");
  const auto samples = read_imu_csv(imu);
  REQUIRE(samples.size() == 1);
  CHECK(samples[0].gyro == cv::Vec3d(0.5, -1e-3, 2));
  CHECK(samples[0].accel == cv::Vec3d(3, 4, 5));
}

// ---- pairing and selection ------------------------------------------------------

TEST_CASE("pairing matches the nearest frames within the tolerance and reports the rest", "[dataset]") {
  const auto entries = [](std::vector<TimestampNs> ts, const char* cam) {
    std::vector<ImageEntry> v;
    for (TimestampNs t : ts) v.push_back({t, fs::path(cam) / (std::to_string(t) + ".png")});
    return v;
  };
  constexpr TimestampNs ms = 1'000'000;
  const auto left = entries({0, 50 * ms, 100 * ms, 150 * ms, 200 * ms}, "l");
  const auto right = entries({1 * ms, 52 * ms, 75 * ms, 149 * ms, 197 * ms, 199 * ms, 300 * ms}, "r");
  const PairingResult result = pair_by_timestamp(left, right);  // 5 ms tolerance

  REQUIRE(result.pairs.size() == 4);
  CHECK(result.pairs[0].left.t_ns == 0);
  CHECK(result.pairs[0].right.t_ns == 1 * ms);
  CHECK(result.pairs[0].t_ns == 0);
  CHECK(result.pairs[1].right.t_ns == 52 * ms);
  CHECK(result.pairs[2].left.t_ns == 150 * ms);
  CHECK(result.pairs[2].right.t_ns == 149 * ms);
  CHECK(result.pairs[2].t_ns == 150 * ms);  // the left timestamp
  CHECK(result.pairs[3].left.t_ns == 200 * ms);
  CHECK(result.pairs[3].right.t_ns == 199 * ms);  // the nearer of 197 and 199
  REQUIRE(result.unpaired_left.size() == 1);
  CHECK(result.unpaired_left[0].t_ns == 100 * ms);
  REQUIRE(result.unpaired_right.size() == 3);
  CHECK(result.unpaired_right[0].t_ns == 75 * ms);
  CHECK(result.unpaired_right[1].t_ns == 197 * ms);
  CHECK(result.unpaired_right[2].t_ns == 300 * ms);

  SECTION("a tighter tolerance pairs fewer") {
    const PairingResult tight = pair_by_timestamp(left, right, PairingOptions{500'000});
    CHECK(tight.pairs.empty());
    CHECK(tight.unpaired_left.size() == 5);
    CHECK(tight.unpaired_right.size() == 7);
  }
  SECTION("the nearest left frame wins too") {
    const auto l2 = entries({10 * ms, 12 * ms}, "l");
    const auto r2 = entries({13 * ms}, "r");
    const PairingResult r = pair_by_timestamp(l2, r2);
    REQUIRE(r.pairs.size() == 1);
    CHECK(r.pairs[0].left.t_ns == 12 * ms);
    REQUIRE(r.unpaired_left.size() == 1);
    CHECK(r.unpaired_left[0].t_ns == 10 * ms);
  }
  SECTION("empty inputs") {
    CHECK(pair_by_timestamp({}, right).unpaired_right.size() == 7);
    CHECK(pair_by_timestamp(left, {}).unpaired_left.size() == 5);
  }
}

TEST_CASE("a dataset reports an extra left and an extra right frame as unpaired", "[dataset]") {
  TempDir dir("firebot-dataset");
  {
    AslWriter writer(dir.path());
    for (int i = 0; i < 4; ++i) {
      writer.add_image(0, left_t(i), image16(i));
      writer.add_image(1, right_t(i), image16(i + 10));
      if (i == 2) writer.add_image(1, left_t(i) + kFramePeriod / 2, image16(100));  // extra right
    }
    writer.add_image(0, left_t(4), image16(4));  // extra left, no partner
  }
  const AslDataset dataset(dir.path());
  CHECK(dataset.pairs().size() == 4);
  REQUIRE(dataset.pairing().unpaired_left.size() == 1);
  CHECK(dataset.pairing().unpaired_left[0].t_ns == left_t(4));
  REQUIRE(dataset.pairing().unpaired_right.size() == 1);
  CHECK(dataset.pairing().unpaired_right[0].t_ns == left_t(2) + kFramePeriod / 2);
  CHECK_FALSE(dataset.calibration().has_value());
  CHECK(dataset.imu().empty());
  CHECK_FALSE(dataset.imu_model().has_value());
}

TEST_CASE("select() picks a range with a stride", "[dataset]") {
  TempDir dir("firebot-dataset");
  SequenceOptions options;
  options.imu = options.groundtruth = options.calibration = false;
  write_sequence(dir.path(), options);
  const AslDataset dataset(dir.path());
  using V = std::vector<std::size_t>;

  CHECK(dataset.select({}) == V{0, 1, 2, 3, 4, 5});
  CHECK(dataset.select({1, std::nullopt, 2}) == V{1, 3, 5});
  CHECK(dataset.select({1, 2, 2}) == V{1, 3});
  CHECK(dataset.select({2, 100, 1}) == V{2, 3, 4, 5});
  CHECK(dataset.select({5, std::nullopt, 3}) == V{5});
  CHECK(dataset.select({0, 0, 1}).empty());
  CHECK(dataset.select({0, std::nullopt, 1000}) == V{0});
  const FrameSelection zero_stride{0, std::nullopt, 0};
  const FrameSelection past_end{6, std::nullopt, 1};
  CHECK_THROWS_AS(dataset.select(zero_stride), ConfigError);
  CHECK_THROWS_AS(dataset.select(past_end), ConfigError);
  CHECK_THROWS_WITH(dataset.select(past_end), Catch::Contains("6 pairs available"));
  CHECK_THROWS_AS(dataset.load_pair(6), ConfigError);
}

// ---- prefetching ----------------------------------------------------------------

TEST_CASE("PrefetchingReader yields the same frames in order as load_pair", "[dataset]") {
  TempDir dir("firebot-dataset");
  write_sequence(dir.path());
  const AslDataset dataset(dir.path());
  const auto prefetch = GENERATE(as<std::size_t>{}, 0, 1, 2, 4, 16);
  const auto indices = dataset.select({1, std::nullopt, 1});

  PrefetchingReader reader(dataset, indices, prefetch);
  CHECK(reader.size() == 5);
  for (std::size_t expected_index : indices) {
    const auto frame = reader.next();
    REQUIRE(frame.has_value());
    const StereoFrame direct = dataset.load_pair(expected_index);
    CHECK(frame->index == expected_index);
    CHECK(frame->t_ns == direct.t_ns);
    CHECK(same_pixels(frame->left.raw16, direct.left.raw16));
    CHECK(same_pixels(frame->right.raw16, direct.right.raw16));
  }
  CHECK_FALSE(reader.next().has_value());
  CHECK_FALSE(reader.next().has_value());
}

TEST_CASE("a PrefetchingReader destroyed early stops its worker cleanly", "[dataset]") {
  TempDir dir("firebot-dataset");
  write_sequence(dir.path());
  const AslDataset dataset(dir.path());
  const auto all = dataset.select({});
  { PrefetchingReader never_read(dataset, all, 2); }
  {
    PrefetchingReader one_read(dataset, all, 1);
    REQUIRE(one_read.next().has_value());
  }
  { PrefetchingReader empty(dataset, {}, 4); CHECK_FALSE(empty.next().has_value()); }
  for (int round = 0; round < 20; ++round) {  // races between stop and a load in flight
    PrefetchingReader reader(dataset, all, 3);
    if (round % 2 == 0) REQUIRE(reader.next().has_value());
  }
  SUCCEED("no hang, no crash");
}

TEST_CASE("an error in the prefetch worker surfaces from next() at its position", "[dataset]") {
  TempDir dir("firebot-dataset");
  write_sequence(dir.path());
  write_text(left_png(dir.path(), 3), "this is not a PNG at all");
  const AslDataset dataset(dir.path());  // opening stays cheap: images are not read
  PrefetchingReader reader(dataset, dataset.select({}), 4);
  for (std::size_t i = 0; i < 3; ++i) {
    const auto frame = reader.next();
    REQUIRE(frame.has_value());
    CHECK(frame->index == i);
  }
  CHECK_THROWS_AS(reader.next(), DataError);
  // Asking again reports the same error instead of hanging or skipping it.
  CHECK_THROWS_WITH(reader.next(), Catch::Contains(std::to_string(left_t(3)) + ".png") &&
                                       Catch::Contains("cannot decode image"));
}

// ---- errors ------------------------------------------------------------------------

TEST_CASE("missing folders and files of a sequence are named", "[dataset][errors]") {
  TempDir dir("firebot-dataset");
  write_sequence(dir.path());
  SECTION("missing mav0/cam1") {
    fs::remove_all(dir.path() / "mav0" / "cam1");
    CHECK_THROWS_AS(AslDataset(dir.path()), DataError);
    CHECK_THROWS_WITH(AslDataset(dir.path()), Catch::Contains("cam1") && Catch::Contains("not found"));
  }
  SECTION("missing cam0/data.csv") {
    fs::remove(dir.path() / "mav0" / "cam0" / "data.csv");
    CHECK_THROWS_AS(AslDataset(dir.path()), DataError);
    CHECK_THROWS_WITH(AslDataset(dir.path()), Catch::Contains("cam0/data.csv") && Catch::Contains("file not found"));
  }
  SECTION("missing sequence folder") {
    CHECK_THROWS_AS(AslDataset(dir.path() / "nope"), DataError);
  }
  SECTION("only one camera has a sensor.yaml") {
    fs::remove(dir.path() / "mav0" / "cam1" / "sensor.yaml");
    CHECK_THROWS_WITH(AslDataset(dir.path()), Catch::Contains("cam1/sensor.yaml"));
  }
  SECTION("an unusable calibration names both sensor.yaml files") {
    for (const char* cam : {"cam0", "cam1"})  // the same pose: zero baseline
      write_euroc_camera(dir.path() / "mav0" / cam / "sensor.yaml", pinhole({kWidth, kHeight}));
    CHECK_THROWS_AS(AslDataset(dir.path()), CalibrationError);
    CHECK_THROWS_WITH(AslDataset(dir.path()),
                      Catch::Contains("cam0/sensor.yaml") && Catch::Contains("cam1/sensor.yaml"));
  }
  SECTION("a missing image is reported when its pair is loaded") {
    fs::remove(right_png(dir.path(), 2));
    const AslDataset dataset(dir.path());
    CHECK_NOTHROW(dataset.load_pair(1));
    CHECK_THROWS_AS(dataset.load_pair(2), DataError);
    CHECK_THROWS_WITH(dataset.load_pair(2),
                      Catch::Contains(std::to_string(right_t(2)) + ".png") && Catch::Contains("file not found"));
  }
  SECTION("a corrupt PNG is reported when its pair is loaded") {
    static const char garbage[] = "\x89PNG\r\n\x1a\n garbage \0\xff\xfe";
    write_text(left_png(dir.path(), 1), std::string(garbage, sizeof garbage - 1));
    const AslDataset dataset(dir.path());
    CHECK_THROWS_AS(dataset.load_pair(1), DataError);
    CHECK_THROWS_WITH(dataset.load_pair(1), Catch::Contains(std::to_string(left_t(1)) + ".png") &&
                                                Catch::Contains("cannot decode image"));
    CHECK_THROWS_AS(load_thermal_png(left_png(dir.path(), 1), 0), DataError);
  }
  SECTION("a file of another format is refused before any decoder sees it") {
    // A Radiance HDR header made OpenCV allocate 1.9 GB (tests/fuzz/corpus/png).
    write_text(left_png(dir.path(), 1), "#?RGBE\nFORMAT=32-bit_rle_rgbe\n\n-Y 900000 +X 900000\n");
    const AslDataset dataset(dir.path());
    CHECK_THROWS_WITH(dataset.load_pair(1), Catch::Contains(std::to_string(left_t(1)) + ".png") &&
                                                Catch::Contains("not a PNG file"));
  }
  SECTION("an empty PNG file") {
    write_text(left_png(dir.path(), 0), "");
    CHECK_THROWS_AS(AslDataset(dir.path()).load_pair(0), DataError);
  }
}

TEST_CASE("load_pair checks stereo size, calibration size and bit depth", "[dataset][errors]") {
  TempDir dir("firebot-dataset");
  SECTION("left and right sizes differ") {
    SequenceOptions options;
    options.calibration = false;
    write_sequence(dir.path(), options);
    cv::imwrite(right_png(dir.path(), 2).string(), image16(0, {80, 60}));
    const AslDataset dataset(dir.path());
    CHECK_NOTHROW(dataset.load_pair(1));
    CHECK_THROWS_AS(dataset.load_pair(2), DataError);
    CHECK_THROWS_WITH(dataset.load_pair(2), Catch::Contains(std::to_string(left_t(2)) + ".png") &&
                                                Catch::Contains(std::to_string(right_t(2)) + ".png") &&
                                                Catch::Contains("64x48") && Catch::Contains("80x60"));
  }
  SECTION("image size differs from the calibration") {
    SequenceOptions options;
    options.calibration = false;
    write_sequence(dir.path(), options);
    CameraModel right = pinhole({80, 60});
    right.T_BS(0, 3) = 0.1;  // a real baseline, or the calibration is rejected
    write_euroc_camera(dir.path() / "mav0" / "cam0" / "sensor.yaml", pinhole({80, 60}));
    write_euroc_camera(dir.path() / "mav0" / "cam1" / "sensor.yaml", right);
    const AslDataset dataset(dir.path());
    REQUIRE(dataset.calibration().has_value());
    CHECK_THROWS_AS(dataset.load_pair(0), Error);
    CHECK_THROWS_WITH(dataset.load_pair(0), Catch::Contains(std::to_string(left_t(0)) + ".png") &&
                                                Catch::Contains("64x48") && Catch::Contains("80x60"));
  }
  SECTION("the second pair is 8-bit in a 16-bit sequence") {
    write_sequence(dir.path());
    cv::imwrite(left_png(dir.path(), 1).string(), image8(1));
    cv::imwrite(right_png(dir.path(), 1).string(), image8(2));
    const AslDataset dataset(dir.path());
    CHECK_NOTHROW(dataset.load_pair(0));
    CHECK_THROWS_AS(dataset.load_pair(1), DataError);
    CHECK_THROWS_WITH(dataset.load_pair(1), Catch::Contains(std::to_string(left_t(1)) + ".png") &&
                                                Catch::Contains("is 8-bit but the sequence is 16-bit"));
    CHECK_NOTHROW(dataset.load_pair(2));
  }
  SECTION("left and right depths differ within a pair") {
    write_sequence(dir.path());
    cv::imwrite(right_png(dir.path(), 0).string(), image8(2));
    const AslDataset dataset(dir.path());
    CHECK_THROWS_WITH(dataset.load_pair(0), Catch::Contains("is 8-bit but the left image"));
  }
}

TEST_CASE("load_thermal_png accepts gray and equal-channel images only", "[dataset][errors]") {
  TempDir dir("firebot-dataset");
  const fs::path gray3 = dir.path() / "gray3.png";
  cv::Mat g = image8(3);
  cv::Mat bgr;
  cv::merge(std::vector<cv::Mat>{g, g, g}, bgr);
  REQUIRE(cv::imwrite(gray3.string(), bgr));
  const Frame f = load_thermal_png(gray3, 42);
  CHECK(f.t_ns == 42);
  CHECK(f.source_bit_depth == 8);
  CHECK(same_pixels(f.img8, g));

  const fs::path colour = dir.path() / "colour.png";
  cv::Mat c;
  cv::merge(std::vector<cv::Mat>{g, g, image8(4)}, c);
  REQUIRE(cv::imwrite(colour.string(), c));
  CHECK_THROWS_WITH(load_thermal_png(colour, 0), Catch::Contains("colour.png") && Catch::Contains("CV_8UC3"));

  CHECK_THROWS_WITH(load_thermal_png(dir.path() / "none.png", 0), Catch::Contains("file not found"));
  CHECK_THROWS_AS(load_thermal_png(dir.path(), 0), DataError);  // a folder
}

TEST_CASE("non-monotonic timestamps name the file and line", "[dataset][errors]") {
  TempDir dir("firebot-dataset");
  SECTION("camera csv") {
    const fs::path csv = dir.path() / "cam0" / "data.csv";
    write_text(csv, "#timestamp [ns],filename\n100,100.png\n50,50.png\n");
    CHECK_THROWS_AS(read_camera_csv(csv), DataError);
    CHECK_THROWS_WITH(read_camera_csv(csv), Catch::Contains("data.csv:3") &&
                                                Catch::Contains("timestamp 50 is not after previous 100"));
  }
  SECTION("camera csv inside a sequence") {
    write_sequence(dir.path());
    write_text(dir.path() / "mav0" / "cam1" / "data.csv", "#timestamp [ns],filename\n\n7,7.png\n7,8.png\n");
    CHECK_THROWS_WITH(AslDataset(dir.path()), Catch::Contains("cam1/data.csv:4"));
  }
  SECTION("imu csv") {
    write_sequence(dir.path());
    const fs::path imu = dir.path() / "mav0" / "imu0" / "data.csv";
    write_text(imu, "#t\n10,0,0,0,0,0,9.8\n20,0,0,0,0,0,9.8\n15,0,0,0,0,0,9.8\n");
    // The strict reader refuses it, naming file and line ...
    CHECK_THROWS_AS(read_imu_csv(imu), DataError);
    CHECK_THROWS_WITH(read_imu_csv(imu), Catch::Contains("imu0/data.csv:4") &&
                                             Catch::Contains("timestamp 15 is not after previous 20"));
    // ... but the sequence opens: the IMU's order is the IMU stream's to
    // repair (slam/imu_stream.h), and commands without the IMU need none.
    const AslDataset data(dir.path());
    CHECK(data.imu().size() == 3);
    CHECK(data.imu_error().empty());
  }
  SECTION("ground truth") {
    const fs::path tum = dir.path() / "gt.tum";
    write_text(tum, "1 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n");
    CHECK_THROWS_WITH(read_groundtruth_tum(tum), Catch::Contains("gt.tum:2"));
  }
}

TEST_CASE("a damaged IMU recording: complete records kept, each problem one warning with file and line", "[dataset][errors]") {
  TempDir dir("firebot-dataset");
  const fs::path imu = dir.path() / "data.csv";
  std::vector<std::string> warnings;
  SECTION("a last line cut short") {
    write_text(imu, "#t\n10,0,0,0,0,0,9.8\n20,0,0,0,0,0,9.8\n30,0,0.1\n");
    const auto samples = read_imu_csv_tolerant(imu, warnings);
    CHECK(samples.size() == 2);
    REQUIRE(warnings.size() == 1);
    CHECK_THAT(warnings[0], Catch::Contains("data.csv:4") && Catch::Contains("cut short"));
  }
  SECTION("malformed lines in the middle, NaN kept for the stream") {
    write_text(imu, "10,0,0,0,0,0,9.8\nabc\n20,0,nan,0,0,0,9.8\n30,0,0\n40,0,0,0,0,0,9.8\n");
    const auto samples = read_imu_csv_tolerant(imu, warnings);
    CHECK(samples.size() == 3);
    CHECK(std::isnan(samples[1].gyro[1]));
    REQUIRE(warnings.size() == 1);
    CHECK_THAT(warnings[0], Catch::Contains("2 malformed") && Catch::Contains("line 2"));
  }
  SECTION("a damaged IMU file does not stop the sequence, it is reported") {
    write_sequence(dir.path());
    fs::remove(dir.path() / "mav0" / "imu0" / "data.csv");
    fs::create_directories(dir.path() / "mav0" / "imu0" / "data.csv");  // a folder: unreadable
    const AslDataset data(dir.path());
    CHECK(data.imu().empty());
    CHECK_THAT(data.imu_error(), Catch::Contains("imu0/data.csv"));
  }
}

TEST_CASE("malformed CSV and TUM lines name the file, line and content", "[dataset][errors]") {
  TempDir dir("firebot-dataset");
  const fs::path imu = dir.path() / "imu0" / "data.csv";
  SECTION("imu line with a non-number and too few values") {
    write_text(imu, "#timestamp\n123,abc,5\n");
    CHECK_THROWS_AS(read_imu_csv(imu), DataError);
    CHECK_THROWS_WITH(read_imu_csv(imu), Catch::Contains("data.csv:2") && Catch::Contains("got '123,abc,5'"));
  }
  SECTION("trailing garbage in a number") {
    write_text(imu, "1,0,0,0,0,0,9.8x\n");
    CHECK_THROWS_WITH(read_imu_csv(imu), Catch::Contains("data.csv:1") && Catch::Contains("9.8x"));
  }
  SECTION("too many values, empty value, NaN, overflow, fractional timestamp") {
    for (const char* line : {"1,0,0,0,0,0,1,2", "1,0,,0,0,0,1", "1,0,nan,0,0,0,1", "1.5,0,0,0,0,0,1",
                             "1,+-2,0,0,0,0,1", "1,0,0,0,0,0,1e999", "99999999999999999999,0,0,0,0,0,1"}) {
      write_text(imu, line);
      CHECK_THROWS_AS(read_imu_csv(imu), DataError);
    }
  }
  SECTION("camera csv with one column") {
    const fs::path cam = dir.path() / "cam.csv";
    write_text(cam, "#\n100,100.png\n200\n");
    CHECK_THROWS_WITH(read_camera_csv(cam), Catch::Contains("cam.csv:3") && Catch::Contains("got '200'"));
  }
  SECTION("TUM line with 7 values") {
    const fs::path tum = dir.path() / "groundtruth.tum";
    write_text(tum, "# t tx ty tz qx qy qz qw\n0.0 1 2 3 0 0 0 1\n0.1 1 2 3 0 0 1\n");
    CHECK_THROWS_AS(read_groundtruth_tum(tum), DataError);
    CHECK_THROWS_WITH(read_groundtruth_tum(tum),
                      Catch::Contains("groundtruth.tum:3") && Catch::Contains("got '0.1 1 2 3 0 0 1'"));
  }
  SECTION("ASL ground truth with 7 values") {
    const fs::path gt = dir.path() / "gt.csv";
    write_text(gt, "1,0,0,0,1,0,0\n");
    CHECK_THROWS_WITH(read_groundtruth_asl(gt), Catch::Contains("gt.csv:1") && Catch::Contains("at least 8"));
  }
  SECTION("zero-norm quaternion") {
    const fs::path gt = dir.path() / "gt.csv";
    write_text(gt, "1,0,0,0,0,0,0,0\n");
    CHECK_THROWS_WITH(read_groundtruth_asl(gt), Catch::Contains("gt.csv:1") && Catch::Contains("zero norm"));
  }
  SECTION("missing file") {
    CHECK_THROWS_WITH(read_imu_csv(dir.path() / "none.csv"), Catch::Contains("none.csv") &&
                                                                  Catch::Contains("file not found"));
  }
}

TEST_CASE("random text never crashes the readers", "[dataset][errors]") {
  TempDir dir("firebot-dataset");
  const fs::path file = dir.path() / "fuzz.csv";
  std::mt19937 rng(1234);
  const std::string alphabet = "0123456789,.-+e# \t\r\nabcnaif\x80\xff";
  std::uniform_int_distribution<std::size_t> pick(0, alphabet.size() - 1);
  std::uniform_int_distribution<int> length(0, 200);
  int parsed = 0;
  for (int round = 0; round < 300; ++round) {
    std::string text;
    for (int n = length(rng); n > 0; --n) text += alphabet[pick(rng)];
    if (round % 3 == 0) text = "1,2,3,4,5,6,7\n" + text.substr(0, 5);
    write_text(file, text);
    for (int reader = 0; reader < 4; ++reader) {
      try {
        if (reader == 0) read_camera_csv(file);
        if (reader == 1) read_imu_csv(file);
        if (reader == 2) read_groundtruth_asl(file);
        if (reader == 3) read_groundtruth_tum(file);
        ++parsed;
      } catch (const DataError&) {
        // the only acceptable failure
      }
    }
  }
  CHECK(parsed > 0);
}

// ---- writer errors -------------------------------------------------------------------

TEST_CASE("AslWriter rejects a bad root, bad images and out-of-order timestamps", "[dataset][errors]") {
  TempDir dir("firebot-dataset");
  SECTION("root under a regular file") {
    write_text(dir.path() / "file", "x");
    CHECK_THROWS_AS(AslWriter(dir.path() / "file" / "seq"), DataError);
  }
  SECTION("timestamps must increase per stream") {
    AslWriter writer(dir.path());
    writer.add_image(0, 100, image16(0));
    writer.add_image(1, 100, image16(1));  // the other camera has its own order
    CHECK_THROWS_AS(writer.add_image(0, 100, image16(0)), DataError);
    CHECK_THROWS_AS(writer.add_image(0, 50, image16(0)), DataError);
    ImuSample s = imu_sample(1);
    writer.add_imu(s);
    CHECK_THROWS_AS(writer.add_imu(s), DataError);
    const std::vector<PoseStamped> backwards{groundtruth_poses()[1], groundtruth_poses()[0]};
    CHECK_THROWS_AS(writer.write_groundtruth(backwards), DataError);
  }
  SECTION("bad camera or image type") {
    AslWriter writer(dir.path());
    CHECK_THROWS_AS(writer.add_image(2, 100, image16(0)), ConfigError);
    CHECK_THROWS_AS(writer.add_image(0, 100, cv::Mat()), ConfigError);
    CHECK_THROWS_AS(writer.add_image(0, 100, cv::Mat(4, 4, CV_32FC1, 0.0f)), ConfigError);
  }
  SECTION("csv headers") {
    { AslWriter writer(dir.path()); writer.add_imu(imu_sample(0)); }
    std::ifstream cam(dir.path() / "mav0" / "cam1" / "data.csv");
    std::string line;
    std::getline(cam, line);
    CHECK(line == "#timestamp [ns],filename");
    std::ifstream imu(dir.path() / "mav0" / "imu0" / "data.csv");
    std::getline(imu, line);
    CHECK(line.rfind("#timestamp [ns],w_RS_S_x [rad s^-1]", 0) == 0);
  }
}
