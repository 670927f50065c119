#include "core/run_environment.h"

#include <unistd.h>

#include <sys/resource.h>

#include <cstdio>
#include <ctime>
#include <fstream>
#include <opencv2/core/version.hpp>
#include <thread>

#include "core/cpu_features.h"

namespace firebot {
namespace {

std::string command_output(const char* command) {
  std::string out;
  if (FILE* pipe = popen(command, "r")) {
    char buffer[256];
    while (std::fgets(buffer, sizeof buffer, pipe)) out += buffer;
    if (pclose(pipe) != 0) return {};
  }
  while (!out.empty() && (out.back() == '\n' || out.back() == ' ')) out.pop_back();
  return out;
}

}  // namespace

std::string cpu_model() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("model name", 0) == 0) {
      const auto colon = line.find(':');
      if (colon != std::string::npos) return line.substr(line.find_first_not_of(' ', colon + 1));
    }
  return "unknown";
}

std::string git_commit() {
  const std::string dir = FIREBOT_SOURCE_DIR;
  const std::string commit = command_output(("git -C '" + dir + "' rev-parse HEAD 2>/dev/null").c_str());
  if (commit.empty()) return "unknown";
  const std::string dirty = command_output(("git -C '" + dir + "' status --porcelain -uno 2>/dev/null").c_str());
  return dirty.empty() ? commit : commit + "-dirty";
}

std::string host_name() {
  char name[256] = {};
  if (gethostname(name, sizeof name - 1) != 0 || name[0] == '\0') return "unknown";
  return name;
}

std::string utc_now() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char text[32];
  std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return text;
}

std::string simd_paths() {
  std::string paths;
  if (cpu_has_avx2()) paths += "avx2";
  if (cpu_has_popcnt()) paths += std::string(paths.empty() ? "" : ", ") + "popcnt";
  return paths.empty() ? "none (x86-64 baseline)" : paths;
}

Json build_environment() {
  // Version, build type and the Ceres version are compiled into this file
  // from CMake (CMakeLists.txt): core does not link Ceres, but a SLAM result
  // depends on which Ceres solved it, so the build names it.
  return {{"version", FIREBOT_VERSION},
          {"git_commit", git_commit()},
          {"build_type", FIREBOT_BUILD_TYPE},
          {"compiler", std::string("GCC ") + __VERSION__},
          {"opencv", CV_VERSION},
          {"ceres", FIREBOT_CERES_VERSION},
          {"cpu", cpu_model()},
          {"cores", std::thread::hardware_concurrency()},
          {"simd", simd_paths()}};
}

long long peak_rss_bytes() {
  rusage usage{};
  if (getrusage(RUSAGE_SELF, &usage) != 0) return 0;
  return static_cast<long long>(usage.ru_maxrss) * 1024;  // Linux reports KiB
}

}  // namespace firebot
