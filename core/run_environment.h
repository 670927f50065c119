#pragma once
// What produced a result: machine, build and time, recorded in every run
// file (bench.json, slam.json) so that any number can be traced back.

#include <string>

namespace firebot {

std::string cpu_model();  // /proc/cpuinfo's model name, "unknown" elsewhere
// The commit of the source tree the binary was built from, "-dirty" when it
// has uncommitted changes; "unknown" outside a git checkout.
std::string git_commit();
std::string utc_now();  // 2026-12-17T08:00:00Z
// Peak resident set size of this process [bytes] (getrusage).
long long peak_rss_bytes();

}  // namespace firebot
