#include "core/yaml_file.h"

#include <cctype>
#include <charconv>
#include <fstream>
#include <sstream>

#include "core/error.h"
#include "core/yaml_structure.h"

namespace firebot {
namespace fs = std::filesystem;
namespace {

// OpenCV parse errors only carry "(line): problem" inside e.msg; pull them out
// so the DataError points at the line in the user's file. (A hand-written scan:
// std::regex trips GCC's -Wmaybe-uninitialized under the sanitizer build.)
[[noreturn]] void rethrow_parse_error(const fs::path& path, const cv::Exception& e, int added_lines) {
  const std::string& msg = e.msg;
  for (std::size_t open = msg.find('('); open != std::string::npos; open = msg.find('(', open + 1)) {
    std::size_t end = open + 1;
    while (end < msg.size() && std::isdigit(static_cast<unsigned char>(msg[end]))) ++end;
    if (end == open + 1 || msg.compare(end, 3, "): ") != 0) continue;
    // The digits may be the user's own text that OpenCV quotes, too many for
    // a long (std::stol threw out_of_range; found by fuzz_calib_euroc).
    long number = 0;
    if (std::from_chars(msg.data() + open + 1, msg.data() + end, number).ec != std::errc()) continue;
    const long line = number - added_lines;
    std::string problem = msg.substr(end + 3);
    problem = problem.substr(0, problem.find_first_of("'\n"));
    if (line > 0) throw DataError(path, static_cast<std::size_t>(line), "malformed YAML: " + problem);
    break;
  }
  throw DataError(path, "malformed YAML: " + e.msg);
}

}  // namespace

// A missing file or a folder is the user's mistake, so it is a DataError
// naming the path (OpenCV would only say "cannot open").
void require_file(const fs::path& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw DataError(path, "file not found");
  if (fs::is_directory(path, ec)) throw DataError(path, "is a folder, expected a file");
}

std::string read_whole_file(const fs::path& path) {
  require_file(path);
  // One read of the file's size: a 24 MB map.ply through a stream copy into
  // a stringbuf took most of a second to assemble (the operator view).
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) throw DataError(path, "cannot be opened for reading");
  const std::streamoff size = in.tellg();
  if (size < 0) throw DataError(path, "cannot be read (no size)");
  std::string bytes(static_cast<std::size_t>(size), '\0');
  in.seekg(0);
  if (!in.read(bytes.data(), size)) throw DataError(path, "read error");
  return bytes;
}

YamlFile open_yaml_file(const fs::path& path, const std::function<std::string(std::string)>& prepare) {
  YamlFile doc{path, read_whole_file(path), {}};
  if (doc.text.rfind("\xEF\xBB\xBF", 0) == 0) doc.text.erase(0, 3);  // UTF-8 BOM
  if (prepare) doc.text = prepare(std::move(doc.text));
  // Before OpenCV's parser, which hangs on some malformed indentation.
  check_yaml_structure(doc.text, path);
  // OpenCV recognises YAML in memory only by a "%YAML" first line, which the
  // EuRoC, ROS and Kalibr files do not have.
  const bool has_header = doc.text.rfind("%YAML", 0) == 0;
  const std::string text = has_header ? doc.text : "%YAML:1.0\n" + doc.text;
  try {
    doc.storage.open(text, cv::FileStorage::READ | cv::FileStorage::MEMORY);
  } catch (const cv::Exception& e) {
    rethrow_parse_error(path, e, has_header ? 0 : 1);
  } catch (const std::exception& e) {
    // OpenCV's YAML parser lets standard exceptions out on some damaged
    // input (std::length_error from basic_string, found by
    // tests/fuzz/fuzz_calib_euroc): still the file's fault, not ours.
    throw DataError(path, std::string("malformed YAML: ") + e.what());
  }
  const cv::FileNode root = doc.storage.isOpened() ? doc.storage.root() : cv::FileNode();
  if (root.empty() || root.isNone()) throw DataError(path, "is empty, expected 'key: value' lines");
  if (!root.isMap()) throw DataError(path, "malformed YAML: expected 'key: value' lines");
  return doc;
}

}  // namespace firebot
