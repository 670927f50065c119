#pragma once
// The reference outputs of other implementations (OpenCV-contrib 4.6 and
// such) in shared/reference beside the source tree: too large for the
// repository, and not every checkout has them. A test without them is skipped
// visibly: it prints "SKIPPED: reference data missing at PATH", which ctest
// reports as skipped (SKIP_REGULAR_EXPRESSION in tests/CMakeLists.txt). With
// the environment variable CI set the test fails instead, so that CI cannot
// go green by comparing with nothing.
// Header-only: it uses Catch2's macros, which tests_support does not link.

#include <catch2/catch.hpp>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <initializer_list>
#include <string>

namespace firebot::testing {

inline bool running_on_ci() {
  const char* ci = std::getenv("CI");
  return ci != nullptr && *ci != '\0' && std::strcmp(ci, "0") != 0 && std::strcmp(ci, "false") != 0;
}

// The folder shared/reference/<folder> that holds every one of `files`, or an
// empty path after the skip message (a FAIL under CI). Call it at the top of
// a TEST_CASE and return when it is empty.
inline std::filesystem::path reference_data(const std::string& folder, std::initializer_list<const char*> files) {
  const std::filesystem::path beside_source =
      (std::filesystem::path(FIREBOT_SOURCE_DIR) / ".." / "shared" / "reference" / folder).lexically_normal();
  std::filesystem::path missing;  // the first file not found beside the source
  for (const std::filesystem::path& dir : {beside_source, std::filesystem::path("/work/shared/reference") / folder}) {
    std::filesystem::path absent;
    for (const char* file : files)
      if (absent.empty() && !std::filesystem::exists(dir / file)) absent = dir / file;
    if (absent.empty()) return dir;
    if (missing.empty()) missing = absent;
  }
  if (running_on_ci()) FAIL("reference data missing at " << missing.string() << " (CI is set: a failure, not a skip)");
  WARN("SKIPPED: reference data missing at " << missing.string());
  return {};
}

}  // namespace firebot::testing
