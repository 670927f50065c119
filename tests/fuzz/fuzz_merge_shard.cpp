// A shard's run file (`firebot bench --shard I/N`) as `firebot merge`
// reads it: validated alone (--validate), then merged as the one shard of
// its run (a 1-shard run merges whole; others are refused as incomplete).
#include "bench/bench_merge.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace firebot;
  const auto path = fuzz::write_input("shard.json", data, size);
  fuzz::expect_ok_or_error([&] {
    const ShardFile shard{path.string(), read_json_file(path.string())};
    validate_bench_shard(shard);
  });
  fuzz::expect_ok_or_error([&] {
    const ShardFile shard{path.string(), read_json_file(path.string())};
    (void)merge_bench_shards({shard});
  });
  return 0;
}
