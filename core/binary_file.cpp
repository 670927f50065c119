#include "core/binary_file.h"

#include <fstream>
#include <system_error>

namespace firebot {
namespace fs = std::filesystem;

std::uint64_t fnv1a64(const void* data, std::size_t bytes, std::uint64_t hash) {
  const auto* p = static_cast<const std::uint8_t*>(data);
  for (std::size_t i = 0; i < bytes; ++i) {
    hash ^= p[i];
    hash *= 0x100000001b3ULL;
  }
  return hash;
}

namespace {
constexpr std::size_t kMagicBytes = 8;
}

BinaryWriter::BinaryWriter(const std::string& magic) {
  if (magic.size() != kMagicBytes) throw Error("binary file magic must be 8 characters: '" + magic + "'");
  buffer_ = magic;
}

void BinaryWriter::put_bytes(const void* data, std::size_t bytes) {
  buffer_.append(static_cast<const char*>(data), bytes);
}

void BinaryWriter::put_string(const std::string& text) {
  put<std::uint64_t>(text.size());
  put_bytes(text.data(), text.size());
}

void BinaryWriter::write(const fs::path& file) {
  const std::uint64_t checksum = fnv1a64(buffer_.data() + kMagicBytes, buffer_.size() - kMagicBytes);
  const fs::path tmp = file.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw DataError(tmp, "cannot open for writing");
    out.write(buffer_.data(), static_cast<std::streamsize>(buffer_.size()));
    out.write(reinterpret_cast<const char*>(&checksum), sizeof checksum);
    out.flush();
    if (!out) throw DataError(tmp, "write failed (disk full?)");
  }
  std::error_code ec;
  fs::rename(tmp, file, ec);
  if (ec) throw DataError(file, "cannot replace with " + tmp.string() + ": " + ec.message());
}

BinaryReader::BinaryReader(const fs::path& file, const std::string& magic, const std::string& what)
    : file_(file) {
  std::error_code ec;
  if (!fs::is_regular_file(file, ec)) throw DataError(file, "no such file (expected " + what + ")");
  std::ifstream in(file, std::ios::binary);
  if (!in) throw DataError(file, "cannot open for reading");
  const auto size = fs::file_size(file, ec);
  if (ec) throw DataError(file, "cannot read its size: " + ec.message());
  if (size < kMagicBytes + sizeof(std::uint64_t))
    throw DataError(file, "only " + std::to_string(size) + " bytes: not " + what + " (cut short?)");
  bytes_.resize(size);
  in.read(reinterpret_cast<char*>(bytes_.data()), static_cast<std::streamsize>(size));
  if (!in) throw DataError(file, "read failed");
  if (std::memcmp(bytes_.data(), magic.data(), kMagicBytes) != 0) throw DataError(file, "not " + what + " (wrong magic bytes)");
  end_ = size - sizeof(std::uint64_t);
  std::uint64_t stored;
  std::memcpy(&stored, bytes_.data() + end_, sizeof stored);
  if (fnv1a64(bytes_.data() + kMagicBytes, end_ - kMagicBytes) != stored)
    throw DataError(file, "checksum mismatch: the file is corrupt or was cut short");
  pos_ = kMagicBytes;
}

const std::uint8_t* BinaryReader::take(std::size_t bytes, const char* field) {
  if (bytes > remaining())
    throw DataError(file_, std::string("cut short while reading ") + field + " (" + std::to_string(bytes) +
                               " bytes needed, " + std::to_string(remaining()) + " left)");
  const std::uint8_t* p = bytes_.data() + pos_;
  pos_ += bytes;
  return p;
}

std::string BinaryReader::get_string(const char* field) {
  const auto length = get<std::uint64_t>(field);
  expect(length, 1, field);
  const auto* p = take(static_cast<std::size_t>(length), field);
  return std::string(reinterpret_cast<const char*>(p), static_cast<std::size_t>(length));
}

void BinaryReader::expect(std::uint64_t count, std::size_t element_bytes, const char* field) const {
  if (element_bytes && count > remaining() / element_bytes)
    throw DataError(file_, std::string("corrupt: ") + field + " claims " + std::to_string(count) + " records of " +
                               std::to_string(element_bytes) + " bytes, only " + std::to_string(remaining()) +
                               " bytes left");
}

void BinaryReader::finish() const {
  if (remaining() != 0) throw DataError(file_, "corrupt: " + std::to_string(remaining()) + " unexpected bytes at the end");
}

}  // namespace firebot
