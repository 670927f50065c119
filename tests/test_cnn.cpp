// CNN descriptor (features/plugins/descriptors/cnn.cpp, bench/cnn_patch_export.h): the
// shipped models load and give unit-length descriptors of the declared size,
// reproduce torch's numbers for the patches saved at export, are
// deterministic and independent of batch size and thread count; the patch
// exporter's geometry and .npy files; clear errors for a missing, corrupt or
// mismatched model; and on a simulator pair, CNN matching beats random
// assignment by a wide margin, within a band of the model card's value.

#include <catch2/catch.hpp>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <random>

#include "bench/ground_truth.h"
#include "core/error.h"
#include "features/features.h"
#include "core/registry.h"
#include "core/thermal.h"
#include "datasets/asl_dataset.h"
#include "bench/cnn_patch_export.h"
#include "features/frame_preparation.h"
#include "datasets/sim/simulator.h"
#include "tests/feature_fixtures.h"
#include "tests/tests_support.h"

using namespace firebot;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

const fs::path kModels = fs::path(FIREBOT_SOURCE_DIR) / "cnn" / "models";

std::unique_ptr<Descriptor> make_cnn(const Json& params = Json::object()) {
  return Registry<Descriptor>::instance().create("cnn", params);
}

// Keypoints on a grid over a textured image, sizes like SURF's and ORB's.
std::vector<cv::KeyPoint> grid_keypoints(cv::Size size, int step) {
  std::vector<cv::KeyPoint> kps;
  for (int y = step; y < size.height - step; y += step)
    for (int x = step; x < size.width - step; x += step)
      kps.emplace_back(static_cast<float>(x) + 0.3f, static_cast<float>(y) + 0.6f, (x / step) % 2 ? 15.f : 31.f);
  return kps;
}

double max_abs_diff(const cv::Mat& a, const cv::Mat& b) { return cv::norm(a, b, cv::NORM_INF); }

// The model's <name>.check.json (written by cnn/train.py): a few patches and
// torch's descriptors of them. Each patch goes into a frame 1 px larger on
// every side, the keypoint on the pixel grid of the window with a size small
// enough for a window of exactly the patch side: the plugin then samples the
// saved pixels, and cv::dnn must give torch's numbers.
void check_against_torch(const fs::path& onnx, int descriptor_size) {
  const fs::path file = onnx.parent_path() / (onnx.stem().string() + ".check.json");
  INFO(file);
  const Json check = read_json_file(file.string());
  const int side = check["size"].get<int>();
  const auto descriptor = make_cnn({{"model", onnx.string()}, {"descriptorSize", descriptor_size}, {"inputSize", side}});
  REQUIRE(check["patches"].size() > 0);
  for (std::size_t i = 0; i < check["patches"].size(); ++i) {
    cv::Mat image(side + 2, side + 2, CV_8UC1, cv::Scalar(0));
    const auto values = check["patches"][i].get<std::vector<int>>();
    REQUIRE(values.size() == static_cast<std::size_t>(side * side));
    for (int y = 0; y < side; ++y)
      for (int x = 0; x < side; ++x)
        image.at<std::uint8_t>(y + 1, x + 1) = static_cast<std::uint8_t>(values[static_cast<std::size_t>(y * side + x)]);
    std::vector<cv::KeyPoint> kps{cv::KeyPoint(0.5f * side + 0.5f, 0.5f * side + 0.5f, 10.f)};
    const cv::Mat d = descriptor->compute(testing::make_frame(image), kps);
    REQUIRE(d.rows == 1);
    const auto expected = check["descriptors"][i].get<std::vector<float>>();
    REQUIRE(static_cast<int>(expected.size()) == d.cols);
    CHECK(max_abs_diff(d, cv::Mat(expected).reshape(1, 1)) < 1e-4);
  }
}

}  // namespace

TEST_CASE("cnn: the shipped models load and give unit-length descriptors of their size", "[cnn]") {
  const Frame frame = testing::make_frame(testing::textured_image({200, 160}, 3));
  for (const int size : {128, 256}) {
    INFO("descriptorSize " << size);
    const auto descriptor = make_cnn({{"descriptorSize", size}});
    CHECK(descriptor->norm() == DescriptorNorm::L2);
    CHECK(descriptor->input_depth() == InputDepth::Bits8);
    auto kps = grid_keypoints(frame.img8.size(), 24);
    const std::size_t before = kps.size();
    const cv::Mat d = descriptor->compute(frame, kps);
    REQUIRE(d.rows == static_cast<int>(kps.size()));
    CHECK(kps.size() > before / 2);
    CHECK(d.cols == size);
    CHECK(d.type() == CV_32FC1);
    for (int r = 0; r < d.rows; ++r) CHECK(cv::norm(d.row(r)) == Approx(1.0).margin(1e-4));
  }
}

// FIREBOT_CNN_CHECK_MODEL (and FIREBOT_CNN_CHECK_SIZE, the descriptor size)
// checks another model instead: tests/cnn_train_test.sh passes a freshly trained one.
TEST_CASE("cnn: the plugin reproduces torch's descriptors of the patches saved at export", "[cnn]") {
  if (const char* model = std::getenv("FIREBOT_CNN_CHECK_MODEL")) {
    const char* size = std::getenv("FIREBOT_CNN_CHECK_SIZE");
    WARN("checking " << model);
    check_against_torch(model, size ? std::atoi(size) : 128);
    return;
  }
  for (const int size : {128, 256}) check_against_torch(kModels / ("cnn32_d" + std::to_string(size) + ".onnx"), size);
}

TEST_CASE("cnn: same patch, same descriptor, and batch size and threads do not change it", "[cnn]") {
  const Frame frame = testing::make_frame(testing::textured_image({240, 200}, 4));
  auto kps = grid_keypoints(frame.img8.size(), 20);
  kps.push_back(kps[kps.size() / 2]);  // a duplicate keypoint, mid-image
  auto kps_single = kps, kps_threads = kps, kps_again = kps;
  const auto batched = make_cnn({{"batchSize", 64}});
  const cv::Mat a = batched->compute(frame, kps);
  const cv::Mat again = batched->compute(frame, kps_again);
  REQUIRE(a.rows > 40);
  CHECK(max_abs_diff(a, again) == 0.0);
  // The duplicate (the last keypoint kept) gives the row of its original.
  REQUIRE(kps.back().pt == kps_again.back().pt);
  int original = -1;
  for (int i = 0; i + 1 < static_cast<int>(kps.size()); ++i)
    if (kps[static_cast<std::size_t>(i)].pt == kps.back().pt) original = i;
  REQUIRE(original >= 0);
  CHECK(max_abs_diff(a.row(original), a.row(a.rows - 1)) == 0.0);
  const cv::Mat single = make_cnn({{"batchSize", 1}})->compute(frame, kps_single);
  const cv::Mat threaded = make_cnn({{"batchSize", 16}, {"threads", 3}})->compute(frame, kps_threads);
  REQUIRE(single.rows == a.rows);
  REQUIRE(threaded.rows == a.rows);
  CHECK(max_abs_diff(a, single) < 1e-5);
  CHECK(max_abs_diff(a, threaded) < 1e-5);
}

TEST_CASE("cnn: 16-bit input and keypoints near the border", "[cnn]") {
  const Frame frame = testing::make_frame(testing::textured_image16({160, 128}, 5));
  std::vector<cv::KeyPoint> kps{{2.f, 2.f, 20.f}, {80.f, 64.f, 20.f}, {157.f, 60.f, 20.f}, {80.f, 64.f, 400.f}};
  const cv::Mat d = make_cnn({{"depth", "16"}})->compute(frame, kps);
  // The border keypoints have no patch; a huge size is capped at maxWindow (128 px > 128 rows: dropped too).
  REQUIRE(kps.size() == 1);
  CHECK(d.rows == 1);
  CHECK(kps[0].size == 20.f);
  std::vector<cv::KeyPoint> none;
  CHECK(make_cnn()->compute(frame, none).rows == 0);
}

TEST_CASE("cnn: missing, corrupt or mismatched models give clear errors", "[cnn]") {
  testing::TempDir dir("firebot-cnn-test");
  CHECK_THROWS_WITH(make_cnn({{"model", (dir.path() / "none.onnx").string()}}),
                    Contains("none.onnx") && Contains("not found"));
  const fs::path corrupt = dir.path() / "corrupt.onnx";
  testing::write_text(corrupt, "this is not a protobuf");
  CHECK_THROWS_AS(make_cnn({{"model", corrupt.string()}}), DataError);
  CHECK_THROWS_WITH(make_cnn({{"model", corrupt.string()}}), Contains("corrupt.onnx") && Contains("not a readable ONNX"));
  // A truncated copy of a real model.
  std::ifstream in(kModels / "cnn32_d128.onnx", std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  REQUIRE(bytes.size() > 1000);
  testing::write_text(dir.path() / "truncated.onnx", bytes.substr(0, bytes.size() / 2));
  CHECK_THROWS_AS(make_cnn({{"model", (dir.path() / "truncated.onnx").string()}}), DataError);
  const std::string model = (kModels / "cnn32_d128.onnx").string();
  CHECK_THROWS_WITH(make_cnn({{"model", model}, {"inputSize", 64}}), Contains("does not take 64x64") && Contains("cnn32_d128"));
  CHECK_THROWS_WITH(make_cnn({{"model", model}, {"descriptorSize", 256}}),
                    Contains("128-d") && Contains("'descriptorSize' is 256"));
  CHECK_THROWS_AS(make_cnn({{"inputSize", 48}}), ConfigError);
  CHECK_THROWS_AS(make_cnn({{"threads", 0}}), ConfigError);
}

TEST_CASE("cnn patches: geometry, standardisation and .npy files", "[cnn]") {
  const cnn::PatchGeometry g;  // 32 px, scale 1.5, window <= 128
  CHECK(cnn::window_side(cv::KeyPoint(0, 0, 9.f), g) == 32);
  CHECK(cnn::window_side(cv::KeyPoint(0, 0, 31.f), g) == 47);
  CHECK(cnn::window_side(cv::KeyPoint(0, 0, 500.f), g) == 128);

  // A window of exactly 32 px on the pixel grid copies the pixels.
  cv::Mat image(40, 40, CV_8UC1);
  for (int y = 0; y < 40; ++y)
    for (int x = 0; x < 40; ++x) image.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(3 * x + 2 * y);
  cv::Mat patch;
  REQUIRE(cnn::extract_patch(image, cv::KeyPoint(19.5f, 20.5f, 10.f), g, patch));
  CHECK(patch.size() == cv::Size(32, 32));
  CHECK(patch.at<float>(0, 0) == 3.f * 4 + 2.f * 5);
  CHECK(patch.at<float>(31, 31) == 3.f * 35 + 2.f * 36);
  CHECK_FALSE(cnn::extract_patch(image, cv::KeyPoint(10.f, 20.f, 10.f), g, patch));

  std::vector<float> z(32 * 32);
  REQUIRE(cnn::extract_patch(image, cv::KeyPoint(19.5f, 20.5f, 10.f), g, patch));
  cnn::standardise_patch(patch, z.data());
  double sum = 0.0, sum_sq = 0.0;
  for (const float v : z) {
    sum += v;
    sum_sq += v * v;
  }
  CHECK(sum / 1024 == Approx(0.0).margin(1e-5));
  CHECK(sum_sq / 1024 == Approx(1.0).epsilon(1e-4));
  cv::Mat flat(32, 32, CV_32F, cv::Scalar(7));
  cnn::standardise_patch(flat, z.data());
  CHECK(*std::max_element(z.begin(), z.end()) == 0.f);

  testing::TempDir dir("firebot-cnn-npy");
  cnn::write_npy(dir.path() / "a.npy", std::vector<std::int32_t>{1, -2, 3}, {3});
  std::ifstream in(dir.path() / "a.npy", std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  REQUIRE(bytes.size() > 12);
  const std::size_t data_offset = bytes.size() - 12;
  CHECK(data_offset % 64 == 0);  // the header is padded to a multiple of 64 bytes
  CHECK(bytes.substr(0, 8) == std::string("\x93NUMPY\x01\x00", 8));
  CHECK(static_cast<std::size_t>(static_cast<unsigned char>(bytes[8]) + 256 * static_cast<unsigned char>(bytes[9])) == data_offset - 10);
  CHECK_THAT(bytes, Contains("'descr': '<i4'") && Contains("'shape': (3,)"));
  CHECK(bytes[data_offset - 1] == '\n');
  std::int32_t second = 0;
  std::memcpy(&second, bytes.data() + data_offset + 4, 4);
  CHECK(second == -2);
  CHECK_THROWS_AS(cnn::write_npy(dir.path() / "b.npy", std::vector<std::uint8_t>{1, 2}, {3}), Error);
}

// One simulated pair (the tiny preset, seed 7, depth): ORB keypoints in both
// rectified images, CNN descriptors, cross-checked brute force. The share of
// matches within 1.5 px of the true position is compared with random
// assignment and with the model card's value (cnn/models/README.md).
TEST_CASE("cnn: matching a simulator pair beats random assignment", "[cnn]") {
  testing::TempDir dir("firebot-cnn-sim");
  const auto options = sim::resolve_options("tiny", Json{{"frames", 1}, {"depth_every", 1}, {"seed", 7}});
  sim::Simulator(options).write(dir.path() / "seq", {});
  const AslDataset dataset(dir.path() / "seq");
  REQUIRE(dataset.calibration());
  const Rectification rect = build_rectification(*dataset.calibration(), 0.2);
  const StereoGroundTruth truth(dir.path() / "seq", *dataset.calibration(), rect);
  FramePreparation preparation(ThermalParams{}, rect);  // the benchmark's view of the pair
  StereoFrame pair = preparation.load(dataset, 0);
  const cv::Mat depth = truth.depth_for(pair.t_ns);
  REQUIRE_FALSE(depth.empty());

  const auto orb = Registry<Extractor>::instance().create("orb");
  const auto descriptor = make_cnn();
  FeatureSet left{&pair.left, orb->detect(pair.left), {}, DescriptorNorm::L2};
  FeatureSet right{&pair.right, orb->detect(pair.right), {}, DescriptorNorm::L2};
  left.descriptors = descriptor->compute(pair.left, left.keypoints);
  right.descriptors = descriptor->compute(pair.right, right.keypoints);
  REQUIRE(left.keypoints.size() > 100);
  REQUIRE(right.keypoints.size() > 100);
  const auto matches = Registry<Matcher>::instance().create("bruteforce")->match(left, right);

  auto precision = [&](const std::vector<std::pair<int, int>>& assigned) {
    int evaluable = 0, correct = 0;
    for (const auto& [l, r] : assigned) {
      const auto t = truth.right_position(depth, left.keypoints[static_cast<std::size_t>(l)].pt);
      if (!t) continue;
      ++evaluable;
      const cv::Point2f d = *t - right.keypoints[static_cast<std::size_t>(r)].pt;
      correct += std::hypot(d.x, d.y) <= 1.5;
    }
    return evaluable ? static_cast<double>(correct) / evaluable : 0.0;
  };
  std::vector<std::pair<int, int>> cnn_pairs, random_pairs;
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> any(0, static_cast<int>(right.keypoints.size()) - 1);
  for (const cv::DMatch& m : matches) {
    cnn_pairs.emplace_back(m.queryIdx, m.trainIdx);
    random_pairs.emplace_back(m.queryIdx, any(rng));
  }
  const double cnn_precision = precision(cnn_pairs), random_precision = precision(random_pairs);
  const double match_rate = static_cast<double>(matches.size()) / static_cast<double>(left.keypoints.size());
  INFO("matches " << matches.size() << " of " << left.keypoints.size() << " (rate " << match_rate
                  << "), true precision " << cnn_precision << ", random " << random_precision);
  CHECK(cnn_precision > random_precision + 0.3);
  CHECK(cnn_precision > 5 * random_precision);
  // The model card (cnn/models/README.md): true precision 0.820 on this pair
  // with cnn32_d128, 724 matches (0.898 and 761 on the former block-wall
  // scene, whose lattice corners matched easily). The band of +-0.05 absorbs
  // small changes of the ORB keypoints or float rounding, not a model or
  // patch path that loses one correct match in ten (0.74).
  CHECK(cnn_precision == Approx(0.82).margin(0.05));
}
