// Map files (slam/map_file.h): a two-map atlas with binary and float
// descriptors survives a round trip field for field; a file made with
// another pipeline or vocabulary is refused; truncated, corrupt and missing
// files are DataErrors, never crashes or huge allocations.

#include "slam/map_file.h"

#include <catch2/catch.hpp>
#include <cstring>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "core/error.h"
#include "tests/slam_fixtures.h"
#include "tests/tests_support.h"

namespace firebot::slam {
namespace {

namespace fs = std::filesystem;
using Catch::Matchers::Contains;
using testing::uniform;

// ---- a constructed atlas --------------------------------------------------------------

cv::Mat descriptors(std::mt19937_64& rng, int rows, bool binary) {
  cv::Mat d(rows, binary ? 32 : 64, binary ? CV_8U : CV_32F);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < d.cols; ++c) {
      if (binary)
        d.at<std::uint8_t>(r, c) = static_cast<std::uint8_t>(rng() & 0xff);
      else
        d.at<float>(r, c) = static_cast<float>(uniform(rng, -1, 1));
    }
  return d;
}

KeyFrame make_keyframe(std::mt19937_64& rng, Id id, int keypoints, bool binary) {
  KeyFrame k;
  k.id = id;
  k.T_cw.linear() = exp_so3(Eigen::Vector3d(uniform(rng, -1, 1), uniform(rng, -1, 1), uniform(rng, -1, 1)));
  k.T_cw.translation() = Eigen::Vector3d(uniform(rng, -5, 5), uniform(rng, -5, 5), uniform(rng, -5, 5));
  FrameFeatures& f = k.features;
  f.t_ns = 1'600'000'000'000'000'000 + static_cast<TimestampNs>(id) * 50'000'000;
  f.index = static_cast<std::size_t>(id) * 3;
  f.norm = binary ? DescriptorNorm::Hamming : DescriptorNorm::L2;
  f.descriptors = descriptors(rng, keypoints, binary);
  for (int i = 0; i < keypoints; ++i) {
    cv::KeyPoint kp(static_cast<float>(uniform(rng, 0, 640)), static_cast<float>(uniform(rng, 0, 512)),
                    static_cast<float>(uniform(rng, 7, 31)), static_cast<float>(uniform(rng, 0, 360)),
                    static_cast<float>(uniform(rng, 0, 1)), i % 4, i - 2);
    f.keypoints.push_back(kp);
    f.levels.push_back(i % 4);
    const bool stereo = i % 3 != 0;
    f.right_u.push_back(stereo ? kp.pt.x - static_cast<float>(uniform(rng, 1, 40)) : -1.0f);
    f.depth.push_back(stereo ? static_cast<float>(uniform(rng, 0.5, 30)) : -1.0f);
    f.intensity.push_back(static_cast<std::uint8_t>(rng() & 0xff));
  }
  k.points.assign(static_cast<std::size_t>(keypoints), 0);
  return k;
}

// A map of three keyframes and a point seen by each pair of them; ids from the atlas.
void fill_map(std::mt19937_64& rng, Atlas& atlas, Map& map, bool binary) {
  std::vector<Id> keyframes;
  for (int i = 0; i < 3; ++i) {
    const Id id = atlas.next_id();
    map.keyframes()[id] = make_keyframe(rng, id, 6 + i, binary);
    keyframes.push_back(id);
  }
  map.keyframe(keyframes[1])->bad = true;
  for (int i = 0; i < 3; ++i) {
    const Id id = atlas.next_id();
    MapPoint& p = map.points()[id];
    p.id = id;
    p.position = Eigen::Vector3d(uniform(rng, -5, 5), uniform(rng, -5, 5), uniform(rng, 1, 20));
    p.reference_keyframe = keyframes[static_cast<std::size_t>(i)];
    p.first_keyframe = keyframes[0];
    p.reference_level = i;
    p.reference_depth = uniform(rng, 1, 20);
    p.intensity = static_cast<std::uint8_t>(100 + i);
    p.visible = 5 + i;
    p.found = 3 + i;
    map.add_observation(p.id, keyframes[static_cast<std::size_t>(i)], i);
    map.add_observation(p.id, keyframes[static_cast<std::size_t>((i + 1) % 3)], i + 3);
    // A row of one observer's descriptors, as Map::update_descriptor leaves it.
    p.descriptor = map.keyframe(keyframes[static_cast<std::size_t>(i)])->features.descriptors.row(i);
  }
  map.points().rbegin()->second.bad = true;
}

// Map 0 with binary descriptors, map 1 with float ones, and a few ids
// handed out after the last element (so last_id is not just the largest id).
void build_atlas(Atlas& atlas) {
  std::mt19937_64 rng(42);
  fill_map(rng, atlas, atlas.start_map(), true);
  fill_map(rng, atlas, atlas.start_map(), false);
  for (int i = 0; i < 3; ++i) atlas.next_id();
}

MapFileHeader test_header() {
  MapFileHeader h;
  h.pipeline_name = "harris+brief";
  h.pipeline_hash = "c0ffee12";
  h.vocabulary_hash = "";
  return h;
}

// ---- comparing ---------------------------------------------------------------------------

bool same_mat(const cv::Mat& a, const cv::Mat& b) {
  if (a.type() != b.type() || a.rows != b.rows || a.cols != b.cols) return false;
  for (int r = 0; r < a.rows; ++r)
    if (std::memcmp(a.ptr(r), b.ptr(r), static_cast<std::size_t>(a.cols) * a.elemSize()) != 0) return false;
  return true;
}

bool same_keypoint(const cv::KeyPoint& a, const cv::KeyPoint& b) {
  return a.pt == b.pt && a.size == b.size && a.angle == b.angle && a.response == b.response && a.octave == b.octave &&
         a.class_id == b.class_id;
}

void check_same_keyframe(const KeyFrame& a, const KeyFrame& b) {
  INFO("keyframe " << a.id);
  CHECK(a.id == b.id);
  CHECK(a.bad == b.bad);
  CHECK(a.T_cw.matrix() == b.T_cw.matrix());  // bit for bit
  CHECK(a.points == b.points);
  const FrameFeatures &fa = a.features, &fb = b.features;
  CHECK(fa.t_ns == fb.t_ns);
  CHECK(fa.index == fb.index);
  REQUIRE(fa.keypoints.size() == fb.keypoints.size());
  for (std::size_t i = 0; i < fa.keypoints.size(); ++i) CHECK(same_keypoint(fa.keypoints[i], fb.keypoints[i]));
  CHECK(same_mat(fa.descriptors, fb.descriptors));
  CHECK(fa.norm == fb.norm);
  CHECK(fa.levels == fb.levels);
  CHECK(fa.right_u == fb.right_u);
  CHECK(fa.depth == fb.depth);
  CHECK(fa.intensity == fb.intensity);
}

void check_same_point(const MapPoint& a, const MapPoint& b) {
  INFO("map point " << a.id);
  CHECK(a.id == b.id);
  CHECK(a.position == b.position);
  CHECK(same_mat(a.descriptor, b.descriptor));
  CHECK(a.observations == b.observations);
  CHECK(a.reference_keyframe == b.reference_keyframe);
  CHECK(a.reference_level == b.reference_level);
  CHECK(a.reference_depth == b.reference_depth);
  CHECK(a.intensity == b.intensity);
  CHECK(a.visible == b.visible);
  CHECK(a.found == b.found);
  CHECK(a.first_keyframe == b.first_keyframe);
  CHECK(a.bad == b.bad);
}

void check_same_atlas(const Atlas& a, const Atlas& b) {
  REQUIRE(a.maps().size() == b.maps().size());
  CHECK(a.last_id() == b.last_id());
  for (std::size_t m = 0; m < a.maps().size(); ++m) {
    const Map &ma = *a.maps()[m], &mb = *b.maps()[m];
    CHECK(ma.id() == mb.id());
    REQUIRE(ma.keyframes().size() == mb.keyframes().size());
    REQUIRE(ma.points().size() == mb.points().size());
    for (auto ia = ma.keyframes().begin(), ib = mb.keyframes().begin(); ia != ma.keyframes().end(); ++ia, ++ib) {
      CHECK(ia->first == ib->first);
      check_same_keyframe(ia->second, ib->second);
    }
    for (auto ia = ma.points().begin(), ib = mb.points().begin(); ia != ma.points().end(); ++ia, ++ib) {
      CHECK(ia->first == ib->first);
      check_same_point(ia->second, ib->second);
    }
  }
}

// ---- file bytes ----------------------------------------------------------------------------

std::string read_bytes(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

void write_bytes(const fs::path& file, const std::string& bytes) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

// The file's checksum written again after an edit, so the edit reaches the
// payload's own checks (the format's FNV-1a, computed here independently).
void reseal(std::string& bytes) {
  std::uint64_t hash = 14695981039346656037ull;
  for (std::size_t i = 5; i < bytes.size() - 8; ++i) {
    hash ^= static_cast<unsigned char>(bytes[i]);
    hash *= 1099511628211ull;
  }
  std::memcpy(bytes.data() + bytes.size() - 8, &hash, 8);
}

std::size_t payload_offset(const std::string& bytes) {
  std::uint64_t header = 0;
  std::memcpy(&header, bytes.data() + 9, 8);
  return 17 + static_cast<std::size_t>(header);
}

// ---- the tests -------------------------------------------------------------------------------

TEST_CASE("map file: a two-map atlas survives a round trip field for field", "[slam][map_file]") {
  ::firebot::testing::TempDir dir("firebot-map-file");
  const fs::path file = dir.path() / "atlas.fbmap";
  Atlas atlas;
  build_atlas(atlas);
  REQUIRE(atlas.maps()[0]->keyframes().begin()->second.features.descriptors.type() == CV_8U);
  REQUIRE(atlas.maps()[1]->keyframes().begin()->second.features.descriptors.type() == CV_32F);
  for (const auto& [id, point] : atlas.maps()[1]->points()) REQUIRE(point.observations.size() == 2);
  save_atlas(file, atlas, test_header());
  CHECK(fs::exists(file));
  CHECK_FALSE(fs::exists(dir.path() / "atlas.fbmap.tmp"));
  CHECK(read_bytes(file).substr(0, 5) == "FBMAP");

  const MapFileHeader header = read_map_header(file);
  CHECK(header.pipeline_name == "harris+brief");
  CHECK(header.pipeline_hash == "c0ffee12");
  CHECK(header.vocabulary_hash.empty());
  CHECK(header.maps == 2);
  CHECK(header.keyframes == 6);
  CHECK(header.points == 6);

  Atlas loaded;
  load_atlas(file, loaded, test_header());
  check_same_atlas(atlas, loaded);
  // Ids go on after the saved last one, and a new map gets a new map id.
  CHECK(loaded.next_id() == atlas.last_id() + 1);
  CHECK(loaded.start_map().id() == 2);

  // Saving again over the file replaces it.
  save_atlas(file, loaded, test_header());
  Atlas again;
  load_atlas(file, again, test_header());
  CHECK(again.maps().size() == 3);
  CHECK(again.last_id() == atlas.last_id() + 1);
}

TEST_CASE("map file: an empty atlas round-trips too", "[slam][map_file]") {
  ::firebot::testing::TempDir dir("firebot-map-file");
  const fs::path file = dir.path() / "empty.fbmap";
  Atlas atlas;
  save_atlas(file, atlas, test_header());
  Atlas loaded;
  load_atlas(file, loaded, test_header());
  CHECK(loaded.empty());
  CHECK(loaded.last_id() == 0);
}

TEST_CASE("map file: another pipeline or vocabulary is refused, naming both", "[slam][map_file]") {
  ::firebot::testing::TempDir dir("firebot-map-file");
  const fs::path file = dir.path() / "atlas.fbmap";
  Atlas atlas;
  build_atlas(atlas);
  MapFileHeader saved = test_header();
  saved.vocabulary_hash = "vocab-1";
  save_atlas(file, atlas, saved);

  MapFileHeader expected = saved;
  expected.pipeline_name = "surf+surf";
  Atlas loaded;
  CHECK_THROWS_AS(load_atlas(file, loaded, expected), DataError);
  CHECK_THROWS_WITH(load_atlas(file, loaded, expected),
                    Contains(file.string()) && Contains("\"harris+brief\"") && Contains("\"surf+surf\""));
  expected = saved;
  expected.pipeline_hash = "deadbeef";
  CHECK_THROWS_WITH(load_atlas(file, loaded, expected), Contains("\"c0ffee12\"") && Contains("\"deadbeef\""));
  expected = saved;
  expected.vocabulary_hash = "";
  CHECK_THROWS_WITH(load_atlas(file, loaded, expected),
                    Contains("vocabulary hash \"vocab-1\"") && Contains("vocabulary hash \"\""));
  CHECK(loaded.empty());
  load_atlas(file, loaded, saved);
  CHECK(loaded.maps().size() == 2);
}

TEST_CASE("map file: truncated files are DataErrors at every cut", "[slam][map_file]") {
  ::firebot::testing::TempDir dir("firebot-map-file");
  const fs::path file = dir.path() / "atlas.fbmap", cut = dir.path() / "cut.fbmap";
  Atlas atlas;
  build_atlas(atlas);
  save_atlas(file, atlas, test_header());
  const std::string bytes = read_bytes(file);
  const std::size_t payload = payload_offset(bytes);
  // In the magic, the version, the header's length, the header, the
  // payload (several places) and the checksum.
  const std::vector<std::size_t> cuts = {0,
                                         3,
                                         5,
                                         7,
                                         9,
                                         12,
                                         17,
                                         payload - 10,
                                         payload,
                                         payload + 8,
                                         payload + 100,
                                         bytes.size() / 2,
                                         bytes.size() - 9,
                                         bytes.size() - 8,
                                         bytes.size() - 1};
  for (const std::size_t at : cuts) {
    INFO("cut at " << at << " of " << bytes.size() << " bytes");
    write_bytes(cut, bytes.substr(0, at));
    Atlas loaded;
    CHECK_THROWS_AS(load_atlas(cut, loaded, test_header()), DataError);
    CHECK(loaded.empty());
    if (at < payload) CHECK_THROWS_AS(read_map_header(cut), DataError);
    // Sealed again, a cut inside the payload reaches its own bounds checks.
    if (at >= payload + 8 && at < bytes.size() - 8) {
      std::string sealed = bytes.substr(0, at) + std::string(8, '\0');
      reseal(sealed);
      write_bytes(cut, sealed);
      CHECK_THROWS_AS(load_atlas(cut, loaded, test_header()), DataError);
      CHECK_THROWS_WITH(load_atlas(cut, loaded, test_header()), Contains("truncated or corrupt"));
      CHECK(loaded.empty());
    }
  }
}

TEST_CASE("map file: flipped bytes and bad fields are DataErrors", "[slam][map_file]") {
  ::firebot::testing::TempDir dir("firebot-map-file");
  const fs::path file = dir.path() / "atlas.fbmap", bad = dir.path() / "bad.fbmap";
  Atlas atlas;
  build_atlas(atlas);
  save_atlas(file, atlas, test_header());
  const std::string bytes = read_bytes(file);
  const std::size_t payload = payload_offset(bytes);

  SECTION("one flipped bit anywhere") {
    for (const std::size_t at :
         {std::size_t{0}, std::size_t{6}, std::size_t{20}, payload + 3, bytes.size() / 2, bytes.size() - 3}) {
      INFO("flipped byte " << at);
      std::string flipped = bytes;
      flipped[at] = static_cast<char>(flipped[at] ^ 0x10);
      write_bytes(bad, flipped);
      Atlas loaded;
      CHECK_THROWS_AS(load_atlas(bad, loaded, test_header()), DataError);
    }
    std::string flipped = bytes;
    flipped[payload + 3] = static_cast<char>(flipped[payload + 3] ^ 0x10);
    write_bytes(bad, flipped);
    Atlas loaded;
    CHECK_THROWS_WITH(load_atlas(bad, loaded, test_header()), Contains("checksum mismatch"));
  }
  SECTION("bad magic, another version") {
    std::string other = bytes;
    other[0] = 'X';
    write_bytes(bad, other);
    Atlas loaded;
    CHECK_THROWS_WITH(load_atlas(bad, loaded, test_header()), Contains("not a Firebot map file"));
    CHECK_THROWS_WITH(read_map_header(bad), Contains("not a Firebot map file"));
    other = bytes;
    other[5] = 9;
    reseal(other);
    write_bytes(bad, other);
    CHECK_THROWS_WITH(load_atlas(bad, loaded, test_header()),
                      Contains("map file version 9; this build reads version 1"));
  }
  SECTION("a count beyond the file's size, with a valid checksum") {
    // The map count follows the last id: 2^60 maps cannot fit, and no
    // allocation of that size is attempted.
    std::string huge = bytes;
    const std::uint64_t count = 1ull << 60;
    std::memcpy(huge.data() + payload + 8, &count, 8);
    reseal(huge);
    write_bytes(bad, huge);
    Atlas loaded;
    CHECK_THROWS_WITH(load_atlas(bad, loaded, test_header()), Contains("cannot fit"));
    // The first map's keyframe count (after the map id).
    huge = bytes;
    std::memcpy(huge.data() + payload + 20, &count, 8);
    reseal(huge);
    write_bytes(bad, huge);
    CHECK_THROWS_WITH(load_atlas(bad, loaded, test_header()), Contains("map 0's keyframes") && Contains("cannot fit"));
    CHECK(loaded.empty());
  }
  SECTION("a header count that differs from the payload, with a valid checksum") {
    // Two maps in the header's JSON become 3 (same length, so no offsets move).
    std::string other = bytes;
    const std::size_t at = other.find("\"maps\": 2");
    REQUIRE(at != std::string::npos);
    other[at + 8] = '3';
    reseal(other);
    write_bytes(bad, other);
    Atlas loaded;
    CHECK_THROWS_WITH(load_atlas(bad, loaded, test_header()), Contains("the header counts 3 maps"));
  }
  SECTION("an id beyond the atlas's last id, with a valid checksum") {
    std::string other = bytes;
    const Id last = 1;  // every element's id is larger
    std::memcpy(other.data() + payload, &last, 8);
    reseal(other);
    write_bytes(bad, other);
    Atlas loaded;
    CHECK_THROWS_WITH(load_atlas(bad, loaded, test_header()), Contains("beyond the last id 1"));
  }
}

TEST_CASE("map file: any one changed payload byte, checksum resealed, loads or is a DataError", "[slam][map_file]") {
  // The checksum is the first line of defence; behind it every read is
  // bounds-checked, so even a file whose checksum happens to match never
  // crashes the loader (ASan's build runs this too).
  ::firebot::testing::TempDir dir("firebot-map-file");
  const fs::path file = dir.path() / "atlas.fbmap", bad = dir.path() / "bad.fbmap";
  Atlas atlas;
  build_atlas(atlas);
  save_atlas(file, atlas, test_header());
  const std::string bytes = read_bytes(file);
  int refused = 0, loaded_fine = 0;
  for (std::size_t at = payload_offset(bytes); at + 8 < bytes.size(); ++at) {
    std::string changed = bytes;
    changed[at] = static_cast<char>(~changed[at]);
    reseal(changed);
    write_bytes(bad, changed);
    Atlas loaded;
    try {
      load_atlas(bad, loaded, test_header());
      ++loaded_fine;  // a changed number (a position, a descriptor byte) is still a valid file
    } catch (const DataError&) {
      CHECK(loaded.empty());
      ++refused;
    }
  }
  INFO(refused << " refused, " << loaded_fine << " loaded");
  CHECK(refused > 100);
  CHECK(loaded_fine > 100);
}

TEST_CASE("map file: missing files and unwritable places are DataErrors", "[slam][map_file]") {
  ::firebot::testing::TempDir dir("firebot-map-file");
  const fs::path missing = dir.path() / "no-such.fbmap";
  Atlas loaded;
  CHECK_THROWS_AS(load_atlas(missing, loaded, test_header()), DataError);
  CHECK_THROWS_WITH(load_atlas(missing, loaded, test_header()), Contains(missing.string()));
  CHECK_THROWS_AS(read_map_header(missing), DataError);
  // A save into a folder that does not exist leaves nothing behind.
  Atlas atlas;
  build_atlas(atlas);
  const fs::path nowhere = dir.path() / "no-folder" / "atlas.fbmap";
  CHECK_THROWS_AS(save_atlas(nowhere, atlas, test_header()), DataError);
  CHECK_FALSE(fs::exists(nowhere));
  // A save that fails (here: FILE.tmp cannot be written) leaves the previous file whole.
  const fs::path file = dir.path() / "atlas.fbmap";
  save_atlas(file, atlas, test_header());
  const std::string previous = read_bytes(file);
  fs::create_directory(dir.path() / "atlas.fbmap.tmp");
  Atlas other;
  other.start_map();
  CHECK_THROWS_AS(save_atlas(file, other, test_header()), DataError);
  CHECK(read_bytes(file) == previous);
}

TEST_CASE("map file: loading into an atlas that holds maps is refused", "[slam][map_file]") {
  ::firebot::testing::TempDir dir("firebot-map-file");
  const fs::path file = dir.path() / "atlas.fbmap";
  Atlas atlas;
  build_atlas(atlas);
  save_atlas(file, atlas, test_header());
  CHECK_THROWS_AS(load_atlas(file, atlas, test_header()), Error);
  CHECK(atlas.maps().size() == 2);
}

}  // namespace
}  // namespace firebot::slam
