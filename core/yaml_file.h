#pragma once
// YAML files read with OpenCV's FileStorage, for every calibration reader
// (EuRoC, ROS camera_info, Kalibr): missing files, folders, a UTF-8
// byte-order mark, the missing "%YAML" first line that OpenCV needs to know
// the text is YAML, and OpenCV's parse errors (cv::Exception, and the
// standard exceptions its parser lets out on damaged input) all become a
// DataError naming the file and, where OpenCV says it, the line.

#include <filesystem>
#include <functional>
#include <opencv2/core.hpp>
#include <string>

namespace firebot {

// DataError when `path` does not exist or is a folder.
void require_file(const std::filesystem::path& path);
// The whole file as bytes (require_file first).
std::string read_whole_file(const std::filesystem::path& path);

struct YamlFile {
  std::filesystem::path path;
  std::string text;  // as parsed: without the BOM, after `prepare`, without the added "%YAML" line
  cv::FileStorage storage;
};

// Opens `path` as YAML. `prepare` may rewrite the text before it is parsed
// (e.g. the indentation of block lists that PyYAML writes and OpenCV does
// not read) but must keep its lines, so that errors name the user's line.
// DataError when the file is empty or its top level is not a map.
YamlFile open_yaml_file(const std::filesystem::path& path,
                        const std::function<std::string(std::string)>& prepare = {});

}  // namespace firebot
