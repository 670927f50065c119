#include <catch2/catch.hpp>

#include <sys/resource.h>

#include <cstdlib>
#include <cstring>
#include <future>
#include <vector>

#include "core/allocator.h"

#if defined(__GLIBC__) && !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)
#define FIREBOT_HEAP_IS_GLIBC 1
#endif

#ifdef FIREBOT_HEAP_IS_GLIBC
namespace {
long minor_page_faults() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_minflt;
}

// The frontend's pattern: per frame, image-sized buffers of varying sizes
// in the tracking thread and in a thread made for the right camera.
void allocate_like_frames(int frames) {
  auto buffers = [](int frame, int salt) {
    std::vector<char*> blocks;
    for (int k = 0; k < 6; ++k) {
      const std::size_t bytes = static_cast<std::size_t>(1 + (frame * salt + k) % 5) << 20;
      char* block = static_cast<char*>(std::malloc(bytes));
      std::memset(block, 1, bytes);
      blocks.push_back(block);
    }
    for (char* block : blocks) std::free(block);
  };
  for (int frame = 0; frame < frames; ++frame) {
    auto right = std::async(std::launch::async, [&] { buffers(frame, 1); });
    buffers(frame, 3);
    right.get();
  }
}
}  // namespace
#endif

TEST_CASE("freed image buffers are reused, not faulted in again page by page, once the heap keeps them") {
  const bool applied = firebot::keep_freed_memory_for_reuse();
#ifdef FIREBOT_HEAP_IS_GLIBC
  if (std::getenv("GLIBC_TUNABLES") == nullptr) REQUIRE(applied);
  if (!applied) return;
  const int frames = 60;
  const long before = minor_page_faults();
  allocate_like_frames(frames);
  const long faults = minor_page_faults() - before;
  // Each frame touches 2 x 6 blocks of 1-5 MB: ~9,000 pages. Reused memory
  // faults only while the heaps grow to their peak (10,245 faults in all
  // here); with glibc's defaults it was 549,265, nearly every page touched.
  const long pages_touched_per_frame = 9000;
  INFO("minor page faults over " << frames << " frames: " << faults);
  CHECK(faults < pages_touched_per_frame * frames / 10);
#else
  CHECK_FALSE(applied);  // a sanitizer's allocator or another C library: nothing to set
#endif
}
