#include "features/pipeline.h"

#include <set>

#include "core/error.h"
#include "core/fault_injection.h"
#include "core/registry.h"

namespace firebot {
namespace {

// A component object {"type": ..., "params": {...}}; anything else is a typo.
template <class T>
std::unique_ptr<T> make_component(const Json& spec, const char* key, const std::string& where, std::string& type) {
  const Json& c = spec[key];
  if (!c.is_object() || !c.contains("type") || !c["type"].is_string())
    throw ConfigError(where + ": \"" + key + "\" must be an object with a string \"type\"");
  for (const auto& [k, unused] : c.items())
    if (k != "type" && k != "params")
      throw ConfigError(where + ": unknown key \"" + k + "\" in \"" + key + "\" (valid: type, params)");
  type = c["type"].get<std::string>();
  const Json params = c.value("params", Json::object());
  try {
    return Registry<T>::instance().create(type, params);
  } catch (const ConfigError& e) {
    throw ConfigError(where + ": " + e.what());
  }
}

}  // namespace

Pipeline::Pipeline(const Json& spec, const std::string& where) {
  if (!spec.is_object()) throw ConfigError(where + ": a pipeline must be a JSON object");
  for (const auto& [k, unused] : spec.items())
    if (k != "name" && k != "extractor" && k != "descriptor" && k != "matcher")
      throw ConfigError(where + ": unknown key \"" + k + "\" (valid: name, extractor, descriptor, matcher)");
  if (!spec.contains("name") || !spec["name"].is_string() || spec["name"].get<std::string>().empty())
    throw ConfigError(where + ": a pipeline needs a non-empty string \"name\"");
  name_ = spec["name"].get<std::string>();
  const std::string here = where + " (pipeline \"" + name_ + "\")";
  if (!spec.contains("extractor")) throw ConfigError(here + ": no \"extractor\"");
  if (!spec.contains("matcher")) throw ConfigError(here + ": no \"matcher\"");
  extractor_ = make_component<Extractor>(spec, "extractor", here, extractor_type_);
  matcher_ = make_component<Matcher>(spec, "matcher", here, matcher_type_);
  const bool has_descriptor = spec.contains("descriptor") && !spec["descriptor"].is_null();
  if (has_descriptor) descriptor_ = make_component<Descriptor>(spec, "descriptor", here, descriptor_type_);
  if (!has_descriptor && !matcher_->tracks())
    throw ConfigError(here + ": matcher '" + matcher_type_ + "' compares descriptors, so a \"descriptor\" is needed");
  if (has_descriptor && matcher_->tracks())
    throw ConfigError(here + ": matcher '" + matcher_type_ + "' tracks without descriptors; remove \"descriptor\"");
}

FeatureSet Pipeline::features(const Frame& frame, const DetectOptions& options) const {
  faults::throw_if_armed(frame, extractor_type_);
  return detect_and_describe(*extractor_, descriptor_.get(), frame, options);
}

PairFeatures Pipeline::run(const Frame& left, const Frame& right) const {
  PairFeatures out;
  if (matcher_->tracks()) {
    FeatureSet l = features(left);
    out.matches = matcher_->track(l, right, out.right);
    out.left = std::move(l.keypoints);
    out.detected_left = out.left.size();
    out.detected_right = out.right.size();
    return out;
  }
  // Both detections, then both descriptions (each with its own image's
  // scratch): the order the benchmark has always timed. Interleaving them
  // gives the same features but, measured on SIFT, ~15 % more time in page
  // faults, as the allocator hands large pyramid buffers back and forth.
  faults::throw_if_armed(left, extractor_type_);
  DetectionScratch left_scratch, right_scratch;
  FeatureSet l{&left, extractor_->detect(left, {}, left_scratch), {}, descriptor_->norm()};
  FeatureSet r{&right, extractor_->detect(right, {}, right_scratch), {}, descriptor_->norm()};
  out.detected_left = l.keypoints.size();
  out.detected_right = r.keypoints.size();
  l.descriptors = descriptor_->compute(left, l.keypoints, nullptr, left_scratch);
  r.descriptors = descriptor_->compute(right, r.keypoints, nullptr, right_scratch);
  out.matches = matcher_->match(l, r);
  out.left = std::move(l.keypoints);
  out.right = std::move(r.keypoints);
  return out;
}

std::vector<std::unique_ptr<Pipeline>> load_pipelines(const Json& config, const std::string& where) {
  if (!config.is_object()) throw ConfigError(where + ": expected an object {\"schema\": ..., \"pipelines\": [...]}");
  for (const auto& [k, unused] : config.items())
    if (k != "schema" && k != "pipelines" && k != "description")
      throw ConfigError(where + ": unknown key \"" + k + "\" (valid: schema, pipelines, description)");
  if (config.contains("schema") && config["schema"] != "firebot.pipelines/1")
    throw ConfigError(where + ": schema is " + config["schema"].dump() + ", expected \"firebot.pipelines/1\"");
  if (!config.contains("pipelines") || !config["pipelines"].is_array() || config["pipelines"].empty())
    throw ConfigError(where + ": \"pipelines\" must be a non-empty array");
  std::vector<std::unique_ptr<Pipeline>> pipelines;
  std::set<std::string> names;
  for (std::size_t i = 0; i < config["pipelines"].size(); ++i) {
    auto p = std::make_unique<Pipeline>(config["pipelines"][i], where + " pipelines[" + std::to_string(i) + "]");
    if (!names.insert(p->name()).second) throw ConfigError(where + ": pipeline name \"" + p->name() + "\" is used twice");
    pipelines.push_back(std::move(p));
  }
  return pipelines;
}

std::vector<std::unique_ptr<Pipeline>> load_pipelines(const std::filesystem::path& config_file) {
  return load_pipelines(read_json_file(config_file), config_file.string());
}

}  // namespace firebot
