// `firebot sweep SWEEP.json --emit slurm|shell --out DIR`: the sweep file
// turned into task scripts (apps/sweep.h), for Slurm or for one machine.
//
// Exit codes: 0 written, 1 a malformed sweep file or a missing dataset or
// config (nothing written).

#include <cstdio>
#include <memory>

#include "apps/commands.h"
#include "apps/sweep.h"
#include "core/error.h"

namespace firebot::cli {
namespace fs = std::filesystem;
namespace {

struct SweepArgs {
  std::string sweep;
  std::string emit = "shell";
  std::string out;
  std::string firebot;  // empty: this binary
};

int run(const SweepArgs& args) {
  const fs::path out = fs::absolute(args.out).lexically_normal();
  std::error_code ec;
  const fs::path firebot = args.firebot.empty() ? fs::read_symlink("/proc/self/exe", ec) : fs::absolute(args.firebot);
  if (firebot.empty()) throw ConfigError("sweep: cannot tell where this binary is; give --firebot PATH");
  const SweepPlan plan = plan_sweep(args.sweep, out);
  const fs::path script = write_sweep(plan, out, args.emit, firebot);
  std::printf("sweep: %zu simulate, %zu bench and %zu slam task(s), %zu finish step(s) -> %s\n", plan.simulate.size(),
              plan.bench.size(), plan.slam.size(), plan.finish.size(), (out / "tasks.sh").c_str());
  if (args.emit == "slurm")
    std::printf("start it with: bash %s   (again after a failure: it submits only what is missing)\n", script.c_str());
  else
    std::printf("start it with: JOBS=1 bash %s   (again after a failure or a kill: it resumes)\n", script.c_str());
  return 0;
}

void add_sweep_command(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("sweep",
                                 "Turn a sweep file (datasets or simulator presets x seeds, bench configs with grids "
                                 "and shards, SLAM configs) into Slurm array jobs or a script for one machine");
  auto args = std::make_shared<SweepArgs>();
  cmd->add_option("sweep", args->sweep, "Sweep file (JSON, schema firebot.sweep/1)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--emit", args->emit, "slurm: submit.sh with sbatch arrays; shell: run_all.sh")
      ->capture_default_str()
      ->check(CLI::IsMember({"slurm", "shell"}));
  cmd->add_option("--out", args->out, "Sweep folder: tasks.sh, the script, data/, runs/, slam/, logs/, report/")
      ->required();
  cmd->add_option("--firebot", args->firebot,
                  "Binary the tasks run (default: this one; on a cluster, a path every node sees)");
  cmd->callback([&action, args] { action = [args] { return run(*args); }; });
}

const CommandRegistrar kRegisterSweep("sweep", add_sweep_command);

}  // namespace
}  // namespace firebot::cli
