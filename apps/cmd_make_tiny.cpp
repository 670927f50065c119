// `firebot make-tiny`: writes the tiny synthetic sequence used by the tests
// and the README's main command (until the garage simulator replaces it).

#include <iostream>

#include "apps/commands.h"
#include "datasets/tiny_sequence.h"

namespace firebot::cli {

namespace {

void add_make_tiny_command(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("make-tiny", "Write a tiny synthetic thermal stereo sequence (ASL layout)");
  auto out = std::make_shared<std::string>();
  auto options = std::make_shared<TinySequenceOptions>();
  cmd->add_option("--out", *out, "Output sequence folder")->required();
  cmd->add_option("--pairs", options->pairs, "Number of stereo pairs")->check(CLI::Range(1, 10000));
  cmd->add_option("--bit-depth", options->bit_depth, "8 or 16")->check(CLI::IsMember({8, 16}));
  cmd->add_option("--seed", options->seed, "Noise seed");
  cmd->callback([&action, out, options] {
    action = [out, options] {
      write_tiny_sequence(*out, *options);
      std::cout << "make-tiny: wrote " << options->pairs << " pairs to " << *out << '\n';
      return 0;
    };
  });
}

const CommandRegistrar kRegisterMakeTiny("make-tiny", add_make_tiny_command);

}  // namespace
}  // namespace firebot::cli
