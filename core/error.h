#pragma once
// Typed errors for everything a user can get wrong. Library code never calls
// exit() or abort(): it throws one of these, and the CLI prints "error: <what>"
// and exits non-zero. Each message names the file (or parameter) and the
// problem, so the user can act on it without reading the code.

#include <filesystem>
#include <stdexcept>
#include <string>

namespace firebot {

// Base of all Firebot errors.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A bad configuration: malformed JSON, unknown plugin, unknown or ill-typed
// parameter, a value out of its range.
class ConfigError : public Error {
 public:
  using Error::Error;
};

// A bad input file or folder: missing, unreadable, corrupt, inconsistent with
// the rest of the sequence. The message starts with the path.
class DataError : public Error {
 public:
  DataError(const std::filesystem::path& path, const std::string& problem)
      : Error(path.string() + ": " + problem), path_(path) {}
  // With a 1-based line number, for text files (CSV, YAML).
  DataError(const std::filesystem::path& path, std::size_t line, const std::string& problem)
      : Error(path.string() + ":" + std::to_string(line) + ": " + problem), path_(path) {}
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

// Calibration values that cannot describe a real camera (NaN, zero focal
// length, a non-rotation R, sizes that do not match the images).
class CalibrationError : public Error {
 public:
  using Error::Error;
};

}  // namespace firebot
