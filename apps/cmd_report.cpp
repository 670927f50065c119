// `firebot report RUN.json [RUN.json ...] --out DIR`: the thesis's tables and
// figures (sec. 5.4) from benchmark run files, as DIR/report.md and one
// self-contained DIR/report.html (see reports/report.h).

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
  for (const auto& path : args.runs) runs.push_back(report::load_run_file(path));
  const report::ReportFiles files = report::write_report(runs, args.out);
  std::printf("wrote %s\nwrote %s\n", files.markdown.string().c_str(), files.html.string().c_str());
  return 0;
}

void add_report_command(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand(
      "report", "Markdown + self-contained HTML report (tables 10-14, figs. 5.14-5.19) from `firebot bench` run files");
  auto args = std::make_shared<ReportArgs>();
  cmd->add_option("runs", args->runs,
                  "Run files (schema firebot.bench/1), merged in this order: a later file wins on the same dataset x "
                  "pipeline. Give datasets from the coldest to the hottest to read the change plots as in the thesis")
      ->required();
  cmd->add_option("--out", args->out, "Output folder for report.md and report.html (created)")->required();
  cmd->callback([&action, args] { action = [args] { return run(*args); }; });
}

const CommandRegistrar kRegister("report", add_report_command);

}  // namespace
}  // namespace firebot::cli
