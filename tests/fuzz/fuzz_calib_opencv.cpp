// OpenCV FileStorage stereo calibration (K1 D1 K2 D2 R T, image size). The
// first byte picks the extension (FileStorage reads by it): yaml, xml, json.
#include "core/calibration.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  static const char* const kNames[] = {"stereo.yaml", "stereo.xml", "stereo.json"};
  const auto path = firebot::fuzz::write_input(kNames[data[0] % 3], data + 1, size - 1);
  firebot::fuzz::expect_ok_or_error([&] {
    const firebot::StereoCalibration stereo = firebot::read_opencv_stereo(path);
    firebot::build_rectification(stereo, 0.2);
  });
  return 0;
}
