#pragma once
// OMG CDR (XCDR1), the encoding of ROS 2 messages in rosbag2: a 4-byte
// encapsulation header (byte 1: 0 = big-endian, 1 = little-endian), then the
// fields, each primitive aligned to its own size counted from the end of the
// header; strings are a uint32 length with the terminating NUL counted,
// sequences a uint32 count then the elements, fixed arrays the elements only.
// The reader is bounds-checked: a short or damaged message is a DataError
// naming the message, never a read past the buffer. The writer exists for
// the tests, which write their own bags.

#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace firebot {

class CdrReader {
 public:
  CdrReader(const std::uint8_t* data, std::size_t size, std::string where);

  std::uint8_t u8();
  std::uint32_t u32();
  std::int32_t i32();
  double f64();
  std::string string();
  // A sequence<uint8>: a view into the buffer (valid as long as it is).
  std::pair<const std::uint8_t*, std::size_t> bytes();
  std::vector<double> f64_sequence();
  void f64_array(double* out, std::size_t n);
  // A sequence's element count, checked against the bytes left.
  std::uint32_t sequence_length(std::size_t min_element_bytes);
  bool little_endian() const { return little_; }

 private:
  void align(std::size_t n);
  void need(std::size_t n) const;
  template <typename T>
  T primitive();

  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t pos_ = 4;  // after the encapsulation header
  bool little_ = true;
  std::string where_;
};

class CdrWriter {
 public:
  explicit CdrWriter(bool little_endian = true);
  void u8(std::uint8_t v);
  void u32(std::uint32_t v);
  void i32(std::int32_t v);
  void f64(double v);
  void string(const std::string& s);
  void bytes(const std::uint8_t* data, std::size_t n);
  void f64_sequence(const std::vector<double>& v);
  void f64_array(const double* v, std::size_t n);
  const std::vector<std::uint8_t>& buffer() const { return buffer_; }

 private:
  void align(std::size_t n);
  template <typename T>
  void primitive(T v);
  std::vector<std::uint8_t> buffer_;
  bool little_;
};

}  // namespace firebot
