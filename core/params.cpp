#include "core/params.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/error.h"

namespace firebot {
namespace {

std::string valid_names(const ParamSchema& schema) {
  if (schema.empty()) return "(this has no parameters)";
  std::string names;
  for (const auto& spec : schema) names += (names.empty() ? "" : ", ") + spec.name;
  return names;
}

// JSON integers may arrive as 5.0; accept those for integer parameters.
bool is_integral(const Json& value) {
  if (value.is_number_integer()) return true;
  if (!value.is_number_float()) return false;
  const double v = value.get<double>();
  return std::isfinite(v) && std::floor(v) == v && std::abs(v) < 9.0e15;
}

bool type_matches(const Json& default_value, const Json& value) {
  if (default_value.is_boolean()) return value.is_boolean();
  if (default_value.is_number_integer()) return is_integral(value);
  if (default_value.is_number()) return value.is_number();
  if (default_value.is_string()) return value.is_string();
  if (default_value.is_array()) return value.is_array();
  if (default_value.is_object()) return value.is_object();
  return true;  // a null default accepts anything
}

// Normalises an accepted value to the parameter's type (5.0 -> 5 for ints).
Json normalise(const Json& default_value, const Json& value) {
  if (default_value.is_number_integer() && value.is_number_float()) return Json(static_cast<long long>(value.get<double>()));
  return value;
}

void check_range(const ParamSpec& spec, const Json& value, const std::string& context) {
  if (value.is_number()) {
    const double v = value.get<double>();
    if (!std::isfinite(v)) throw ConfigError(context + ": parameter '" + spec.name + "' must be finite");
    if (spec.min && v < *spec.min)
      throw ConfigError(context + ": parameter '" + spec.name + "' = " + value.dump() + " is below its minimum " +
                        Json(*spec.min).dump());
    if (spec.max && v > *spec.max)
      throw ConfigError(context + ": parameter '" + spec.name + "' = " + value.dump() + " is above its maximum " +
                        Json(*spec.max).dump());
  }
  if (value.is_string() && !spec.choices.empty()) {
    for (const auto& choice : spec.choices)
      if (value.get<std::string>() == choice) return;
    std::string list;
    for (const auto& choice : spec.choices) list += (list.empty() ? "" : ", ") + choice;
    throw ConfigError(context + ": parameter '" + spec.name + "' = " + value.dump() + " is not one of: " + list);
  }
}

}  // namespace

std::string param_type_name(const Json& default_value) {
  if (default_value.is_boolean()) return "bool";
  if (default_value.is_number_integer()) return "int";
  if (default_value.is_number()) return "number";
  if (default_value.is_string()) return "string";
  if (default_value.is_array()) return "array";
  if (default_value.is_object()) return "object";
  return "any";
}

Json resolve_params(const ParamSchema& schema, const Json& given, const std::string& context) {
  if (!given.is_null() && !given.is_object())
    throw ConfigError(context + ": parameters must be a JSON object, got " + std::string(given.type_name()));
  Json resolved = Json::object();
  for (const auto& spec : schema) resolved[spec.name] = spec.default_value;
  if (given.is_null()) return resolved;
  // Not a structured binding: clang before 16 (the fuzz build's clang-14)
  // cannot capture one in the lambda below.
  for (const auto& item : given.items()) {
    const std::string& name = item.key();
    const Json& value = item.value();
    const auto spec = std::find_if(schema.begin(), schema.end(), [&](const ParamSpec& s) { return s.name == name; });
    if (spec == schema.end())
      throw ConfigError(context + ": unknown parameter '" + name + "'; valid parameters: " + valid_names(schema));
    if (!type_matches(spec->default_value, value))
      throw ConfigError(context + ": parameter '" + name + "' must be " + param_type_name(spec->default_value) +
                        ", got " + value.dump());
    check_range(*spec, value, context);
    resolved[name] = normalise(spec->default_value, value);
  }
  return resolved;
}

Json schema_to_json(const ParamSchema& schema) {
  Json out = Json::array();
  for (const auto& spec : schema) {
    Json entry = {{"name", spec.name},
                  {"type", param_type_name(spec.default_value)},
                  {"default", spec.default_value},
                  {"help", spec.help}};
    if (spec.min) entry["min"] = *spec.min;
    if (spec.max) entry["max"] = *spec.max;
    if (!spec.choices.empty()) entry["choices"] = spec.choices;
    out.push_back(entry);
  }
  return out;
}

Json parse_json_text(const std::string& text, const std::string& source) {
  try {
    return Json::parse(text);
  } catch (const Json::exception& e) {
    // Not only parse_error: a number too large for a double (1e400) is an
    // out_of_range from the parser (found by tests/fuzz/fuzz_baseline), and
    // must be a bad config, not an internal error.
    throw ConfigError(source + ": malformed JSON: " + e.what());
  }
}

Json read_json_file(const std::string& path) {
  if (!std::filesystem::exists(path)) throw DataError(path, "file not found");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw DataError(path, "cannot open for reading");
  std::stringstream text;
  text << in.rdbuf();
  return parse_json_text(text.str(), path);
}

const Json& schema_default(const ParamSchema& schema, const std::string& name) {
  for (const ParamSpec& spec : schema)
    if (spec.name == name) return spec.default_value;
  throw std::logic_error("no parameter '" + name + "' in the schema");
}

}  // namespace firebot
