// firebot: one executable, one subcommand per job (see `firebot --help`).
// Exit codes (apps/usage.h, README "Exit codes"): 0 done, 1 a bad input
// (firebot::Error, core/error.h), 2 a bug (any other exception), 3 a
// regression against a baseline, 64 a usage error, 128 + N stopped by signal N.

#include <algorithm>
#include <cstdlib>
#include <exception>
#include <iostream>
#include <stdexcept>

#include "apps/commands.h"
#include "apps/usage.h"
#include "core/allocator.h"
#include "core/error.h"
#include "core/fault_injection.h"
#include "core/run_environment.h"

namespace {

// `firebot --version`: the version and the environment block the run files
// record (core/run_environment.h), so a user can quote the build in a report.
std::string version_text() {
  const firebot::Json environment = firebot::build_environment();
  std::string text = "firebot " + environment.at("version").get<std::string>();
  for (const auto& [key, value] : environment.items())
    if (key != "version") text += "\n" + key + ": " + (value.is_string() ? value.get<std::string>() : value.dump());
  return text;
}

// Any CLI11 parse error other than --help / --version: one "error:" line and
// the usage exit code, not CLI11's own codes (100-127).
int usage_error(const std::string& message, const std::string& command) {
  std::cerr << "error: " << message << "; see '" << command << " --help'\n";
  return firebot::cli::kExitUsage;
}

// A leftover FIREBOT_FAULTS must not pass unnoticed: say what is injected,
// and refuse a malformed value before any work starts.
void warn_about_injected_faults() {
  const auto& faults = firebot::faults::active();
  if (faults.empty()) return;
  std::cerr << "warning: " << firebot::faults::kEnvironmentVariable << " is set, injecting:";
  for (const auto& f : faults) std::cerr << ' ' << firebot::faults::kind_name(f.kind) << '@' << f.pair;
  std::cerr << '\n';
}

}  // namespace

int main(int argc, char** argv) {
  using namespace firebot::cli;
  firebot::keep_freed_memory_for_reuse();  // before any image is allocated (core/allocator.h)
  CLI::App app{"firebot: thermal stereo(-inertial) feature benchmark and SLAM toolkit"};
  app.name("firebot");
  app.set_version_flag("--version", version_text, "Print the version and the build (commit, compiler, libraries, SIMD)");
  app.require_subcommand(1);
  Action action;
  auto commands = command_list();
  std::sort(commands.begin(), commands.end(), [](const auto& a, const auto& b) { return a.name < b.name; });
  for (const auto& command : commands) command.add(app, action);

  const std::vector<std::string> args(argv + 1, argv + argc);
  const UsageCheck usage = check_usage(app, args);
  if (!usage.error.empty()) {
    std::cerr << "error: " << usage.error << '\n';
    return kExitUsage;
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    if (e.get_name() == "RequiredError" && app.get_subcommands().empty())
      return usage_error("a command is required (a subcommand: firebot COMMAND ...)", "firebot");
    return usage_error(e.what(), usage.command);
  }
  try {
    // A test hook for exit code 2, which no correct input can reach: the
    // end-to-end test checks that a bug is reported as one.
    if (std::getenv("FIREBOT_TEST_INTERNAL_ERROR")) throw std::logic_error("FIREBOT_TEST_INTERNAL_ERROR is set");
    warn_about_injected_faults();
    return action ? action() : kExitOk;
  } catch (const firebot::Error& e) {
    std::cerr << "error: " << e.what() << '\n';
    return kExitInputError;
  } catch (const std::exception& e) {
    std::cerr << "error: internal error (please report): " << e.what() << '\n';
    return kExitInternalError;
  }
}
