// `firebot report RUN.json [RUN.json ...] [SLAM_OUT ...] --out DIR`: the
// thesis's tables and figures (sec. 5.4) from benchmark run files, and a SLAM
// section from `firebot slam` output folders (a folder holding slam.json, or
// the slam.json file), as DIR/report.md and one self-contained
// DIR/report.html (see reports/report.h).

#include <cstdio>
#include <memory>

#include "apps/commands.h"
#include "reports/report.h"

namespace firebot::cli {
namespace {

struct ReportArgs {
  std::vector<std::string> runs;
  std::string out;
};

int run(const ReportArgs& args) {
  std::vector<report::RunFile> runs;
  std::vector<report::SlamRun> slam_runs;
  for (const auto& path : args.runs) {
    if (report::is_slam_output(path))
      slam_runs.push_back(report::load_slam_run(path));
    else
      runs.push_back(report::load_run_file(path));
  }
  const report::ReportFiles files = report::write_report(runs, slam_runs, args.out);
  std::printf("wrote %s\nwrote %s\n", files.markdown.string().c_str(), files.html.string().c_str());
  return 0;
}

void add_report_command(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand(
      "report",
      "Markdown + self-contained HTML report (tables 10-14, figs. 5.14-5.19) from `firebot bench` run files, and "
      "`firebot slam` outputs");
  auto args = std::make_shared<ReportArgs>();
  cmd->add_option("runs", args->runs,
                  "Run files (schema firebot.bench/1), merged in this order: a later file wins on the same dataset x "
                  "pipeline. Give datasets from the coldest to the hottest to read the change plots as in the thesis. A "
                  "folder holding slam.json (firebot slam --out), or a slam.json, adds the SLAM section (with "
                  "eval.json, eval.svg and eval_map.json found beside it)")
      ->required();
  cmd->add_option("--out", args->out, "Output folder for report.md and report.html (created)")->required();
  cmd->callback([&action, args] { action = [args] { return run(*args); }; });
}

const CommandRegistrar kRegisterReport("report", add_report_command);

}  // namespace
}  // namespace firebot::cli
