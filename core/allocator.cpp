#include "core/allocator.h"

#include <cstdlib>
#include <cstring>

#if defined(__GLIBC__) && !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)
#include <malloc.h>
#define FIREBOT_TUNE_GLIBC_MALLOC 1
#endif

namespace firebot {

#ifdef FIREBOT_TUNE_GLIBC_MALLOC
namespace {
constexpr int kHeapBlockLimitBytes = 32 << 20;  // glibc's own ceiling for its moving threshold
constexpr int kKeepFreeBytes = 128 << 20;       // ~ the SLAM's whole peak RSS on a 640x512 rig

bool user_tuned_malloc() {
  const char* tunables = std::getenv("GLIBC_TUNABLES");
  return tunables && std::strstr(tunables, "glibc.malloc.") != nullptr;
}
}  // namespace
#endif

bool keep_freed_memory_for_reuse() {
#ifdef FIREBOT_TUNE_GLIBC_MALLOC
  if (user_tuned_malloc()) return false;
  // Setting either value also stops glibc from moving both on its own.
  return mallopt(M_MMAP_THRESHOLD, kHeapBlockLimitBytes) == 1 && mallopt(M_TRIM_THRESHOLD, kKeepFreeBytes) == 1;
#else
  return false;
#endif
}

}  // namespace firebot
