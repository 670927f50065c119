#pragma once
// Saving and loading the atlas: every map with its keyframes (features,
// pose, point per keypoint, bad flag), its map points (every field) and the
// atlas's last id, so a loaded atlas hands out no id twice.
//
// The file, all numbers little-endian:
//   "FBMAP"                 5 magic bytes
//   u32 version             kMapFileVersion
//   u64 n, n bytes          the header: JSON text (MapFileHeader)
//   payload                 the atlas (map_file.cpp writes and reads it in one order)
//   u64 checksum            64-bit FNV-1a of every byte after the magic, up to here
// A map made with another pipeline (detector, descriptor, their parameters)
// or another vocabulary is useless to the SLAM that loads it, so the header
// names both and load_atlas refuses a mismatch before reading the payload.

#include <cstdint>
#include <filesystem>
#include <string>

#include "slam/map.h"

namespace firebot::slam {

constexpr std::uint32_t kMapFileVersion = 1;

struct MapFileHeader {
  std::string pipeline_name;    // e.g. "harris+brief"
  std::string pipeline_hash;    // the caller's hash of the pipeline's configuration
  std::string vocabulary_hash;  // the caller's hash of the place-recognition vocabulary; may be empty
  // Filled by read_map_header and load_atlas; save_atlas counts them itself.
  std::uint64_t maps = 0, keyframes = 0, points = 0;
};

// Writes FILE.tmp, then renames it to FILE: an interrupted save leaves the
// previous file (or none), never half of one. Call while no thread changes
// the atlas. DataError when the file cannot be written.
void save_atlas(const std::filesystem::path& file, const Atlas& atlas, const MapFileHeader& header);

// The header alone (the payload is neither read nor checksummed). DataError
// for a missing file, bad magic, another version or a corrupt header.
MapFileHeader read_map_header(const std::filesystem::path& file);

// Loads the file's maps into `atlas`, which must be empty (Error otherwise).
// DataError naming the file when it is missing, truncated or corrupt (bad
// magic, another version, checksum mismatch, counts beyond the file's size,
// inconsistent ids), or when its pipeline name, pipeline hash or vocabulary
// hash differ from `expected`'s. On any error the atlas stays empty.
void load_atlas(const std::filesystem::path& file, Atlas& atlas, const MapFileHeader& expected);

}  // namespace firebot::slam
