// Bench run files through the report's reader and validator
// (reports/run_file.cpp: load_run_file = parse + validate_run), then merged
// as the report merges them.
#include "reports/run_file.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace firebot;
  using namespace firebot::report;
  const auto path = fuzz::write_input("run.json", data, size);
  fuzz::expect_ok_or_error([&] {
    const RunFile run = load_run_file(path);
    const MergedRuns merged = merge_runs({run});
    (void)merged;
  });
  return 0;
}
