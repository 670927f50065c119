// configs/thesis.json: one pipeline per combination of the thesis's tables
// 10-12 (sec. 5.4; the CNN rows with our 32 px models, both descriptor sizes),
// with the settings of sec. 4.4.1 as parameters. Checked here: the exact row
// list, unique names, the exact set of plugin types used, the shape of each
// pipeline, and that every registered plugin accepts its parameters. Types not
// registered in this build yet are skipped with a WARN naming them.

#include <catch2/catch.hpp>
#include <set>
#include <string>

#include "features/features.h"
#include "core/params.h"
#include "core/registry.h"

using namespace firebot;

namespace {

const std::string kConfigPath = FIREBOT_SOURCE_DIR "/configs/thesis.json";

Json thesis_pipelines() {
  const Json config = read_json_file(kConfigPath);
  REQUIRE(config.is_object());
  REQUIRE(config.value("schema", "") == "firebot.pipelines/1");
  REQUIRE(config.contains("pipelines"));
  REQUIRE(config["pipelines"].is_array());
  return config["pipelines"];
}

// Rows of tables 10-12 (union over the three datasets; the thesis ran CNN (64, 256)).
// ORB-SURF and Harris-Laplace-BRIEF appear in table 10 only.
const std::set<std::string> kThesisRows = {
    "SIFT",       "SURF",       "SURF-BRIEF", "SURF-FREAK", "SURF-BRISK",
    "SURF-ORB",   "ORB-SURF",   "ORB-BRIEF",  "ORB-FREAK",  "ORB-BRISK",
    "ORB",        "FAST-BRIEF", "Harris-Laplace-BRIEF",     "GFTT-SURF",
    "GFTT-BRIEF", "GFTT-FREAK", "GFTT-BRISK", "GFTT-ORB",   "Gradient-based (8-bit)",
    "Gradient-based (16-bit)", "SURF-CNN-128", "SURF-CNN-256", "ORB-CNN-128",
    "ORB-CNN-256"};

// Checks one component ("extractor", "descriptor", "matcher") against its
// registry: params must resolve when the type is registered; otherwise a WARN names it.
template <class T>
void check_component(const std::string& pipeline, const Json& component) {
  REQUIRE(component.is_object());
  REQUIRE(component.contains("type"));
  REQUIRE(component["type"].is_string());
  const std::string type = component["type"].get<std::string>();
  const Json params = component.value("params", Json::object());
  CHECK(params.is_object());
  const auto& registry = Registry<T>::instance();
  if (!registry.contains(type)) {
    WARN(pipeline << ": " << T::kind << " '" << type << "' is not registered in this build yet: not checked");
    return;
  }
  INFO(pipeline << ": " << T::kind << " '" << type << "' params " << params.dump());
  // resolve only: creating some plugins reads data files (patterns) that are
  // the business of their own tests.
  CHECK_NOTHROW(registry.resolve(type, params));
}

std::string type_of(const Json& pipeline, const char* component) {
  return pipeline.contains(component) ? pipeline[component]["type"].get<std::string>() : std::string();
}

}  // namespace

TEST_CASE("thesis config lists exactly the rows of tables 10-12 with unique names", "[thesis_config]") {
  const Json pipelines = thesis_pipelines();
  std::set<std::string> names;
  for (const auto& pipeline : pipelines) {
    REQUIRE(pipeline.contains("name"));
    const std::string name = pipeline["name"].get<std::string>();
    INFO("pipeline " << name);
    CHECK(names.insert(name).second);  // unique
  }
  CHECK(pipelines.size() == kThesisRows.size());
  CHECK(names == kThesisRows);
}

TEST_CASE("thesis config uses exactly the agreed plugin type names", "[thesis_config]") {
  std::set<std::string> extractors, descriptors, matchers;
  for (const auto& pipeline : thesis_pipelines()) {
    extractors.insert(type_of(pipeline, "extractor"));
    if (pipeline.contains("descriptor")) descriptors.insert(type_of(pipeline, "descriptor"));
    matchers.insert(type_of(pipeline, "matcher"));
  }
  CHECK(extractors ==
        std::set<std::string>{"sift", "surf", "orb", "fast", "gftt", "harris_laplace", "gradient8", "gradient16"});
  CHECK(descriptors == std::set<std::string>{"sift", "surf", "orb", "brief", "brisk", "freak", "cnn"});
  CHECK(matchers == std::set<std::string>{"bruteforce", "ncc"});
}

TEST_CASE("thesis pipelines have the shape of the benchmark protocol", "[thesis_config]") {
  for (const auto& pipeline : thesis_pipelines()) {
    const std::string name = pipeline["name"].get<std::string>();
    INFO("pipeline " << name);
    REQUIRE(pipeline.contains("extractor"));
    REQUIRE(pipeline.contains("matcher"));
    const std::string extractor = type_of(pipeline, "extractor");
    if (extractor == "gradient8" || extractor == "gradient16") {
      // sec. 4.2: the gradient method tracks templates, it has no descriptor.
      CHECK_FALSE(pipeline.contains("descriptor"));
      CHECK(type_of(pipeline, "matcher") == "ncc");
      continue;
    }
    REQUIRE(pipeline.contains("descriptor"));
    // sec. 4.4.2: brute force with cross-check for every descriptor.
    CHECK(type_of(pipeline, "matcher") == "bruteforce");
    CHECK(pipeline["matcher"]["params"] == Json{{"crossCheck", true}});
    // Single-method rows use one method for both steps.
    if (name == "SIFT" || name == "SURF" || name == "ORB") CHECK(type_of(pipeline, "descriptor") == extractor);
  }
}

TEST_CASE("thesis config carries the sec. 4.4.1 settings", "[thesis_config]") {
  // Spot checks on values typed by hand from the thesis.
  for (const auto& pipeline : thesis_pipelines()) {
    const std::string name = pipeline["name"].get<std::string>();
    const Json& x = pipeline["extractor"]["params"];
    INFO("pipeline " << name);
    const std::string extractor = type_of(pipeline, "extractor");
    if (extractor == "sift") {
      CHECK(x["nFeatures"] == 2500);
      CHECK(x["contrastThreshold"].get<double>() == Approx(0.01));
      CHECK(x["edgeThreshold"].get<double>() == Approx(3.0));
      CHECK(x["sigma"].get<double>() == Approx(0.5));
    } else if (extractor == "orb") {
      CHECK(x["nFeatures"] == 1500);
      CHECK(x["scaleFactor"].get<double>() == Approx(1.3));
      CHECK(x["edgeThreshold"] == 1);
      CHECK(x["WTA_K"] == 4);
      CHECK(x["scoreType"] == "FAST");
      CHECK(x["fastThreshold"] == 2);
    } else if (extractor == "gftt") {
      CHECK(x["maxCorners"] == 1500);
      CHECK(x["qualityLevel"].get<double>() == Approx(0.0005));
      CHECK(x["minDistance"].get<double>() == Approx(0.25));
      CHECK(x["blockSize"] == 3);
    } else if (extractor == "surf") {
      CHECK(x["hessianThreshold"].get<double>() == Approx(5.0));
      CHECK(x["nOctaves"] == 4);
    } else if (extractor == "gradient8") {
      CHECK(x["globalOffset"].get<double>() == Approx(15.0));
    } else if (extractor == "gradient16") {
      CHECK(x["globalOffset"].get<double>() == Approx(1000.0));
    }
    if (type_of(pipeline, "descriptor") == "brisk") {
      const Json& d = pipeline["descriptor"]["params"];
      CHECK(d["threshold"] == 1);
      CHECK(d["octaves"] == 3);
      CHECK(d["patternScale"].get<double>() == Approx(1.0));
    }
  }
}

TEST_CASE("every registered plugin accepts its thesis parameters", "[thesis_config]") {
  for (const auto& pipeline : thesis_pipelines()) {
    const std::string name = pipeline["name"].get<std::string>();
    check_component<Extractor>(name, pipeline["extractor"]);
    if (pipeline.contains("descriptor")) check_component<Descriptor>(name, pipeline["descriptor"]);
    check_component<Matcher>(name, pipeline["matcher"]);
  }
}

TEST_CASE("this wrapper set's plugins are registered", "[thesis_config]") {
  // The OpenCV wrappers live in this change, so they must be present now.
  for (const char* name : {"sift", "orb", "gftt", "brisk", "fast"}) CHECK(Registry<Extractor>::instance().contains(name));
  for (const char* name : {"sift", "orb", "brisk"}) CHECK(Registry<Descriptor>::instance().contains(name));
  CHECK(Registry<Matcher>::instance().contains("bruteforce"));
}
