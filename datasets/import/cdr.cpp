#include "datasets/import/cdr.h"

#include <algorithm>
#include <cstring>

#include "core/error.h"

namespace firebot {

namespace {

bool host_little_endian() {
  const std::uint16_t probe = 1;
  std::uint8_t first = 0;
  std::memcpy(&first, &probe, 1);
  return first == 1;
}

template <typename T>
void reverse_bytes(T& v) {
  auto* p = reinterpret_cast<std::uint8_t*>(&v);
  std::reverse(p, p + sizeof(T));
}

}  // namespace

CdrReader::CdrReader(const std::uint8_t* data, std::size_t size, std::string where)
    : data_(data), size_(size), where_(std::move(where)) {
  if (size_ < 4) throw DataError(where_, "CDR message of " + std::to_string(size_) + " bytes has no header");
  if (data_[0] != 0 || data_[1] > 1)
    throw DataError(where_, "CDR encapsulation " + std::to_string(data_[0]) + "," + std::to_string(data_[1]) +
                                " is not plain CDR (0,0 big-endian or 0,1 little-endian)");
  little_ = data_[1] == 1;
}

void CdrReader::need(std::size_t n) const {
  if (n > size_ - pos_)
    throw DataError(where_, "CDR message truncated: needs " + std::to_string(n) + " bytes at offset " +
                                std::to_string(pos_) + " of " + std::to_string(size_));
}

void CdrReader::align(std::size_t n) {
  const std::size_t offset = (pos_ - 4) % n;
  if (offset == 0) return;
  need(n - offset);
  pos_ += n - offset;
}

template <typename T>
T CdrReader::primitive() {
  align(sizeof(T));
  need(sizeof(T));
  T v;
  std::memcpy(&v, data_ + pos_, sizeof(T));
  pos_ += sizeof(T);
  if (little_ != host_little_endian()) reverse_bytes(v);
  return v;
}

std::uint8_t CdrReader::u8() { return primitive<std::uint8_t>(); }
std::uint32_t CdrReader::u32() { return primitive<std::uint32_t>(); }
std::int32_t CdrReader::i32() { return primitive<std::int32_t>(); }
double CdrReader::f64() { return primitive<double>(); }

std::uint32_t CdrReader::sequence_length(std::size_t min_element_bytes) {
  const std::uint32_t n = u32();
  if (min_element_bytes > 0 && n > (size_ - pos_) / min_element_bytes)
    throw DataError(where_, "CDR sequence of " + std::to_string(n) + " elements is longer than the " +
                                std::to_string(size_ - pos_) + " bytes left");
  return n;
}

std::string CdrReader::string() {
  const std::uint32_t n = sequence_length(1);
  if (n == 0) return {};  // some writers send 0 for an empty string
  need(n);
  std::string s(reinterpret_cast<const char*>(data_ + pos_), n - 1);  // without the NUL
  pos_ += n;
  return s;
}

std::pair<const std::uint8_t*, std::size_t> CdrReader::bytes() {
  const std::uint32_t n = sequence_length(1);
  need(n);
  const std::uint8_t* p = data_ + pos_;
  pos_ += n;
  return {p, n};
}

std::vector<double> CdrReader::f64_sequence() {
  const std::uint32_t n = sequence_length(8);
  std::vector<double> v(n);
  f64_array(v.data(), n);
  return v;
}

void CdrReader::f64_array(double* out, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) out[i] = f64();
}

CdrWriter::CdrWriter(bool little_endian) : buffer_{0, static_cast<std::uint8_t>(little_endian ? 1 : 0), 0, 0},
                                           little_(little_endian) {}

void CdrWriter::align(std::size_t n) {
  while ((buffer_.size() - 4) % n != 0) buffer_.push_back(0);
}

template <typename T>
void CdrWriter::primitive(T v) {
  align(sizeof(T));
  if (little_ != host_little_endian()) reverse_bytes(v);
  const auto* p = reinterpret_cast<const std::uint8_t*>(&v);
  buffer_.insert(buffer_.end(), p, p + sizeof(T));
}

void CdrWriter::u8(std::uint8_t v) { primitive(v); }
void CdrWriter::u32(std::uint32_t v) { primitive(v); }
void CdrWriter::i32(std::int32_t v) { primitive(v); }
void CdrWriter::f64(double v) { primitive(v); }

void CdrWriter::string(const std::string& s) {
  u32(static_cast<std::uint32_t>(s.size() + 1));
  buffer_.insert(buffer_.end(), s.begin(), s.end());
  buffer_.push_back(0);
}

void CdrWriter::bytes(const std::uint8_t* data, std::size_t n) {
  u32(static_cast<std::uint32_t>(n));
  buffer_.insert(buffer_.end(), data, data + n);
}

void CdrWriter::f64_sequence(const std::vector<double>& v) {
  u32(static_cast<std::uint32_t>(v.size()));
  f64_array(v.data(), v.size());
}

void CdrWriter::f64_array(const double* v, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) f64(v[i]);
}

}  // namespace firebot
