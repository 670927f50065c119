#include "reports/slam_run.h"

#include <fstream>
#include <sstream>

#include "core/error.h"

namespace firebot::report {
namespace fs = std::filesystem;
namespace {

Json read_json(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  if (!in) throw DataError(file, "cannot read");
  try {
    return Json::parse(text.str());
  } catch (const Json::exception& e) {  // also out_of_range: a number like 1e400 (tests/fuzz)
    throw DataError(file, std::string("not valid JSON (") + e.what() + ")");
  }
}

std::string read_text(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  if (!in) throw DataError(file, "cannot read");
  return text.str();
}

void require_schema(const Json& j, const fs::path& file, const char* schema) {
  if (!j.is_object()) throw DataError(file, "not a JSON object");
  if (!j.contains("schema")) throw DataError(file, "schema: missing (expected \"" + std::string(schema) + "\")");
  if (j.at("schema") != schema)
    throw DataError(file, "schema: " + j.at("schema").dump() + ", expected \"" + schema + "\"");
}

// Optional JSON beside slam.json: null when absent, checked when present.
Json optional_json(const fs::path& file, const char* schema) {
  std::error_code ec;
  if (!fs::is_regular_file(file, ec)) return nullptr;
  Json j = read_json(file);
  require_schema(j, file, schema);
  return j;
}

}  // namespace

bool is_slam_output(const fs::path& path) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) return fs::is_regular_file(path / "slam.json", ec);
  return path.filename() == "slam.json";
}

SlamRun load_slam_run(const fs::path& path) {
  std::error_code ec;
  SlamRun run;
  // A folder (or a path that is neither a folder nor a slam.json: named as the folder's slam.json in errors).
  const bool file = !fs::is_directory(path, ec) && path.filename() == "slam.json";
  run.dir = file ? path.parent_path() : path;
  run.slam_file = file ? path : path / "slam.json";
  if (run.dir.empty()) run.dir = ".";
  if (!fs::is_regular_file(run.slam_file, ec)) throw DataError(run.slam_file, "SLAM output not found");
  run.slam = read_json(run.slam_file);
  const Json& j = run.slam;
  require_schema(j, run.slam_file, kSlamRunSchema);
  if (!j.contains("completed") || !j.at("completed").is_boolean())
    throw DataError(run.slam_file, "completed: missing or not true/false");
  if (!j.contains("totals") || !j.at("totals").is_object())
    throw DataError(run.slam_file, "totals: missing or not an object");
  for (const char* key : {"frames", "tracked", "frozen", "lost", "maps", "keyframes", "map_points"}) {
    const Json& totals = j.at("totals");
    if (!totals.contains(key)) throw DataError(run.slam_file, std::string("totals.") + key + ": missing");
    if (!totals.at(key).is_number()) throw DataError(run.slam_file, std::string("totals.") + key + ": not a number");
  }
  if (j.contains("timing") && j.at("timing").is_object()) {
    run.timing = j.at("timing");
  } else if (fs::is_regular_file(run.dir / "timing.json", ec)) {
    run.timing = read_json(run.dir / "timing.json");
    if (!run.timing.is_object()) throw DataError(run.dir / "timing.json", "not a JSON object");
  }
  run.eval = optional_json(run.dir / "eval.json", "firebot.eval/1");
  run.eval_map = optional_json(run.dir / "eval_map.json", "firebot.eval_map/1");
  if (fs::is_regular_file(run.dir / "eval.svg", ec)) run.eval_svg = read_text(run.dir / "eval.svg");
  return run;
}

}  // namespace firebot::report
