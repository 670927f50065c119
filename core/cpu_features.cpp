#include "core/cpu_features.h"

namespace firebot {
namespace {

#if (defined(__x86_64__) || defined(__i386__)) && defined(__GNUC__)
// __builtin_cpu_init() makes the probe valid even when the first caller runs
// during static initialisation, before the runtime would have done it.
bool probe_avx2() {
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx2");
}
bool probe_popcnt() {
  __builtin_cpu_init();
  return __builtin_cpu_supports("popcnt");
}
#else
bool probe_avx2() { return false; }
bool probe_popcnt() { return false; }
#endif

}  // namespace

bool cpu_has_avx2() {
  static const bool has = probe_avx2();
  return has;
}

bool cpu_has_popcnt() {
  static const bool has = probe_popcnt();
  return has;
}

}  // namespace firebot
