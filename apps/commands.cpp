#include "apps/commands.h"

namespace firebot::cli {

std::vector<CommandEntry>& command_list() {
  static std::vector<CommandEntry> commands;
  return commands;
}

}  // namespace firebot::cli
