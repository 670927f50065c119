#pragma once
// What produced a result: machine, build and time, recorded in every run
// file (bench.json, slam.json) so that any number can be traced back.

#include <string>

#include "core/params.h"  // Json

namespace firebot {

std::string cpu_model();  // /proc/cpuinfo's model name, "unknown" elsewhere
// The commit of the source tree the binary was built from, "-dirty" when it
// has uncommitted changes; "unknown" outside a git checkout.
std::string git_commit();
std::string utc_now();  // 2026-12-17T08:00:00Z
std::string host_name();  // gethostname(), "unknown" when it fails
// "avx2, popcnt": the SIMD paths this CPU takes (core/cpu_features.h), or
// "none (x86-64 baseline)" when it takes none.
std::string simd_paths();
// The block every run file records as "environment" and `firebot --version`
// prints: version, git commit, build type, compiler, OpenCV and Ceres
// versions, CPU, cores, SIMD paths. Flat string/number values, so a report
// can print each as a row.
Json build_environment();
// Peak resident set size of this process [bytes] (getrusage).
long long peak_rss_bytes();

}  // namespace firebot
