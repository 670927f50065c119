#pragma once
// Declared, validated JSON parameters.
//
// Every configurable piece (a plugin, the AGC, ...) declares its parameters as
// a ParamSchema: name, default, help, optional range. resolve_params() checks a
// user's JSON object against it and returns the complete parameter object with
// defaults filled in, so the effective configuration can be recorded next to
// every result. The JSON type of the default is the parameter's type.

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

namespace firebot {

using Json = nlohmann::json;

struct ParamSpec {
  std::string name;
  Json default_value;               // bool, integer, number, string, array or object
  std::string help;
  std::optional<double> min = {};   // inclusive bounds for numbers
  std::optional<double> max = {};
  std::vector<std::string> choices = {};  // allowed values for strings (empty = any)
};

using ParamSchema = std::vector<ParamSpec>;

// Returns `given` merged over the defaults. Throws ConfigError, prefixed with
// `context` (e.g. "extractor 'orb'"), when `given` is not an object (null is
// taken as {}), names a parameter that the schema does not have (the message
// lists the valid names), has a value of the wrong type, or is out of range.
Json resolve_params(const ParamSchema& schema, const Json& given, const std::string& context);

// The default of parameter `name` (std::logic_error when the schema has none:
// a typo in our own code). Lets a C++ struct take its member defaults from
// the schema, so the schema stays the one place they are written.
const Json& schema_default(const ParamSchema& schema, const std::string& name);

// A human-readable name of the parameter's type: "bool", "int", "number", ...
std::string param_type_name(const Json& default_value);

// Schema as JSON: [{"name", "type", "default", "help", "min", "max", "choices"}].
Json schema_to_json(const ParamSchema& schema);

// Parses JSON text; ConfigError naming `source` (a file path or "--params")
// and the parse position when it is malformed.
Json parse_json_text(const std::string& text, const std::string& source);

// Reads and parses a JSON file; DataError when missing/unreadable, ConfigError
// when malformed.
Json read_json_file(const std::string& path);

}  // namespace firebot
