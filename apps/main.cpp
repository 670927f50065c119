// firebot: one executable, one subcommand per job (see `firebot --help`).
// Errors from the library are typed (core/error.h); they are printed as
// "error: ..." and give exit code 1. A bug (any other exception) gives 2.

#include <algorithm>
#include <exception>
#include <iostream>

#include "apps/commands.h"
#include "core/error.h"

int main(int argc, char** argv) {
  CLI::App app{"firebot: thermal stereo(-inertial) feature benchmark and SLAM toolkit"};
  app.set_version_flag("--version", "firebot 0.1.0");
  app.require_subcommand(1);
  firebot::cli::Action action;
  auto commands = firebot::cli::command_list();
  std::sort(commands.begin(), commands.end(), [](const auto& a, const auto& b) { return a.name < b.name; });
  for (const auto& command : commands) command.add(app, action);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  try {
    return action ? action() : 0;
  } catch (const firebot::Error& e) {
    std::cerr << "error: " << e.what() << '\n';
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "error: internal error (please report): " << e.what() << '\n';
    return 2;
  }
}
