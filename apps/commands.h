#pragma once
// Each subcommand of `firebot` lives in its own apps/cmd_<name>.cpp: it
// declares its options on a CLI11 subcommand and returns the function that
// runs it after parsing (parse -> check -> run, the work itself is a library
// call that tests call too).

#include <CLI/CLI.hpp>
#include <functional>

namespace firebot::cli {

using Action = std::function<int()>;  // returns the exit code

// Each adder registers its subcommand and sets `action` when it is chosen.
void add_plugins_command(CLI::App& app, Action& action);
void add_agc_command(CLI::App& app, Action& action);
void add_calib_command(CLI::App& app, Action& action);
void add_make_tiny_command(CLI::App& app, Action& action);

}  // namespace firebot::cli
