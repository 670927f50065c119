// A bench baseline file (reports/baselines/*.json) as `firebot bench
// --baseline` reads it (read_json_file) and compares a run with it; the
// input is both the run and the baseline.
#include "bench/baseline.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace firebot;
  const auto path = fuzz::write_input("baseline.json", data, size);
  fuzz::expect_ok_or_error([&] {
    const Json baseline = read_json_file(path.string());
    format_changes(compare_to_baseline(baseline, baseline, BaselineTolerances{}));
  });
  return 0;
}
