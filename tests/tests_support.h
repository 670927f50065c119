#pragma once
// Small helpers shared by the test executables.

#include <filesystem>
#include <string>

namespace firebot::testing {

// A fresh, empty directory under the system temp dir, removed on destruction.
class TempDir {
 public:
  explicit TempDir(const std::string& label = "firebot-test");
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

// Writes `text` to `file`, creating parent folders.
void write_text(const std::filesystem::path& file, const std::string& text);

}  // namespace firebot::testing
