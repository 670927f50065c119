// The pieces behind the command line's messages: the edit distance and the
// "did you mean" suggestion (core/suggest.h), and where shipped data files
// are found at run time (core/data_paths.h).

#include <catch2/catch.hpp>
#include <fstream>

#include "core/data_paths.h"
#include "core/error.h"
#include "core/suggest.h"
#include "tests/tests_support.h"

using namespace firebot;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;

TEST_CASE("edit distance counts inserts, deletes, substitutions and swaps", "[suggest]") {
  CHECK(edit_distance("", "") == 0);
  CHECK(edit_distance("simulate", "simulate") == 0);
  CHECK(edit_distance("simulat", "simulate") == 1);   // a letter missing
  CHECK(edit_distance("simullate", "simulate") == 1); // a letter too many
  CHECK(edit_distance("simulabe", "simulate") == 1);  // a wrong letter
  CHECK(edit_distance("trian", "train") == 1);        // two letters swapped
  CHECK(edit_distance("", "abc") == 3);
  CHECK(edit_distance("kitten", "sitting") == 3);
}

TEST_CASE("a one-letter typo gets the nearest name, an unrelated word none", "[suggest]") {
  const std::vector<std::string> commands = {"agc", "bench", "simulate", "slam", "vocab"};
  CHECK(nearest_name("simulat", commands) == "simulate");
  CHECK(nearest_name("bnech", commands) == "bench");
  CHECK(nearest_name("slma", commands) == "slam");
  CHECK(nearest_name("frobnicate", commands).empty());
  CHECK(nearest_name("bench", commands).empty());  // an exact name needs no suggestion
  CHECK(did_you_mean("--prest", {"--preset", "--out"}) == " (did you mean '--preset'?)");
  CHECK(did_you_mean("zzz", {"--preset", "--out"}).empty());
}

TEST_CASE("a data file is found in the first root that has it", "[data_paths]") {
  const testing::TempDir dir("firebot-data-paths");
  const fs::path first = dir.path() / "prefix" / "share" / "firebot";
  const fs::path second = dir.path() / "source";
  fs::create_directories(first / "configs");
  fs::create_directories(second / "configs");
  std::ofstream(second / "configs" / "a.json") << "{}";
  std::ofstream(first / "configs" / "b.json") << "{}";
  std::ofstream(second / "configs" / "b.json") << "{}";
  CHECK(find_data_file("configs/a.json", {first, second}) == second / "configs" / "a.json");
  CHECK(find_data_file("configs/b.json", {first, second}) == first / "configs" / "b.json");
}

TEST_CASE("a missing data file names every place looked", "[data_paths]") {
  const testing::TempDir dir("firebot-data-paths");
  const fs::path first = dir.path() / "one";
  const fs::path second = dir.path() / "two";
  CHECK_THROWS_AS(find_data_file("cnn/models/x.onnx", {first, second}), DataError);
  CHECK_THROWS_WITH(find_data_file("cnn/models/x.onnx", {first, second}),
                    Contains("cnn/models/x.onnx") && Contains((first / "cnn/models/x.onnx").string()) &&
                        Contains((second / "cnn/models/x.onnx").string()));
}

TEST_CASE("the default roots end with the source tree, which has the shipped files", "[data_paths]") {
  const auto roots = data_roots();
  REQUIRE(roots.size() >= 2);
  CHECK(roots.back() == fs::path(FIREBOT_SOURCE_DIR));
  CHECK(fs::exists(find_data_file("features/plugins/data/brief_pattern_v1.txt")));
  CHECK(file_checksum(find_data_file("data_manifest.txt")).rfind("fnv1a64:", 0) == 0);
}
