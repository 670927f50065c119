#include "datasets/png_writer.h"

#include <zlib.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cstring>
#include <fstream>
#include <functional>
#include <queue>
#include <utility>

#include "core/error.h"

namespace firebot {
namespace {

constexpr int kLiterals = 257;  // bytes 0-255 and end-of-block (256)
constexpr int kEndOfBlock = 256;
constexpr int kMaxCodeBits = 15;       // deflate's limit for literal codes
constexpr int kMaxLengthCodeBits = 7;  // ... and for the code-length alphabet
constexpr std::size_t kStoredBlock = 65535;

// Huffman code lengths for `freq` of at most `max_bits`. Symbols with zero
// frequency get length 0. Deflate readers reject an incomplete code, so at
// least two symbols are always coded (a second one gets frequency 1). When
// the tree is too deep, the frequencies are halved (kept above zero) and the
// tree rebuilt: crude but always terminates (equal weights give a balanced
// tree) and costs almost nothing for the alphabets here.
std::vector<int> huffman_lengths(std::vector<std::uint64_t> freq, int max_bits) {
  const int n = static_cast<int>(freq.size());
  if (std::count_if(freq.begin(), freq.end(), [](std::uint64_t f) { return f > 0; }) < 2)
    for (int s = 0; s < n; ++s)
      if (freq[static_cast<std::size_t>(s)] == 0) {
        freq[static_cast<std::size_t>(s)] = 1;
        if (std::count_if(freq.begin(), freq.end(), [](std::uint64_t f) { return f > 0; }) >= 2) break;
      }
  for (;;) {
    // Leaves 0..n-1, inner nodes from n on; parent[] links each to its parent.
    std::vector<int> parent(static_cast<std::size_t>(2 * n), -1);
    using Item = std::pair<std::uint64_t, int>;  // (weight, node): ties broken by node, so the output is deterministic
    std::priority_queue<Item, std::vector<Item>, std::greater<>> queue;
    for (int s = 0; s < n; ++s)
      if (freq[static_cast<std::size_t>(s)] > 0) queue.emplace(freq[static_cast<std::size_t>(s)], s);
    int next = n;
    while (queue.size() > 1) {
      const Item a = queue.top();
      queue.pop();
      const Item b = queue.top();
      queue.pop();
      parent[static_cast<std::size_t>(a.second)] = parent[static_cast<std::size_t>(b.second)] = next;
      queue.emplace(a.first + b.first, next++);
    }
    std::vector<int> lengths(static_cast<std::size_t>(n), 0);
    int deepest = 0;
    for (int s = 0; s < n; ++s) {
      if (freq[static_cast<std::size_t>(s)] == 0) continue;
      int depth = 0;
      for (int node = s; parent[static_cast<std::size_t>(node)] >= 0; node = parent[static_cast<std::size_t>(node)])
        ++depth;
      lengths[static_cast<std::size_t>(s)] = depth;
      deepest = std::max(deepest, depth);
    }
    if (deepest <= max_bits) return lengths;
    for (std::uint64_t& f : freq)
      if (f > 0) f = (f + 1) / 2;
  }
}

// Canonical codes (RFC 1951 sec. 3.2.2), bit-reversed because deflate packs
// Huffman codes starting from their most significant bit into an LSB-first stream.
std::vector<std::uint32_t> canonical_codes(const std::vector<int>& lengths) {
  std::array<int, 16> count{};
  for (int l : lengths) ++count[static_cast<std::size_t>(l)];
  count[0] = 0;
  std::array<std::uint32_t, 16> next{};
  std::uint32_t code = 0;
  for (std::size_t bits = 1; bits < 16; ++bits) {
    code = (code + static_cast<std::uint32_t>(count[bits - 1])) << 1;
    next[bits] = code;
  }
  std::vector<std::uint32_t> codes(lengths.size(), 0);
  for (std::size_t s = 0; s < lengths.size(); ++s) {
    const int l = lengths[s];
    if (l == 0) continue;
    const std::uint32_t c = next[static_cast<std::size_t>(l)]++;
    std::uint32_t reversed = 0;
    for (int b = 0; b < l; ++b) reversed |= ((c >> b) & 1u) << (l - 1 - b);
    codes[s] = reversed;
  }
  return codes;
}

// LSB-first bit packing into a buffer sized in advance (with 8 bytes to
// spare). add() only collects bits; flush() stores the whole 64-bit buffer
// and keeps the bits of the last, incomplete byte, so that the hot loop has
// no branch: up to 3 literal codes (15 bits each) go between two flushes.
class BitWriter {
 public:
  explicit BitWriter(std::uint8_t* out) : out_(out) {}
  void add(std::uint32_t bits, int count) {
    buffer_ |= static_cast<std::uint64_t>(bits) << count_;
    count_ += count;
  }
  void flush() {
    if constexpr (std::endian::native == std::endian::little)
      std::memcpy(out_, &buffer_, sizeof buffer_);
    else
      for (int k = 0; k < 8; ++k) out_[k] = static_cast<std::uint8_t>(buffer_ >> (8 * k));
    const int bytes = count_ >> 3;  // at most 6 (count_ <= 52)
    out_ += bytes;
    buffer_ >>= 8 * bytes;
    count_ &= 7;
  }
  void put(std::uint32_t bits, int count) {
    add(bits, count);
    flush();
  }
  std::uint8_t* finish() {  // pads the last byte with zeros
    flush();
    if (count_ > 0) *out_++ = static_cast<std::uint8_t>(buffer_);
    return out_;
  }

 private:
  std::uint8_t* out_;
  std::uint64_t buffer_ = 0;
  int count_ = 0;
};

// PNG scanlines with the "Sub" filter (type 1) on every row: each byte minus
// the byte one pixel to its left; 16-bit samples are big-endian.
void filtered_scanlines(const cv::Mat& image, std::vector<std::uint8_t>& raw) {
  const bool wide = image.depth() == CV_16U;
  const std::size_t row_bytes = static_cast<std::size_t>(image.cols) * (wide ? 2 : 1) + 1;
  raw.resize(row_bytes * static_cast<std::size_t>(image.rows));
  for (int y = 0; y < image.rows; ++y) {
    std::uint8_t* d = &raw[row_bytes * static_cast<std::size_t>(y)];
    *d++ = 1;
    if (wide) {
      const auto* s = image.ptr<std::uint16_t>(y);
      std::uint16_t left = 0;
      for (int x = 0; x < image.cols; ++x) {
        const std::uint16_t v = s[x];
        *d++ = static_cast<std::uint8_t>((v >> 8) - (left >> 8));
        *d++ = static_cast<std::uint8_t>((v & 0xff) - (left & 0xff));
        left = v;
      }
    } else {
      const auto* s = image.ptr<std::uint8_t>(y);
      std::uint8_t left = 0;
      for (int x = 0; x < image.cols; ++x) {
        *d++ = static_cast<std::uint8_t>(s[x] - left);
        left = s[x];
      }
    }
  }
}

// A deflate stream of `data`, appended to `out`: one dynamic-Huffman block of
// literals, or stored blocks where that would be larger.
void deflate_literals(const std::vector<std::uint8_t>& data, std::vector<std::uint8_t>& out) {
  // Four histograms, summed: runs of one byte value would otherwise wait
  // on their own previous increment.
  std::array<std::array<std::uint32_t, 256>, 4> counts{};
  const std::size_t n = data.size();
  std::size_t k = 0;
  for (; k + 4 <= n; k += 4)
    for (std::size_t lane = 0; lane < 4; ++lane) ++counts[lane][data[k + lane]];
  for (; k < n; ++k) ++counts[0][data[k]];
  std::vector<std::uint64_t> freq(kLiterals, 0);
  for (std::size_t b = 0; b < 256; ++b)
    freq[b] = std::uint64_t{counts[0][b]} + counts[1][b] + counts[2][b] + counts[3][b];
  freq[kEndOfBlock] = 1;
  const std::vector<int> lit_len = huffman_lengths(freq, kMaxCodeBits);
  const std::vector<int> dist_len = {1, 1};  // unused, but a complete code is the safest choice for readers
  std::vector<int> all_len(lit_len);
  all_len.insert(all_len.end(), dist_len.begin(), dist_len.end());
  std::vector<std::uint64_t> len_freq(19, 0);
  for (int l : all_len) ++len_freq[static_cast<std::size_t>(l)];
  const std::vector<int> clen_len = huffman_lengths(len_freq, kMaxLengthCodeBits);

  std::uint64_t bits = 3 + 5 + 5 + 4 + 19 * 3;
  for (int l : all_len) bits += static_cast<std::uint64_t>(clen_len[static_cast<std::size_t>(l)]);
  for (int s = 0; s < kLiterals; ++s) bits += freq[static_cast<std::size_t>(s)] * lit_len[static_cast<std::size_t>(s)];
  const std::size_t blocks = std::max<std::size_t>(1, (data.size() + kStoredBlock - 1) / kStoredBlock);
  const std::size_t stored_bytes = data.size() + 5 * blocks;

  const std::size_t start = out.size();
  if ((bits + 7) / 8 >= stored_bytes) {
    out.reserve(start + stored_bytes);
    for (std::size_t b = 0; b < blocks; ++b) {
      const std::size_t begin = b * kStoredBlock, size = std::min(kStoredBlock, data.size() - begin);
      out.push_back(b + 1 == blocks ? 1 : 0);  // BFINAL, BTYPE 00, padded to the byte
      const auto len = static_cast<std::uint16_t>(size), nlen = static_cast<std::uint16_t>(~len);
      for (std::uint16_t v : {len, nlen}) {
        out.push_back(static_cast<std::uint8_t>(v & 0xff));
        out.push_back(static_cast<std::uint8_t>(v >> 8));
      }
      out.insert(out.end(), data.begin() + static_cast<std::ptrdiff_t>(begin),
                 data.begin() + static_cast<std::ptrdiff_t>(begin + size));
    }
    return;
  }
  out.resize(start + (bits + 7) / 8 + 8);  // + 8: the writer stores whole 64-bit words
  BitWriter w(out.data() + start);
  w.put(1, 1);                                                // BFINAL
  w.put(2, 2);                                                // BTYPE 10: dynamic Huffman codes
  w.put(kLiterals - 257, 5);                                  // HLIT
  w.put(static_cast<std::uint32_t>(dist_len.size() - 1), 5);  // HDIST
  w.put(19 - 4, 4);                                           // HCLEN: all 19 code-length codes follow
  static constexpr int kOrder[19] = {16, 17, 18, 0, 8, 7, 9, 6, 10, 5, 11, 4, 12, 3, 13, 2, 14, 1, 15};
  for (int s : kOrder) w.put(static_cast<std::uint32_t>(clen_len[static_cast<std::size_t>(s)]), 3);
  const std::vector<std::uint32_t> clen_code = canonical_codes(clen_len);
  for (int l : all_len) w.put(clen_code[static_cast<std::size_t>(l)], clen_len[static_cast<std::size_t>(l)]);
  const std::vector<std::uint32_t> lit_code = canonical_codes(lit_len);
  // One table lookup per byte: code in the low bits, length in the top byte.
  std::array<std::uint32_t, kLiterals> table{};
  for (int s = 0; s < kLiterals; ++s)
    table[static_cast<std::size_t>(s)] =
        lit_code[static_cast<std::size_t>(s)] | static_cast<std::uint32_t>(lit_len[static_cast<std::size_t>(s)]) << 24;
  auto add_literal = [&](std::uint8_t b) { w.add(table[b] & 0xffffff, static_cast<int>(table[b] >> 24)); };
  std::size_t i = 0;
  for (; i + 3 <= n; i += 3) {
    add_literal(data[i]);
    add_literal(data[i + 1]);
    add_literal(data[i + 2]);
    w.flush();
  }
  for (; i < n; ++i) {
    add_literal(data[i]);
    w.flush();
  }
  w.put(table[kEndOfBlock] & 0xffffff, static_cast<int>(table[kEndOfBlock] >> 24));
  out.resize(static_cast<std::size_t>(w.finish() - out.data()));
}

void put_be32(std::vector<std::uint8_t>& out, std::uint32_t v) {
  for (int k = 3; k >= 0; --k) out.push_back(static_cast<std::uint8_t>(v >> (8 * k)));
}

void put_chunk(std::vector<std::uint8_t>& out, const char type[4], const std::vector<std::uint8_t>& data) {
  put_be32(out, static_cast<std::uint32_t>(data.size()));
  const std::size_t type_at = out.size();
  out.insert(out.end(), type, type + 4);
  out.insert(out.end(), data.begin(), data.end());
  const uLong crc = crc32_z(0L, out.data() + type_at, 4 + data.size());
  put_be32(out, static_cast<std::uint32_t>(crc));
}

// Buffers reused from one image to the next: fresh ones cost page faults
// (a 640 x 512 16-bit image needs about 1.7 MB of them).
struct Scratch {
  std::vector<std::uint8_t> raw, body;
};

void encode_into(const cv::Mat& image, Scratch& scratch, std::vector<std::uint8_t>& png) {
  if (image.empty() || (image.type() != CV_8UC1 && image.type() != CV_16UC1))
    throw ConfigError("encode_png: need a non-empty CV_8UC1 or CV_16UC1 image, got " +
                      (image.empty() ? std::string("an empty image") : cv::typeToString(image.type())));
  filtered_scanlines(image, scratch.raw);
  std::vector<std::uint8_t>& zlib = scratch.body;
  zlib.assign({0x78, 0x01});  // zlib header: deflate, 32 KB window, "fastest" level (0x7801 % 31 == 0)
  deflate_literals(scratch.raw, zlib);
  put_be32(zlib, static_cast<std::uint32_t>(adler32_z(1L, scratch.raw.data(), scratch.raw.size())));

  png.assign({0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'});
  std::vector<std::uint8_t> header;
  put_be32(header, static_cast<std::uint32_t>(image.cols));
  put_be32(header, static_cast<std::uint32_t>(image.rows));
  header.push_back(image.depth() == CV_16U ? 16 : 8);  // bit depth
  header.insert(header.end(), {0, 0, 0, 0});           // greyscale, deflate, adaptive filtering, no interlace
  put_chunk(png, "IHDR", header);
  put_chunk(png, "IDAT", zlib);
  put_chunk(png, "IEND", {});
}

}  // namespace

std::vector<std::uint8_t> encode_png(const cv::Mat& image) {
  Scratch scratch;
  std::vector<std::uint8_t> png;
  encode_into(image, scratch, png);
  return png;
}

void write_png(const std::filesystem::path& file, const cv::Mat& image) {
  thread_local Scratch scratch;
  thread_local std::vector<std::uint8_t> bytes;
  encode_into(image, scratch, bytes);
  std::ofstream out(file, std::ios::binary);
  if (!out) throw DataError(file, "cannot open for writing");
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  out.close();
  if (!out) throw DataError(file, "cannot write image (disk full?)");
}

}  // namespace firebot
