// `firebot plugins`: every registered extractor, descriptor and matcher with
// its parameters and defaults, as text or JSON.

#include <iostream>

#include "apps/commands.h"
#include "features/features.h"
#include "core/registry.h"

namespace firebot::cli {
namespace {

template <class T>
Json registry_json() {
  Json list = Json::array();
  for (const auto& [name, entry] : Registry<T>::instance().entries())
    list.push_back({{"name", name}, {"summary", entry.summary}, {"params", schema_to_json(entry.params)}});
  return list;
}

template <class T>
void print_registry(const char* title) {
  std::cout << title << ":\n";
  for (const auto& [name, entry] : Registry<T>::instance().entries()) {
    std::cout << "  " << name << "  -  " << entry.summary << '\n';
    for (const auto& spec : entry.params)
      std::cout << "      " << spec.name << " (" << param_type_name(spec.default_value)
                << ", default " << spec.default_value.dump() << ")  " << spec.help << '\n';
  }
}

void add_plugins_command(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("plugins", "List the registered feature plugins with their parameters");
  auto json = std::make_shared<bool>(false);
  cmd->add_flag("--json", *json, "Print as JSON");
  cmd->callback([&action, json] {
    action = [json] {
      if (*json) {
        const Json all = {{"extractors", registry_json<Extractor>()},
                          {"descriptors", registry_json<Descriptor>()},
                          {"matchers", registry_json<Matcher>()}};
        std::cout << all.dump(2) << '\n';
      } else {
        print_registry<Extractor>("extractors");
        print_registry<Descriptor>("descriptors");
        print_registry<Matcher>("matchers");
      }
      return 0;
    };
  });
}

const CommandRegistrar kRegisterPlugins("plugins", add_plugins_command);

}  // namespace
}  // namespace firebot::cli
