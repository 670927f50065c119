// Other tools' calibration files (core/calibration_formats.cpp): ROS
// camera_info YAML, Kalibr camchain, Kalibr/EuRoC IMU noise, and the format
// detection that `firebot import --calib` uses.
#include "core/calibration_formats.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = firebot::fuzz::write_input("calib.yaml", data, size);
  firebot::fuzz::expect_ok_or_error([&] {
    const firebot::RosCameraInfo info = firebot::read_ros_camera_info_yaml(path);
    firebot::validate(firebot::camera_from_ros(info), path.string());
    std::string why_not;
    firebot::stereo_from_ros(info, info, why_not);
  });
  firebot::fuzz::expect_ok_or_error([&] { firebot::read_kalibr_camchain(path); });
  firebot::fuzz::expect_ok_or_error([&] { firebot::read_imu_noise_yaml(path); });
  firebot::fuzz::expect_ok_or_error([&] { firebot::detect_calibration_format(path); });
  return 0;
}
