#pragma once
// Each subcommand of `firebot` lives in its own apps/cmd_<name>.cpp: it
// declares its options on a CLI11 subcommand and sets the function that runs
// it after parsing (parse -> check -> run; the work itself is a library call
// that tests call too). A file registers its subcommand with a static
// CommandRegistrar, so adding a subcommand needs no edit anywhere else.

#include <CLI/CLI.hpp>
#include <functional>
#include <string>
#include <vector>

namespace firebot::cli {

using Action = std::function<int()>;  // returns the exit code
// Adds a subcommand to `app`; when it is chosen, sets `action`.
using CommandAdder = void (*)(CLI::App& app, Action& action);

struct CommandEntry {
  std::string name;  // sorts the --help listing
  CommandAdder add;
};

std::vector<CommandEntry>& command_list();

// Subcommands of a subcommand (`firebot calib stereo`), each in its own
// apps/cmd_<parent>_<name>.cpp too: the parent's adder calls
// add_child_commands(parent, its CLI::App, action) once it has made its App.
std::vector<CommandEntry>& child_command_list(const std::string& parent);
void add_child_commands(const std::string& parent, CLI::App& parent_app, Action& action);

struct CommandRegistrar {
  CommandRegistrar(std::string name, CommandAdder add) { command_list().push_back({std::move(name), add}); }
};

struct ChildCommandRegistrar {
  ChildCommandRegistrar(const std::string& parent, std::string name, CommandAdder add) {
    child_command_list(parent).push_back({std::move(name), add});
  }
};

}  // namespace firebot::cli
