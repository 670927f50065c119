#include "slam/map_file.h"

#include "core/binary_file.h"

#include <nlohmann/json.hpp>

#include <bit>
#include <cstring>
#include <fstream>
#include <set>
#include <string_view>
#include <type_traits>
#include <vector>

#include "core/error.h"

namespace firebot::slam {

namespace fs = std::filesystem;

// Numbers are written as their bytes in memory: on a little-endian machine
// that is the file's byte order, with no swapping to get wrong.
static_assert(std::endian::native == std::endian::little, "map files are written on little-endian machines only");

namespace {

constexpr char kMagic[5] = {'F', 'B', 'M', 'A', 'P'};
constexpr std::size_t kMagicSize = sizeof(kMagic);
constexpr std::size_t kPrefixSize = kMagicSize + 4 + 8;  // magic, version, header length
constexpr std::size_t kChecksumSize = 8;

// ---- writing ----------------------------------------------------------------------

class ByteWriter {
 public:
  template <typename T>
  void put(T value) {
    static_assert(std::is_arithmetic_v<T>);
    put_bytes(&value, sizeof(T));
  }
  void put_bytes(const void* data, std::size_t size) { bytes_.append(static_cast<const char*>(data), size); }
  void put_count(std::size_t n) { put(static_cast<std::uint64_t>(n)); }
  template <typename T>
  void put_vector(const std::vector<T>& values) {
    put_count(values.size());
    for (const T& v : values) put(v);
  }
  std::string& bytes() { return bytes_; }

 private:
  std::string bytes_;
};

// Any 2-D matrix: type, rows, cols, then the rows' bytes (binary CV_8U and
// float CV_32F descriptors alike).
void write_mat(ByteWriter& out, const cv::Mat& mat, const fs::path& file, const std::string& what) {
  if (mat.dims > 2) throw DataError(file, what + " is not a 2-D matrix; cannot save it");
  out.put(static_cast<std::int32_t>(mat.type()));
  out.put(static_cast<std::int32_t>(mat.rows));
  out.put(static_cast<std::int32_t>(mat.cols));
  const std::size_t row_bytes = static_cast<std::size_t>(mat.cols) * mat.elemSize();
  for (int r = 0; r < mat.rows; ++r) out.put_bytes(mat.ptr(r), row_bytes);
}

void write_pose(ByteWriter& out, const Pose& T) {
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) out.put(T.matrix()(r, c));
}

void write_features(ByteWriter& out, const FrameFeatures& f, const fs::path& file, const std::string& what) {
  out.put(static_cast<std::int64_t>(f.t_ns));
  out.put(static_cast<std::uint64_t>(f.index));
  out.put_count(f.keypoints.size());
  for (const cv::KeyPoint& k : f.keypoints) {
    out.put(k.pt.x);
    out.put(k.pt.y);
    out.put(k.size);
    out.put(k.angle);
    out.put(k.response);
    out.put(static_cast<std::int32_t>(k.octave));
    out.put(static_cast<std::int32_t>(k.class_id));
  }
  write_mat(out, f.descriptors, file, what + "'s descriptors");
  out.put(static_cast<std::uint8_t>(f.norm == DescriptorNorm::Hamming ? 0 : 1));
  std::vector<std::int32_t> levels(f.levels.begin(), f.levels.end());
  out.put_vector(levels);
  out.put_vector(f.right_u);
  out.put_vector(f.depth);
  out.put_vector(f.intensity);
}

void write_keyframe(ByteWriter& out, const KeyFrame& k, const fs::path& file) {
  out.put(k.id);
  out.put(static_cast<std::uint8_t>(k.bad));
  write_pose(out, k.T_cw);
  write_features(out, k.features, file, "keyframe " + std::to_string(k.id));
  out.put_vector(k.points);
}

void write_point(ByteWriter& out, const MapPoint& p, const fs::path& file) {
  out.put(p.id);
  for (int i = 0; i < 3; ++i) out.put(p.position[i]);
  write_mat(out, p.descriptor, file, "map point " + std::to_string(p.id) + "'s descriptor");
  out.put_count(p.observations.size());
  for (const auto& [keyframe, keypoint] : p.observations) {
    out.put(keyframe);
    out.put(static_cast<std::int32_t>(keypoint));
  }
  out.put(p.reference_keyframe);
  out.put(static_cast<std::int32_t>(p.reference_level));
  out.put(p.reference_depth);
  out.put(p.intensity);
  out.put(static_cast<std::int32_t>(p.visible));
  out.put(static_cast<std::int32_t>(p.found));
  out.put(p.first_keyframe);
  out.put(static_cast<std::uint8_t>(p.bad));
}

std::string header_text(const Atlas& atlas, const MapFileHeader& header) {
  std::uint64_t keyframes = 0, points = 0;
  for (const auto& map : atlas.maps()) {
    keyframes += map->keyframes().size();
    points += map->points().size();
  }
  const nlohmann::json json = {{"pipeline_name", header.pipeline_name},
                               {"pipeline_hash", header.pipeline_hash},
                               {"vocabulary_hash", header.vocabulary_hash},
                               {"maps", atlas.maps().size()},
                               {"keyframes", keyframes},
                               {"points", points}};
  return json.dump(1);
}

void write_payload(ByteWriter& out, const Atlas& atlas, const fs::path& file) {
  out.put(atlas.last_id());
  out.put_count(atlas.maps().size());
  for (const auto& map : atlas.maps()) {
    out.put(static_cast<std::int32_t>(map->id()));
    out.put_count(map->keyframes().size());
    for (const auto& [id, keyframe] : map->keyframes()) write_keyframe(out, keyframe, file);
    out.put_count(map->points().size());
    for (const auto& [id, point] : map->points()) write_point(out, point, file);
  }
}

void write_file(const fs::path& file, const std::string& bytes) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  if (!out) throw DataError(file, "cannot open for writing");
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.close();
  if (!out) throw DataError(file, "write error (disk full?)");
}

// ---- reading ----------------------------------------------------------------------

// Reads from a byte range, every read checked against its end, so a
// truncated or corrupt file is a DataError, never a read past the buffer or
// an allocation the file cannot back.
class ByteReader {
 public:
  ByteReader(const fs::path& file, const char* data, std::size_t size) : file_(file), data_(data), size_(size) {}

  // `what` names the field for the message; it is only formatted on failure.
  template <typename T>
  T get(std::string_view what) {
    static_assert(std::is_arithmetic_v<T>);
    T value;
    get_bytes(&value, sizeof(T), what);
    return value;
  }
  void get_bytes(void* out, std::size_t n, std::string_view what) {
    if (n > left())
      fail(std::string(what) + ": needs " + std::to_string(n) + " bytes, " + std::to_string(left()) + " left");
    std::memcpy(out, data_ + pos_, n);
    pos_ += n;
  }
  // A count of elements each taking at least `min_bytes` in the file.
  std::size_t get_count(std::size_t min_bytes, std::string_view what) {
    const std::uint64_t n = get<std::uint64_t>(what);
    if (n > left() / min_bytes)
      fail(std::string(what) + ": " + std::to_string(n) + " entries cannot fit in the " + std::to_string(left()) +
           " bytes left");
    return static_cast<std::size_t>(n);
  }
  template <typename T>
  std::vector<T> get_vector(std::string_view what) {
    std::vector<T> values(get_count(sizeof(T), what));
    for (T& v : values) v = get<T>(what);
    return values;
  }
  std::size_t left() const { return size_ - pos_; }
  [[noreturn]] void fail(const std::string& problem) const {
    throw DataError(file_, problem + " (payload byte " + std::to_string(pos_) + "; truncated or corrupt)");
  }

 private:
  const fs::path& file_;
  const char* data_;
  std::size_t size_, pos_ = 0;
};

cv::Mat read_mat(ByteReader& in, const std::string& what) {
  const int type = in.get<std::int32_t>(what);
  const int rows = in.get<std::int32_t>(what);
  const int cols = in.get<std::int32_t>(what);
  if (type < 0 || CV_MAT_DEPTH(type) > CV_16F || CV_MAT_CN(type) > 4 || type != CV_MAT_TYPE(type))
    in.fail(what + ": type " + std::to_string(type) + " is no matrix type");
  if (rows < 0 || cols < 0) in.fail(what + ": " + std::to_string(rows) + " x " + std::to_string(cols) + " matrix");
  const std::size_t elem = CV_ELEM_SIZE(type);
  const std::uint64_t cells = static_cast<std::uint64_t>(rows) * static_cast<std::uint64_t>(cols);
  if (cells > in.left() / elem)
    in.fail(what + ": a " + std::to_string(rows) + " x " + std::to_string(cols) + " matrix cannot fit in the " +
            std::to_string(in.left()) + " bytes left");
  cv::Mat mat(rows, cols, type);
  in.get_bytes(mat.data, static_cast<std::size_t>(cells) * elem, what);
  return mat;
}

Pose read_pose(ByteReader& in, const std::string& what) {
  Pose T = Pose::Identity();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) T.matrix()(r, c) = in.get<double>(what);
  return T;
}

bool read_flag(ByteReader& in, const std::string& what) {
  const std::uint8_t flag = in.get<std::uint8_t>(what);
  if (flag > 1) in.fail(what + ": flag " + std::to_string(flag) + " is neither 0 nor 1");
  return flag == 1;
}

FrameFeatures read_features(ByteReader& in, const std::string& what) {
  FrameFeatures f;
  f.t_ns = in.get<std::int64_t>(what);
  f.index = static_cast<std::size_t>(in.get<std::uint64_t>(what));
  constexpr std::size_t kKeypointBytes = 5 * 4 + 2 * 4;
  f.keypoints.resize(in.get_count(kKeypointBytes, what + "'s keypoints"));
  for (cv::KeyPoint& k : f.keypoints) {
    k.pt.x = in.get<float>(what);
    k.pt.y = in.get<float>(what);
    k.size = in.get<float>(what);
    k.angle = in.get<float>(what);
    k.response = in.get<float>(what);
    k.octave = in.get<std::int32_t>(what);
    k.class_id = in.get<std::int32_t>(what);
  }
  f.descriptors = read_mat(in, what + "'s descriptors");
  const std::uint8_t norm = in.get<std::uint8_t>(what);
  if (norm > 1) in.fail(what + ": descriptor norm " + std::to_string(norm) + " is neither 0 (Hamming) nor 1 (L2)");
  f.norm = norm == 0 ? DescriptorNorm::Hamming : DescriptorNorm::L2;
  const std::vector<std::int32_t> levels = in.get_vector<std::int32_t>(what + "'s levels");
  f.levels.assign(levels.begin(), levels.end());
  f.right_u = in.get_vector<float>(what + "'s right columns");
  f.depth = in.get_vector<float>(what + "'s depths");
  f.intensity = in.get_vector<std::uint8_t>(what + "'s intensities");
  return f;
}

KeyFrame read_keyframe(ByteReader& in, int map) {
  KeyFrame k;
  k.id = in.get<Id>("keyframe id");
  const std::string what = "map " + std::to_string(map) + ", keyframe " + std::to_string(k.id);
  k.bad = read_flag(in, what);
  k.T_cw = read_pose(in, what + "'s pose");
  k.features = read_features(in, what);
  k.points = in.get_vector<Id>(what + "'s point ids");
  return k;
}

MapPoint read_point(ByteReader& in, int map) {
  MapPoint p;
  p.id = in.get<Id>("map point id");
  const std::string what = "map " + std::to_string(map) + ", point " + std::to_string(p.id);
  for (int i = 0; i < 3; ++i) p.position[i] = in.get<double>(what);
  p.descriptor = read_mat(in, what + "'s descriptor");
  const std::size_t observations = in.get_count(sizeof(Id) + 4, what + "'s observations");
  for (std::size_t i = 0; i < observations; ++i) {
    const Id keyframe = in.get<Id>(what);
    if (!p.observations.emplace(keyframe, in.get<std::int32_t>(what)).second)
      in.fail(what + ": keyframe " + std::to_string(keyframe) + " observes it twice");
  }
  p.reference_keyframe = in.get<Id>(what);
  p.reference_level = in.get<std::int32_t>(what);
  p.reference_depth = in.get<double>(what);
  p.intensity = in.get<std::uint8_t>(what);
  p.visible = in.get<std::int32_t>(what);
  p.found = in.get<std::int32_t>(what);
  p.first_keyframe = in.get<Id>(what);
  p.bad = read_flag(in, what + "'s bad flag");
  return p;
}

// The smallest a map entry can be: a map id and two counts.
constexpr std::size_t kMinMapBytes = 4 + 8 + 8;
// The smallest keyframe and point (all their vectors and matrices empty).
constexpr std::size_t kMinKeyFrameBytes = 8 + 1 + 12 * 8 + (8 + 8 + 8 + 12 + 1 + 4 * 8) + 8;
constexpr std::size_t kMinPointBytes = 8 + 3 * 8 + 12 + 8 + 8 + 4 + 8 + 1 + 4 + 4 + 8 + 1;

std::unique_ptr<Map> read_map(ByteReader& in, Id last_id, std::set<Id>& ids) {
  auto map = std::make_unique<Map>(in.get<std::int32_t>("map id"));
  const std::string what = "map " + std::to_string(map->id());
  // Every id at most the atlas's last one and used once: next_id() must not
  // hand out one again.
  const auto claim = [&](Id id, const std::string& element) {
    if (id == 0 || id > last_id || !ids.insert(id).second)
      in.fail(what + ": " + element + " id " + std::to_string(id) + " is 0, repeated or beyond the last id " +
              std::to_string(last_id));
  };
  const std::size_t keyframes = in.get_count(kMinKeyFrameBytes, what + "'s keyframes");
  for (std::size_t i = 0; i < keyframes; ++i) {
    KeyFrame k = read_keyframe(in, map->id());
    claim(k.id, "keyframe");
    map->keyframes().emplace(k.id, std::move(k));
  }
  const std::size_t points = in.get_count(kMinPointBytes, what + "'s points");
  for (std::size_t i = 0; i < points; ++i) {
    MapPoint p = read_point(in, map->id());
    claim(p.id, "map point");
    map->points().emplace(p.id, std::move(p));
  }
  return map;
}

// ---- the file's frame: magic, version, header, checksum ----------------------------

void check_magic_and_version(const fs::path& file, const char* prefix, std::size_t size) {
  if (size < kMagicSize || std::memcmp(prefix, kMagic, kMagicSize) != 0)
    throw DataError(file, "not a Firebot map file (it does not start with \"FBMAP\")");
  if (size < kPrefixSize) throw DataError(file, "truncated: " + std::to_string(size) + " bytes, not even a header");
  std::uint32_t version = 0;
  std::memcpy(&version, prefix + kMagicSize, 4);
  if (version != kMapFileVersion)
    throw DataError(file, "map file version " + std::to_string(version) + "; this build reads version " +
                              std::to_string(kMapFileVersion));
}

std::uint64_t header_length(const fs::path& file, const char* prefix, std::uint64_t file_size) {
  std::uint64_t length = 0;
  std::memcpy(&length, prefix + kMagicSize + 4, 8);
  if (length > file_size - kPrefixSize)
    throw DataError(file, "truncated: the header says " + std::to_string(length) + " bytes, the file has " +
                              std::to_string(file_size - kPrefixSize) + " after the prefix");
  return length;
}

std::string json_string(const fs::path& file, const nlohmann::json& json, const char* key) {
  if (!json.contains(key) || !json[key].is_string())
    throw DataError(file, std::string("header: no text \"") + key + "\"");
  return json[key].get<std::string>();
}

std::uint64_t json_count(const fs::path& file, const nlohmann::json& json, const char* key) {
  if (!json.contains(key) || !json[key].is_number_unsigned())
    throw DataError(file, std::string("header: no count \"") + key + "\"");
  return json[key].get<std::uint64_t>();
}

MapFileHeader parse_header(const fs::path& file, const std::string& text) {
  nlohmann::json json;
  try {
    json = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw DataError(file, std::string("header is not JSON: ") + e.what());
  }
  if (!json.is_object()) throw DataError(file, "header is not a JSON object");
  MapFileHeader header;
  header.pipeline_name = json_string(file, json, "pipeline_name");
  header.pipeline_hash = json_string(file, json, "pipeline_hash");
  header.vocabulary_hash = json_string(file, json, "vocabulary_hash");
  header.maps = json_count(file, json, "maps");
  header.keyframes = json_count(file, json, "keyframes");
  header.points = json_count(file, json, "points");
  return header;
}

std::string read_whole_file(const fs::path& file) {
  std::error_code ec;
  if (!fs::is_regular_file(file, ec)) throw DataError(file, "no such map file");
  std::ifstream in(file, std::ios::binary);
  if (!in) throw DataError(file, "cannot open for reading");
  const std::uintmax_t size = fs::file_size(file, ec);
  if (ec) throw DataError(file, "cannot read its size: " + ec.message());
  std::string bytes(static_cast<std::size_t>(size), '\0');
  in.read(bytes.data(), static_cast<std::streamsize>(size));
  if (static_cast<std::uintmax_t>(in.gcount()) != size) throw DataError(file, "read error");
  return bytes;
}

std::string describe(const MapFileHeader& h) {
  return "pipeline \"" + h.pipeline_name + "\" (configuration hash \"" + h.pipeline_hash + "\", vocabulary hash \"" +
         h.vocabulary_hash + "\")";
}

void check_expected(const fs::path& file, const MapFileHeader& held, const MapFileHeader& expected) {
  if (held.pipeline_name == expected.pipeline_name && held.pipeline_hash == expected.pipeline_hash &&
      held.vocabulary_hash == expected.vocabulary_hash)
    return;
  throw DataError(file, "holds a map made with " + describe(held) + ", but this SLAM runs " + describe(expected) +
                            ": its descriptors would not match; make the map again with this configuration");
}

void check_counts(const fs::path& file, const MapFileHeader& header, const std::vector<std::unique_ptr<Map>>& loaded) {
  std::uint64_t keyframes = 0, points = 0;
  for (const auto& map : loaded) {
    keyframes += map->keyframes().size();
    points += map->points().size();
  }
  if (header.maps != loaded.size() || header.keyframes != keyframes || header.points != points)
    throw DataError(file, "the header counts " + std::to_string(header.maps) + " maps, " +
                              std::to_string(header.keyframes) + " keyframes, " + std::to_string(header.points) +
                              " points, the payload holds " + std::to_string(loaded.size()) + ", " +
                              std::to_string(keyframes) + ", " + std::to_string(points));
}

}  // namespace

// ---- the API --------------------------------------------------------------------------

void save_atlas(const fs::path& file, const Atlas& atlas, const MapFileHeader& header) {
  ByteWriter out;
  out.put_bytes(kMagic, kMagicSize);
  out.put(kMapFileVersion);
  const std::string text = header_text(atlas, header);
  out.put_count(text.size());
  out.put_bytes(text.data(), text.size());
  write_payload(out, atlas, file);
  out.put(fnv1a64(out.bytes().data() + kMagicSize, out.bytes().size() - kMagicSize));

  fs::path tmp = file;
  tmp += ".tmp";
  try {
    write_file(tmp, out.bytes());
    std::error_code ec;
    fs::rename(tmp, file, ec);
    if (ec) throw DataError(file, "cannot rename " + tmp.string() + " to it: " + ec.message());
  } catch (...) {
    std::error_code ignored;
    fs::remove(tmp, ignored);
    throw;
  }
}

MapFileHeader read_map_header(const fs::path& file) {
  std::error_code ec;
  if (!fs::is_regular_file(file, ec)) throw DataError(file, "no such map file");
  const std::uintmax_t size = fs::file_size(file, ec);
  if (ec) throw DataError(file, "cannot read its size: " + ec.message());
  std::ifstream in(file, std::ios::binary);
  if (!in) throw DataError(file, "cannot open for reading");
  char prefix[kPrefixSize] = {};
  in.read(prefix, kPrefixSize);
  check_magic_and_version(file, prefix, static_cast<std::size_t>(in.gcount()));
  const std::uint64_t length = header_length(file, prefix, size);
  std::string text(static_cast<std::size_t>(length), '\0');
  in.read(text.data(), static_cast<std::streamsize>(length));
  if (static_cast<std::uint64_t>(in.gcount()) != length) throw DataError(file, "read error in the header");
  return parse_header(file, text);
}

void load_atlas(const fs::path& file, Atlas& atlas, const MapFileHeader& expected) {
  if (!atlas.empty())
    throw Error(file.string() + ": cannot load into an atlas that already holds " +
                std::to_string(atlas.maps().size()) + " maps; load into an empty one");
  const std::string bytes = read_whole_file(file);
  check_magic_and_version(file, bytes.data(), bytes.size());
  if (bytes.size() < kPrefixSize + kChecksumSize) throw DataError(file, "truncated: no room for the checksum");
  const std::size_t end = bytes.size() - kChecksumSize;
  std::uint64_t stored = 0;
  std::memcpy(&stored, bytes.data() + end, kChecksumSize);
  if (stored != fnv1a64(bytes.data() + kMagicSize, end - kMagicSize))
    throw DataError(file, "checksum mismatch: the file is truncated or corrupt");

  const std::uint64_t length = header_length(file, bytes.data(), end);
  const MapFileHeader header = parse_header(file, bytes.substr(kPrefixSize, static_cast<std::size_t>(length)));
  check_expected(file, header, expected);

  // Into scratch maps first: a file that fails half-way leaves `atlas` empty.
  ByteReader in(file, bytes.data() + kPrefixSize + length, end - kPrefixSize - static_cast<std::size_t>(length));
  std::vector<std::unique_ptr<Map>> loaded;
  const Id last_id = in.get<Id>("the atlas's last id");
  const std::size_t maps = in.get_count(kMinMapBytes, "maps");
  std::set<Id> ids;
  std::set<int> map_ids;
  for (std::size_t i = 0; i < maps; ++i) {
    std::unique_ptr<Map> map = read_map(in, last_id, ids);
    if (!map_ids.insert(map->id()).second) in.fail("map id " + std::to_string(map->id()) + " appears twice");
    loaded.push_back(std::move(map));
  }
  if (in.left() != 0) in.fail(std::to_string(in.left()) + " bytes after the last map");
  check_counts(file, header, loaded);

  for (auto& map : loaded) atlas.add_map(std::move(map));
  atlas.set_last_id(last_id);
}

}  // namespace firebot::slam
