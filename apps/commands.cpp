#include "apps/commands.h"

#include <algorithm>
#include <map>

namespace firebot::cli {

std::vector<CommandEntry>& command_list() {
  static std::vector<CommandEntry> commands;
  return commands;
}

std::vector<CommandEntry>& child_command_list(const std::string& parent) {
  static std::map<std::string, std::vector<CommandEntry>> children;
  return children[parent];
}

void add_child_commands(const std::string& parent, CLI::App& parent_app, Action& action) {
  auto children = child_command_list(parent);
  std::sort(children.begin(), children.end(), [](const auto& a, const auto& b) { return a.name < b.name; });
  for (const auto& child : children) child.add(parent_app, action);
}

}  // namespace firebot::cli
