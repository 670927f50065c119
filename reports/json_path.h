#pragma once
// Reading a number at a path of keys in a JSON document that may lack it
// (run files, slam.json, eval.json written by other versions).

#include <initializer_list>
#include <nlohmann/json.hpp>
#include <optional>

namespace firebot::report {

// The number at `path` in `j`, or none (missing, null or not a number).
inline std::optional<double> number_at(const nlohmann::json& j, std::initializer_list<const char*> path) {
  const nlohmann::json* node = &j;
  for (const char* key : path) {
    if (!node->is_object() || !node->contains(key)) return std::nullopt;
    node = &node->at(key);
  }
  if (!node->is_number()) return std::nullopt;
  return node->get<double>();
}

}  // namespace firebot::report
