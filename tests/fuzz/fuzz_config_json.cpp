// JSON configs through the registry: a bench config's pipelines (every
// plugin's schema: unknown names, ill-typed and out-of-range values) and the
// SLAM config (slam/slam_config.cpp), both from the same text.
#include <string>

#include "core/params.h"
#include "features/pipeline.h"
#include "slam/slam_config.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace firebot;
  const std::string text(reinterpret_cast<const char*>(data), size);
  fuzz::expect_ok_or_error([&] {
    const Json json = parse_json_text(text, "fuzz.json");
    fuzz::expect_ok_or_error([&] { load_pipelines(json, "fuzz.json"); });
    fuzz::expect_ok_or_error([&] { slam::slam_config_from_json(json, "fuzz.json"); });
  });
  return 0;
}
