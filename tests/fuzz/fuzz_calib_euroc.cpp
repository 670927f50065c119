// EuRoC/ASL sensor.yaml (camera and IMU) through core/calibration.cpp.
#include "core/calibration.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = firebot::fuzz::write_input("cam0/sensor.yaml", data, size);
  firebot::fuzz::expect_ok_or_error([&] {
    const firebot::CameraModel camera = firebot::read_euroc_camera(path);
    firebot::validate(firebot::stereo_from_euroc(camera, camera), path.string());
  });
  firebot::fuzz::expect_ok_or_error([&] { firebot::read_euroc_imu(path); });
  return 0;
}
