#pragma once
// A check of a YAML text's block structure, run before OpenCV's FileStorage
// parses it. OpenCV 4.6's YAML parser never returns on some malformed
// indentation (found by fuzzing; tests/fuzz/known_upstream/), so a damaged
// sensor.yaml or calibration file would hang every command that opens it.
// The check accepts the YAML that calibration files are written in (EuRoC,
// Kalibr, ROS camera_info, OpenCV FileStorage): "key: value" lines, block
// lists ("- item", also at the key's indentation as PyYAML writes them),
// flow lists and maps over several lines, quoted strings, tags, comments, a
// "%YAML" first line and "---". Anything else is a DataError naming the line.

#include <filesystem>
#include <string>

namespace firebot {

// DataError(path, line, problem) when `text` is not in that subset; line
// numbers count from 1 at the first line of `text`.
void check_yaml_structure(const std::string& text, const std::filesystem::path& path);

}  // namespace firebot
