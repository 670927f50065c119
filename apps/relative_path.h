#pragma once
// Paths in a sweep file or a SLAM run list are relative to that file's folder.

#include <filesystem>
#include <string>

namespace firebot::cli {

// `path` as written in a file in folder `base`: absolute as given, else under `base`.
inline std::filesystem::path path_beside(const std::filesystem::path& base, const std::string& path) {
  const std::filesystem::path p(path);
  return (p.is_absolute() ? p : base / p).lexically_normal();
}

}  // namespace firebot::cli
