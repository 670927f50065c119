#pragma once
// Usage errors of the `firebot` command line and the exit codes of the
// program, in one place so the README's table can be checked against it.
//
// CLI11 alone reports a mistyped subcommand as "A subcommand is required"
// (the word is taken as an extra argument, and the missing subcommand is
// checked first), answers `firebot typo --help` with the top-level help and
// exit 0, and exits with its own codes (100-127). So before CLI11 parses,
// the arguments are walked along the command tree here: the first word or
// option that names nothing is reported with the nearest valid name.

#include <CLI/CLI.hpp>
#include <string>
#include <vector>

namespace firebot::cli {

// Every code `firebot` returns (README, "Exit codes").
enum ExitCode : int {
  kExitOk = 0,
  kExitInputError = 1,     // a bad input file, config or value (firebot::Error)
  kExitInternalError = 2,  // a bug: any other exception
  kExitRegression = 3,     // `bench` / `slam` against a baseline: a metric got worse
  kExitUsage = 64,         // the command line itself (sysexits' EX_USAGE)
  // 128 + N: stopped by signal N (130 SIGINT, 143 SIGTERM; `firebot slam`, `bench`)
};

struct UsageCheck {
  std::string error;    // "" when the command line names only known things
  std::string command;  // the deepest command named, e.g. "firebot vocab train"
};

// Walks `args` (without argv[0]) along `app`'s subcommands and options.
UsageCheck check_usage(const CLI::App& app, const std::vector<std::string>& args);

// Names as typed on the command line: subcommands, and "--long" / "-s"
// option names (for suggestions and shell completion).
std::vector<std::string> subcommand_names(const CLI::App& app);
std::vector<std::string> option_names(const CLI::App& app);

}  // namespace firebot::cli
