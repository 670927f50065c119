#include "core/fault_injection.h"

#include <algorithm>
#include <atomic>
#include <csignal>
#include <cstdlib>
#include <mutex>
#include <optional>
#include <set>
#include <stdexcept>

#include <opencv2/core.hpp>

#include "core/error.h"

namespace firebot::faults {
namespace {

struct KindName {
  Kind kind;
  const char* name;
};
constexpr KindName kKinds[] = {{Kind::Frozen, "frozen"}, {Kind::Flat, "flat"},     {Kind::Drop, "drop"},
                               {Kind::Throw, "throw"},   {Kind::Sigint, "sigint"}, {Kind::Sigterm, "sigterm"}};

std::string valid_kinds() {
  std::string names;
  for (const KindName& k : kKinds) names += (names.empty() ? "" : ", ") + std::string(k.name);
  return names;
}

std::string trim(const std::string& s) {
  const auto first = s.find_first_not_of(" \t");
  if (first == std::string::npos) return "";
  return s.substr(first, s.find_last_not_of(" \t") - first + 1);
}

Fault parse_item(const std::string& item) {
  const std::string where = std::string(kEnvironmentVariable) + ": \"" + item + "\"";
  const auto at_sign = item.find('@');
  if (at_sign == std::string::npos) throw ConfigError(where + " is not KIND@PAIR (kinds: " + valid_kinds() + ")");
  const std::string name = trim(item.substr(0, at_sign));
  const std::string number = trim(item.substr(at_sign + 1));
  const auto kind = std::find_if(std::begin(kKinds), std::end(kKinds), [&](const KindName& k) { return name == k.name; });
  if (kind == std::end(kKinds)) throw ConfigError(where + ": unknown fault \"" + name + "\" (valid: " + valid_kinds() + ")");
  if (number.empty() || number.find_first_not_of("0123456789") != std::string::npos || number.size() > 12)
    throw ConfigError(where + ": the pair must be a non-negative integer index, got \"" + number + "\"");
  return {kind->kind, static_cast<std::size_t>(std::stoull(number))};
}

// The plan, guarded for the prefetching reader's thread. `any` lets the
// per-frame checks of a run without faults skip the lock.
struct State {
  std::mutex mutex;
  std::atomic<bool> loaded{false};
  std::optional<std::string> error;  // FIREBOT_FAULTS could not be parsed
  std::vector<Fault> faults;
  std::set<TimestampNs> armed_throws;
  std::atomic<bool> any{false};
};

State& state() {
  static State s;
  return s;
}

// Needs state().mutex held.
void load_from_environment(State& s) {
  if (s.loaded) return;
  s.loaded = true;
  const char* text = std::getenv(kEnvironmentVariable);
  if (!text) return;
  try {
    s.faults = parse(text);
  } catch (const ConfigError& e) {
    s.error = e.what();
  }
  s.any = !s.faults.empty();
}

void make_flat(Frame& frame) {
  if (frame.raw16.empty()) return;
  // A blacked-out core still reports a value; the mean keeps the frame in the
  // sensor's range, so only the missing contrast is the fault.
  const double level = cv::mean(frame.raw16)[0];
  frame.raw16.setTo(cv::Scalar(level));
  if (!frame.img8.empty()) frame.img8.setTo(cv::Scalar(cv::mean(frame.img8)[0]));
}

}  // namespace

std::string kind_name(Kind kind) {
  for (const KindName& k : kKinds)
    if (k.kind == kind) return k.name;
  return "?";
}

std::vector<Fault> parse(const std::string& text) {
  std::vector<Fault> faults;
  std::size_t begin = 0;
  while (begin <= text.size()) {
    const auto comma = std::min(text.find(',', begin), text.size());
    const std::string item = trim(text.substr(begin, comma - begin));
    if (!item.empty()) faults.push_back(parse_item(item));
    begin = comma + 1;
  }
  return faults;
}

const std::vector<Fault>& active() {
  State& s = state();
  std::lock_guard<std::mutex> lock(s.mutex);
  load_from_environment(s);
  if (s.error) throw ConfigError(*s.error);
  return s.faults;
}

std::vector<Fault> set_active(std::vector<Fault> faults) {
  State& s = state();
  std::lock_guard<std::mutex> lock(s.mutex);
  load_from_environment(s);
  std::swap(s.faults, faults);
  s.error.reset();
  s.armed_throws.clear();
  s.any = !s.faults.empty();
  return faults;
}

bool at(Kind kind, std::size_t pair) {
  State& s = state();
  if (s.loaded && !s.any.load(std::memory_order_relaxed)) return false;
  const auto& faults = active();
  return std::any_of(faults.begin(), faults.end(), [&](const Fault& f) { return f.kind == kind && f.pair == pair; });
}

void on_pair_loaded(StereoFrame& frame) {
  if (at(Kind::Flat, frame.index)) {
    make_flat(frame.left);
    make_flat(frame.right);
  }
  if (at(Kind::Throw, frame.index)) {
    State& s = state();
    std::lock_guard<std::mutex> lock(s.mutex);
    s.armed_throws.insert(frame.left.t_ns);
    s.armed_throws.insert(frame.right.t_ns);
  }
  if (at(Kind::Sigint, frame.index)) std::raise(SIGINT);
  if (at(Kind::Sigterm, frame.index)) std::raise(SIGTERM);
}

void throw_if_armed(const Frame& frame, const std::string& plugin) {
  State& s = state();
  if (!s.any.load(std::memory_order_relaxed)) return;
  {
    std::lock_guard<std::mutex> lock(s.mutex);
    if (!s.armed_throws.count(frame.t_ns)) return;
  }
  // Not a firebot::Error: a plugin's own exception (cv::Exception, bad_alloc)
  // is what this stands for.
  throw std::runtime_error("injected fault (" + std::string(kEnvironmentVariable) + "): " + plugin +
                           " threw on the frame at t = " + std::to_string(frame.t_ns) + " ns");
}

}  // namespace firebot::faults
