#pragma once
// How the process's heap treats the large buffers of image processing
// (frames, pyramids, score maps: 0.3-5 MB each, allocated and freed on every
// frame, often by a thread made for the frame).
//
// glibc's defaults serve blocks above a moving threshold (128 KB at start)
// by mmap and give freed memory back to the kernel beyond a trim threshold;
// with many threads and arenas, which buffers fall on which side depends on
// timing. Every buffer given back costs a page fault per 4 KB page when it
// is touched again: 200,000-420,000 faults in a 300-pair SLAM run here,
// and runs fell into two modes (25 ms and 32 ms per frame) by how many.
// Keeping freed memory in the heap for reuse cut the faults to 16,000 and
// the median to 22.6-23.3 ms in every run, with a lower peak RSS.

namespace firebot {

// Blocks up to 32 MB come from the heap and freed memory stays in it until
// more than 128 MB is free at its top. Call once, first thing in main.
// Does nothing where the C library is not glibc, under a sanitizer's
// allocator, or when GLIBC_TUNABLES already sets malloc's tunables (the
// user's explicit choice wins). Returns whether the settings were applied.
bool keep_freed_memory_for_reuse();

}  // namespace firebot
