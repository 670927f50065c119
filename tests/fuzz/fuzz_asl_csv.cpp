// The ASL/EuRoC text files: a camera's data.csv, imu0/data.csv (strict and
// tolerant), the ASL ground truth and TUM. Every reader sees every input.
#include "datasets/asl_dataset.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace firebot;
  const auto path = fuzz::write_input("mav0/cam0/data.csv", data, size);
  fuzz::expect_ok_or_error([&] {
    const auto left = read_camera_csv(path);
    pair_by_timestamp(left, left);
  });
  fuzz::expect_ok_or_error([&] { read_imu_csv(path); });
  fuzz::expect_ok_or_error([&] {
    std::vector<std::string> warnings;
    read_imu_csv_tolerant(path, warnings);
  });
  fuzz::expect_ok_or_error([&] { read_body_groundtruth_asl(path); });
  fuzz::expect_ok_or_error([&] { read_groundtruth_tum(path); });
  return 0;
}
