#pragma once
// Shared by the fuzz targets (tests/fuzz/fuzz_*.cpp). Most readers take a
// path, so the input is written to a file in /dev/shm (else the temp folder)
// first. A firebot::Error is an expected outcome of bad input; anything else
// escaping (another std::exception, a crash, a sanitizer report, a hang) is a
// finding. Each target is built twice: with libFuzzer (FIREBOT_FUZZ=ON, clang)
// and with replay_main.cpp, which runs the checked-in corpus in any build.

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include "core/error.h"

namespace firebot::fuzz {

// A folder of its own per process, removed at exit; files in it are
// overwritten by each input.
inline const std::filesystem::path& scratch_dir() {
  static const std::filesystem::path dir = [] {
    std::error_code ec;
    std::filesystem::path base = "/dev/shm";
    if (!std::filesystem::is_directory(base, ec)) base = std::filesystem::temp_directory_path();
    std::filesystem::path d = base / ("firebot_fuzz_" + std::to_string(::getpid()));
    std::filesystem::create_directories(d, ec);
    return d;
  }();
  struct Cleanup {
    ~Cleanup() {
      std::error_code ec;
      std::filesystem::remove_all(dir, ec);
    }
  };
  static Cleanup cleanup;
  return dir;
}

inline std::filesystem::path write_input(const std::string& relative, const std::uint8_t* data, std::size_t size) {
  const std::filesystem::path path = scratch_dir() / relative;
  std::error_code ec;
  std::filesystem::create_directories(path.parent_path(), ec);
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  return path;
}

// Runs fn; a firebot::Error (bad input, reported to the user) is fine.
template <class F>
void expect_ok_or_error(F&& fn) {
  try {
    fn();
  } catch (const firebot::Error&) {
  }
}

}  // namespace firebot::fuzz
