#pragma once
// What the CPU running the program can do, for the code paths compiled for
// more than the x86-64 baseline (`__attribute__((target("avx2")))` copies):
// one probe, asked once, so that every caller picks its path by the same
// answer.

namespace firebot {

// The AVX2 instructions. False off x86 (no such path is compiled there).
bool cpu_has_avx2();
// The POPCNT instruction. False off x86.
bool cpu_has_popcnt();

}  // namespace firebot
