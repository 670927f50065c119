#pragma once
// `firebot sweep SWEEP.json --emit slurm|shell --out DIR`: a sweep file
// (schema firebot.sweep/1, README "Running large sweeps") names datasets or
// simulator presets x seeds to generate, benchmark configs with parameter
// grids and shard counts, and SLAM configs; this turns it into shell scripts
// that run the work as independent tasks, on Slurm (an sbatch array per
// stage, then one dependent merge + report job) or on one machine. No
// scheduler of our own: every task is one firebot command, and a task whose
// output exists and validates is skipped, so running the scripts again
// resumes a sweep.

#include <filesystem>
#include <string>
#include <vector>

#include "core/params.h"

namespace firebot::cli {

// One command of a stage, with the file or folder that shows it done.
struct SweepTask {
  std::string name;     // for logs: "bench thesis shard 2/8"
  std::string command;  // a shell command line (quoted)
  std::string done;     // a shell test that succeeds when the task's output is complete
  int cpus = 1;
};

struct SweepPlan {
  std::vector<SweepTask> simulate;                            // stage 1: sequences to generate
  std::vector<SweepTask> bench;                               // stage 2: benchmark shards ...
  std::vector<SweepTask> slam;                                // ... and SLAM runs, each after every sequence exists
  std::vector<std::string> finish;                            // stage 3: merges and the report, in order
  Json slurm;                                                 // the sweep's "slurm" block, defaults filled in
  std::vector<std::pair<std::filesystem::path, Json>> files;  // the grid's configs and the SLAM run list, to write
};

// Reads and checks the sweep file (ConfigError naming it and the key); paths
// in it are relative to its folder; `out` is the sweep folder (absolute).
SweepPlan plan_sweep(const std::filesystem::path& sweep_file, const std::filesystem::path& out);

// Writes DIR/tasks.sh (count / done / run / finish of the stages), the grid's
// configs and DIR/submit.sh (slurm) or DIR/run_all.sh (shell); returns the
// script to start.
// `firebot` is the binary the scripts call (absolute; $FIREBOT overrides it).
std::filesystem::path write_sweep(const SweepPlan& plan, const std::filesystem::path& out, const std::string& emit,
                                  const std::filesystem::path& firebot);

// Single-quotes a word for a POSIX shell.
std::string shell_quote(const std::string& word);

}  // namespace firebot::cli
