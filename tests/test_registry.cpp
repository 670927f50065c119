// Registry<T> and declared parameters: creation, defaults, every validation
// error, and that the built-in plugins survived static linking.

#include <catch2/catch.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "features/features.h"
#include "core/registry.h"

using namespace firebot;

namespace {

struct Widget {
  static constexpr const char* kind = "widget";
  int size;
  double scale;
  std::string mode;
};

Registry<Widget>& widgets() {
  auto& registry = Registry<Widget>::instance();
  if (!registry.contains("box")) {
    registry.add({"box",
                  "a test widget",
                  {{"size", 3, "side length", 1.0, 10.0},
                   {"scale", 1.5, "a float"},
                   {"mode", std::string("fast"), "a choice", {}, {}, {"fast", "slow"}},
                   {"on", true, "a flag"}},
                  [](const Json& p) {
                    return std::make_unique<Widget>(
                        Widget{p["size"].get<int>(), p["scale"].get<double>(), p["mode"].get<std::string>()});
                  }});
    registry.add({"ball", "another", {}, [](const Json&) { return std::make_unique<Widget>(Widget{0, 0.0, ""}); }});
  }
  return registry;
}

}  // namespace

TEST_CASE("registry creates with defaults and given parameters") {
  auto w = widgets().create("box");
  CHECK(w->size == 3);
  CHECK(w->scale == 1.5);
  CHECK(w->mode == "fast");
  w = widgets().create("box", {{"size", 7}, {"scale", 2}, {"mode", "slow"}});
  CHECK(w->size == 7);
  CHECK(w->scale == 2.0);  // an integer is a valid number
  CHECK(w->mode == "slow");
  CHECK(widgets().create("box", {{"size", 4.0}})->size == 4);  // integral float accepted for int
  CHECK(widgets().create("box", nullptr)->size == 3);          // null = no parameters
  const Json resolved = widgets().resolve("box", {{"size", 5}});
  CHECK(resolved == Json({{"size", 5}, {"scale", 1.5}, {"mode", "fast"}, {"on", true}}));
}

TEST_CASE("registry errors name what is valid") {
  CHECK_THROWS_WITH(widgets().create("cube"), Catch::Contains("unknown widget 'cube'") && Catch::Contains("ball, box"));
  CHECK_THROWS_WITH(widgets().create("box", {{"sise", 2}}),
                    Catch::Contains("unknown parameter 'sise'") && Catch::Contains("size, scale, mode, on"));
  CHECK_THROWS_WITH(widgets().create("box", {{"size", 2.5}}), Catch::Contains("'size' must be int"));
  CHECK_THROWS_WITH(widgets().create("box", {{"size", "3"}}), Catch::Contains("'size' must be int"));
  CHECK_THROWS_WITH(widgets().create("box", {{"on", 1}}), Catch::Contains("'on' must be bool"));
  CHECK_THROWS_WITH(widgets().create("box", {{"size", 11}}), Catch::Contains("above its maximum"));
  CHECK_THROWS_WITH(widgets().create("box", {{"size", 0}}), Catch::Contains("below its minimum"));
  CHECK_THROWS_WITH(widgets().create("box", {{"mode", "medium"}}), Catch::Contains("not one of: fast, slow"));
  CHECK_THROWS_WITH(widgets().create("box", Json::array({1, 2})), Catch::Contains("must be a JSON object"));
  CHECK_THROWS_WITH(widgets().create("ball", {{"x", 1}}), Catch::Contains("has no parameters"));
  CHECK_THROWS_AS(widgets().add({"box", "dup", {}, nullptr}), Error);
}

TEST_CASE("malformed JSON text is a ConfigError naming the source") {
  CHECK_THROWS_WITH(parse_json_text("{\"a\": 1,", "params.json"), Catch::Contains("params.json: malformed JSON"));
  CHECK_THROWS_AS(read_json_file("/nonexistent/firebot.json"), DataError);
  // A number no double holds is the parser's out_of_range, not a parse_error
  // (tests/fuzz/corpus/*/regress-number-overflow.json): still a ConfigError.
  CHECK_THROWS_WITH(parse_json_text("{\"schema\": 1e400}", "run.json"), Catch::Contains("run.json: malformed JSON"));
}

TEST_CASE("schema_to_json lists type, default and range") {
  const Json schema = schema_to_json(widgets().entry("box").params);
  REQUIRE(schema.size() == 4);
  CHECK(schema[0]["name"] == "size");
  CHECK(schema[0]["type"] == "int");
  CHECK(schema[0]["default"] == 3);
  CHECK(schema[0]["max"] == 10.0);
  CHECK(schema[2]["choices"] == Json({"fast", "slow"}));
}

TEST_CASE("built-in plugins are registered (registration survives static linking)") {
  CHECK(Registry<Extractor>::instance().contains("fast"));
  CHECK(Registry<Descriptor>::instance().contains("orb"));
  CHECK(Registry<Matcher>::instance().contains("bruteforce"));
}

TEST_CASE("a built-in pipeline runs: FAST + ORB + cross-checked brute force, honouring the mask") {
  Frame frame;
  frame.img8 = cv::Mat(200, 200, CV_8UC1, cv::Scalar(40));
  // A grid of bright squares: four strong corners each.
  for (int y = 10; y < 190; y += 20)
    for (int x = 10; x < 190; x += 20) cv::rectangle(frame.img8, cv::Rect(x, y, 8, 8), cv::Scalar(220), cv::FILLED);
  // Faint noise makes the squares' descriptors differ, so matching the image
  // with itself has one right answer per keypoint.
  cv::Mat noise(200, 200, CV_8UC1);
  cv::RNG(3).fill(noise, cv::RNG::UNIFORM, 0, 24);
  frame.img8 += noise;
  // FAST finds no corners on perfectly sharp squares; a little blur, as any lens gives.
  cv::GaussianBlur(frame.img8, frame.img8, cv::Size(5, 5), 1.5);
  frame.mask = cv::Mat(200, 200, CV_8UC1, cv::Scalar(255));
  frame.mask.colRange(0, 100).setTo(0);  // left half unusable

  const auto extractor = Registry<Extractor>::instance().create("fast", {{"threshold", 20}});
  auto keypoints = extractor->detect(frame);
  REQUIRE(keypoints.size() > 50);
  for (const auto& kp : keypoints) CHECK(kp.pt.x >= 100.0f);

  const auto descriptor = Registry<Descriptor>::instance().create("orb", {{"patchSize", 31}});
  const cv::Mat descriptors = descriptor->compute(frame, keypoints);  // drops border keypoints
  FeatureSet left{&frame, keypoints, descriptors, descriptor->norm()};
  REQUIRE(left.descriptors.rows == static_cast<int>(left.keypoints.size()));
  const auto matcher = Registry<Matcher>::instance().create("bruteforce");
  const auto matches = matcher->match(left, left);  // an image matched with itself
  REQUIRE(!matches.empty());
  for (const auto& m : matches) {
    INFO("match " << m.queryIdx << " -> " << m.trainIdx);
    CHECK(m.queryIdx == m.trainIdx);  // each keypoint found itself, not a look-alike
    CHECK(m.distance == 0.0f);
  }
  // Cross-check with ties going to the lower index keeps one match per
  // distinct descriptor (any that still repeat match only their first copy).
  int distinct = 0;
  for (int i = 0; i < left.descriptors.rows; ++i) {
    bool first = true;
    for (int j = 0; j < i && first; ++j) first = cv::norm(left.descriptors.row(i), left.descriptors.row(j), cv::NORM_HAMMING) > 0;
    distinct += first;
  }
  INFO(left.descriptors.rows << " descriptors, " << distinct << " distinct");
  CHECK(static_cast<int>(matches.size()) == distinct);
}
