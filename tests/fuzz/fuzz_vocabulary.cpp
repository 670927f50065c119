// The vocabulary file (places/vocabulary.cpp, Vocabulary::load): magic,
// version, JSON header, node tables, centres, checksum. A fuzzer would
// almost never pass the FNV-1a checksum, so the input is the body between
// the magic and the checksum, and the harness frames it: first byte even,
// "FBVOCAB1" + body + its checksum (the parser behind the checksum); odd, the
// rest of the input as the whole file (the framing checks themselves).
#include <cstring>
#include <vector>

#include "core/binary_file.h"
#include "fuzz_support.h"
#include "places/vocabulary.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  std::vector<std::uint8_t> file;
  if (data[0] % 2 == 0) {
    static const char kMagic[] = "FBVOCAB1";
    file.assign(kMagic, kMagic + 8);
    file.insert(file.end(), data + 1, data + size);
    const std::uint64_t sum = firebot::fnv1a64(file.data() + 8, file.size() - 8);
    const auto* p = reinterpret_cast<const std::uint8_t*>(&sum);
    file.insert(file.end(), p, p + sizeof sum);
  } else {
    file.assign(data + 1, data + size);
  }
  const auto path = firebot::fuzz::write_input("vocab.fbvoc", file.data(), file.size());
  firebot::fuzz::expect_ok_or_error([&] { firebot::places::Vocabulary::load(path); });
  return 0;
}
