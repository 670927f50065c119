#pragma once
// Fault injection for developers: makes a long run meet, at chosen stereo
// pairs, the faults a real recording or a real robot produces, so that the
// paths that handle them are tested end to end (tests/fault_injection_test.sh).
//
//   FIREBOT_FAULTS="frozen@12,flat@20,drop@30,throw@40,sigint@50" firebot slam ...
//
// Each item is KIND@PAIR, PAIR being the pair's index in the whole sequence
// (the `index` of the run files' frames, not the position in a --first/--stride
// selection):
//   frozen   the pair repeats the images of the pair before it (a camera that
//            stopped updating: the thermal core's frozen-frame case)
//   flat     both images are one constant value (a blacked-out camera)
//   drop     the pair never arrives (left out of every frame selection)
//   throw    the feature extractor throws std::runtime_error on that pair's
//            frames (an exception inside a plugin, which the CLI treats as a
//            bug: exit 2, outputs written with "completed": false)
//   sigint   SIGINT / SIGTERM is raised when the pair is loaded (the SLAM
//   sigterm  loads a few pairs ahead, so it stops a few pairs earlier)
// Unset or empty: nothing is injected, and every check is one relaxed load.

#include <cstddef>
#include <string>
#include <vector>

#include "core/frame.h"

namespace firebot::faults {

enum class Kind { Frozen, Flat, Drop, Throw, Sigint, Sigterm };

struct Fault {
  Kind kind;
  std::size_t pair;
};

// The environment variable read by active().
inline constexpr const char* kEnvironmentVariable = "FIREBOT_FAULTS";

// Parses "KIND@PAIR[,KIND@PAIR...]" (spaces allowed around items). Throws
// ConfigError naming FIREBOT_FAULTS, the item and the valid kinds.
std::vector<Fault> parse(const std::string& text);

// The faults of FIREBOT_FAULTS, parsed on the first call (thread-safe);
// a malformed value throws ConfigError on every call.
const std::vector<Fault>& active();

// Replaces the active faults (tests); returns the previous ones.
std::vector<Fault> set_active(std::vector<Fault> faults);

// Whether `kind` is injected at sequence pair `pair`.
bool at(Kind kind, std::size_t pair);

// The dataset reader calls this for every pair it loads (after it has
// loaded the pair before instead for `frozen`): applies flat and the
// signals, and arms `throw` for the pair's timestamps.
void on_pair_loaded(StereoFrame& frame);

// Called by the feature pipeline for each frame it processes: throws the
// injected plugin exception when the frame's timestamp was armed.
void throw_if_armed(const Frame& frame, const std::string& plugin);

std::string kind_name(Kind kind);

}  // namespace firebot::faults
