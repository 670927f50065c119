#include "apps/usage.h"

#include <cctype>

#include "core/suggest.h"

namespace firebot::cli {
namespace {

// "-5" and "-0.1" are values (a negative seed, an offset), not options.
bool looks_like_option(const std::string& arg) {
  if (arg.size() < 2 || arg[0] != '-') return false;
  const char next = arg[1];
  return !(std::isdigit(static_cast<unsigned char>(next)) || next == '.');
}

const CLI::App* find_subcommand(const CLI::App& app, const std::string& name) {
  for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; }))
    if (sub->check_name(name)) return sub;
  return nullptr;
}

std::string comma_joined(const std::vector<std::string>& names) {
  std::string text;
  for (const auto& n : names) text += (text.empty() ? "" : ", ") + n;
  return text;
}

}  // namespace

std::vector<std::string> subcommand_names(const CLI::App& app) {
  std::vector<std::string> names;
  for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; }))
    names.push_back(sub->get_name());
  return names;
}

std::vector<std::string> option_names(const CLI::App& app) {
  std::vector<std::string> names;
  for (const CLI::Option* opt : app.get_options()) {
    for (const auto& l : opt->get_lnames()) names.push_back("--" + l);
    for (const auto& s : opt->get_snames()) names.push_back("-" + s);
  }
  return names;
}

UsageCheck check_usage(const CLI::App& app, const std::vector<std::string>& args) {
  UsageCheck check;
  const CLI::App* current = &app;
  check.command = app.get_name();
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& arg = args[i];
    if (arg == "--") break;  // everything after is positional
    if (looks_like_option(arg)) {
      const std::string name = arg.substr(0, arg.find('='));
      const CLI::Option* opt = current->get_option_no_throw(name);
      if (!opt) {
        check.error = "unknown option '" + name + "' for '" + check.command + "'" +
                      did_you_mean(name, option_names(*current)) + "; see '" + check.command + " --help'";
        return check;
      }
      if (arg.find('=') != std::string::npos || opt->get_items_expected_max() == 0) continue;  // flag or --x=v
      // The option's value(s): one, or for a repeatable option every word up
      // to the next option or subcommand (CLI11 does the same).
      const bool many = opt->get_items_expected_max() > 1;
      do ++i;
      while (many && i + 1 < args.size() && !looks_like_option(args[i + 1]) && !find_subcommand(*current, args[i + 1]));
      continue;
    }
    if (const CLI::App* sub = find_subcommand(*current, arg)) {
      current = sub;
      check.command += " " + sub->get_name();
      continue;
    }
    // A word where only a subcommand can stand (no positionals here): a
    // mistyped or unknown command. Elsewhere it is a positional argument.
    const bool wants_subcommand = current->get_require_subcommand_min() > 0 &&
                                  current->get_options([](const CLI::Option* o) { return o->get_positional(); }).empty();
    if (wants_subcommand) {
      const auto names = subcommand_names(*current);
      const std::string suggestion = did_you_mean(arg, names);
      const std::string where = current == &app ? "" : " of '" + check.command + "'";
      check.error = "unknown command '" + arg + "'" + where +
                    (suggestion.empty() ? " (commands: " + comma_joined(names) + ")" : suggestion);
      return check;
    }
  }
  return check;
}

}  // namespace firebot::cli
