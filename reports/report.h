#pragma once
// `firebot report`: benchmark run files (reports/README.md) turned into
// out_dir/report.md and one self-contained out_dir/report.html (inline SVG,
// no scripts, no network) with the thesis's views of sec. 5.4: the results
// table per dataset (tables 10-12), keypoints per extractor (fig. 5.14), rate
// metrics (fig. 5.15), the change of the rates between datasets (figs.
// 5.16-5.17), mean entropy (fig. 5.18), FPS (fig. 5.19) and the ranking of the
// top candidates (tables 13-14, rule in reports/scoring.h), followed by the
// environment and protocol of every run. Both files hold the same tables; the
// Markdown gives each plot's numbers as a table.
//
// SLAM output folders (reports/slam_run.h) add a section "SLAM runs" before
// the runs' environment: frames tracked / frozen / lost, maps, keyframes and
// points, trajectory accuracy (ATE, RPE per delta of eval.json), map
// accuracy (eval_map.json), time per frame (median, mean, p90, max, stage
// medians, peak RSS) and each run's trajectory plot (eval.svg inline in the
// HTML, copied beside report.md as slam-<n>-trajectory.svg). Without SLAM
// runs the report is exactly the benchmark report; without run files it
// holds the SLAM section only.

#include <filesystem>
#include <vector>

#include "reports/run_file.h"
#include "reports/slam_run.h"

namespace firebot::report {

struct ReportFiles {
  std::filesystem::path markdown;
  std::filesystem::path html;
};

// Runs are merged in the order given (a later file wins on the same dataset x
// pipeline). Creates out_dir. ConfigError when `runs` is empty; DataError when
// a run is invalid (see validate_run) or a file cannot be written.
ReportFiles write_report(const std::vector<RunFile>& runs, const std::filesystem::path& out_dir);
// The same with SLAM runs, in the order given; ConfigError when both lists
// are empty.
ReportFiles write_report(const std::vector<RunFile>& runs, const std::vector<SlamRun>& slam_runs,
                         const std::filesystem::path& out_dir);

}  // namespace firebot::report
