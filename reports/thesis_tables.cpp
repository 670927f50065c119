#include "reports/thesis_tables.h"

#include <fstream>
#include <sstream>

#include "core/error.h"

namespace firebot::report {
namespace {

const Json& field(const Json& parent, const char* key, const std::string& where, const std::filesystem::path& source) {
  if (!parent.is_object() || !parent.contains(key)) throw DataError(source, where + key + ": missing");
  return parent.at(key);
}

double number(const Json& parent, const char* key, const std::string& where, const std::filesystem::path& source) {
  const Json& v = field(parent, key, where, source);
  if (!v.is_number()) throw DataError(source, where + key + ": expected a number");
  return v.get<double>();
}

std::string text(const Json& parent, const char* key, const std::string& where, const std::filesystem::path& source) {
  const Json& v = field(parent, key, where, source);
  if (!v.is_string()) throw DataError(source, where + key + ": expected a string");
  return v.get<std::string>();
}

ThesisRow parse_row(const Json& j, const std::string& where, const std::filesystem::path& source) {
  ThesisRow row;
  row.pipeline = text(j, "pipeline", where, source);
  row.thesis_name = text(j, "thesis_name", where, source);
  const Json& cnn = field(j, "cnn", where, source);
  if (!cnn.is_boolean()) throw DataError(source, where + "cnn: expected true or false");
  row.cnn = cnn.get<bool>();
  row.fps = number(j, "fps", where, source);
  row.keypoints = number(j, "keypoints", where, source);
  row.match_rate = number(j, "match_rate", where, source);
  row.matches = number(j, "matches", where, source);
  row.recall = number(j, "recall", where, source);
  row.correct_matches = number(j, "correct_matches", where, source);
  row.efficiency = number(j, "efficiency", where, source);
  row.entropy = number(j, "entropy", where, source);
  return row;
}

}  // namespace

const ThesisRow* ThesisTable::find(const std::string& pipeline) const {
  for (const auto& row : rows)
    if (row.pipeline == pipeline) return &row;
  return nullptr;
}

const ThesisTable* ThesisTables::for_heat(const std::string& heat_level) const {
  for (const auto& table : tables)
    if (table.heat_level == heat_level) return &table;
  return nullptr;
}

ThesisTables parse_thesis_tables(const Json& json, const std::filesystem::path& source) {
  if (text(json, "schema", "", source) != kThesisTablesSchema)
    throw DataError(source, std::string("schema: expected \"") + kThesisTablesSchema + "\"");
  const Json& tables = field(json, "tables", "", source);
  if (!tables.is_array()) throw DataError(source, "tables: expected an array");
  ThesisTables out{source, {}};
  for (std::size_t t = 0; t < tables.size(); ++t) {
    const std::string where = "tables[" + std::to_string(t) + "].";
    ThesisTable table;
    table.table = static_cast<int>(number(tables[t], "table", where, source));
    table.dataset = text(tables[t], "dataset", where, source);
    table.heat_level = text(tables[t], "heat_level", where, source);
    const Json& rows = field(tables[t], "rows", where, source);
    if (!rows.is_array()) throw DataError(source, where + "rows: expected an array");
    for (std::size_t r = 0; r < rows.size(); ++r)
      table.rows.push_back(parse_row(rows[r], where + "rows[" + std::to_string(r) + "].", source));
    out.tables.push_back(std::move(table));
  }
  return out;
}

ThesisTables load_thesis_tables(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw DataError(path, "thesis tables not found");
  std::stringstream content;
  content << in.rdbuf();
  Json json;
  try {
    json = Json::parse(content.str());
  } catch (const Json::exception& e) {  // also out_of_range: a number like 1e400 (tests/fuzz)
    throw DataError(path, std::string("not valid JSON (") + e.what() + ")");
  }
  return parse_thesis_tables(json, path);
}

}  // namespace firebot::report
