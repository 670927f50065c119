#pragma once
// Versioned binary files with a checksum (vocabularies, saved maps):
//
//   magic (8 bytes) | payload ... | FNV-1a 64 of the payload (8 bytes)
//
// The writer builds the payload in memory and writes FILE.tmp, then renames
// it, so an interrupted save never leaves a half file under the real name.
// The reader loads the whole file, checks magic and checksum before any
// field is read, and bounds-checks every read: a truncated, foreign or
// corrupt file is a DataError naming the file, never a crash or a huge
// allocation. Numbers are stored in the machine's (little-endian) order.

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>
#include <type_traits>
#include <vector>

#include "core/error.h"

namespace firebot {

constexpr std::uint64_t kFnv1a64Offset = 0xcbf29ce484222325ULL;
// FNV-1a, 64 bit, continued from `hash`.
std::uint64_t fnv1a64(const void* data, std::size_t bytes, std::uint64_t hash = kFnv1a64Offset);

class BinaryWriter {
 public:
  // `magic` is exactly 8 characters.
  explicit BinaryWriter(const std::string& magic);
  template <typename T>
  void put(const T& value) {
    static_assert(std::is_trivially_copyable_v<T>);
    put_bytes(&value, sizeof value);
  }
  void put_bytes(const void* data, std::size_t bytes);
  void put_string(const std::string& text);  // u64 length + bytes
  std::size_t size() const { return buffer_.size(); }
  // Appends the checksum and writes FILE.tmp -> FILE; DataError on failure.
  void write(const std::filesystem::path& file);

 private:
  std::string buffer_;
};

class BinaryReader {
 public:
  // Reads `file`; DataError when it is missing, shorter than magic +
  // checksum, has another magic (`what` names the expected kind, e.g. "a
  // firebot vocabulary") or its checksum differs.
  BinaryReader(const std::filesystem::path& file, const std::string& magic, const std::string& what);
  template <typename T>
  T get(const char* field) {
    static_assert(std::is_trivially_copyable_v<T>);
    T value;
    std::memcpy(&value, take(sizeof value, field), sizeof value);
    return value;
  }
  const std::uint8_t* take(std::size_t bytes, const char* field);  // pointer into the file's bytes
  std::string get_string(const char* field);
  // Count of `element_bytes`-sized records still to come; DataError when
  // `count` of them would not fit in the rest of the file.
  void expect(std::uint64_t count, std::size_t element_bytes, const char* field) const;
  std::size_t remaining() const { return end_ - pos_; }
  const std::filesystem::path& file() const { return file_; }
  // DataError unless every payload byte was read.
  void finish() const;

 private:
  std::filesystem::path file_;
  std::vector<std::uint8_t> bytes_;
  std::size_t pos_ = 0, end_ = 0;
};

}  // namespace firebot
