// Thermal PNGs through the dataset reader (load_thermal_png): 8/16-bit,
// colour, truncated, huge dimensions in the header.
#include "datasets/asl_dataset.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = firebot::fuzz::write_input("1000.png", data, size);
  firebot::fuzz::expect_ok_or_error([&] { firebot::load_thermal_png(path, 1000); });
  return 0;
}
