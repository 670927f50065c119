#include "core/data_paths.h"

#include <cstdint>
#include <cstdio>
#include <fstream>
#include <system_error>

#include "core/error.h"

namespace firebot {
namespace fs = std::filesystem;

namespace {

// The running executable's folder; empty where /proc is not mounted.
fs::path executable_dir() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path() : exe.parent_path();
}

}  // namespace

std::vector<fs::path> data_roots() {
  std::vector<fs::path> roots;
  const fs::path exe_dir = executable_dir();
  if (!exe_dir.empty()) roots.push_back((exe_dir / ".." / "share" / "firebot").lexically_normal());
  roots.push_back(fs::path(FIREBOT_INSTALL_DATADIR));
  roots.push_back(fs::path(FIREBOT_SOURCE_DIR));
  return roots;
}

fs::path find_data_file(const fs::path& relative, const std::vector<fs::path>& roots) {
  std::string looked;
  for (const auto& root : roots) {
    const fs::path candidate = root / relative;
    std::error_code ec;
    if (fs::exists(candidate, ec)) return candidate;
    looked += (looked.empty() ? "" : ", ") + candidate.string();
  }
  throw DataError(relative, "shipped data file not found; looked in " + looked +
                                " (install with `cmake --install`, or run `firebot doctor`)");
}

fs::path find_data_file(const fs::path& relative) { return find_data_file(relative, data_roots()); }

std::string file_checksum(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw DataError(file, "cannot open");
  std::uint64_t h = 0xcbf29ce484222325ULL;
  char buffer[1 << 16];
  while (in.read(buffer, sizeof buffer) || in.gcount() > 0) {
    for (std::streamsize i = 0; i < in.gcount(); ++i) {
      h ^= static_cast<unsigned char>(buffer[i]);
      h *= 0x100000001b3ULL;
    }
  }
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(h));
  return std::string("fnv1a64:") + hex;
}

}  // namespace firebot
