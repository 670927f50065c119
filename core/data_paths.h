#pragma once
// Where the files Firebot ships (BRIEF pattern, FREAK pairs, CNN models,
// configs, the thesis tables) are found at run time. A build used to name
// them by the source tree compiled in, so an installed or moved binary
// without its source tree could not find them. They are now looked up, in
// this order, in:
//   1. <directory of the executable>/../share/firebot  (an installed or
//      copied prefix: bin/firebot beside share/firebot)
//   2. <CMAKE_INSTALL_PREFIX>/share/firebot, compiled in (installed, but the
//      binary was copied elsewhere)
//   3. the source tree the binary was built from, compiled in (a build tree)
// The first root that holds the file wins.

#include <filesystem>
#include <string>
#include <vector>

namespace firebot {

// The roots above, in search order (the first only when the executable's
// path is known: /proc/self/exe).
std::vector<std::filesystem::path> data_roots();

// `relative` (e.g. "features/plugins/data/brief_pattern_v1.txt") under the
// first of `roots` that has it; DataError naming every place looked when none
// has it.
std::filesystem::path find_data_file(const std::filesystem::path& relative,
                                     const std::vector<std::filesystem::path>& roots);
std::filesystem::path find_data_file(const std::filesystem::path& relative);

// "fnv1a64:<16 hex digits>" of a file's bytes, for the checksums of
// data_manifest.txt. FNV-1a is no defence against tampering, and needs none:
// it tells a damaged, truncated or locally edited data file from the shipped
// one, with nothing beyond the standard library.
std::string file_checksum(const std::filesystem::path& file);

}  // namespace firebot
