// `firebot view OUT_DIR`: the operator view over a finished (or interrupted)
// `firebot slam` run: map, trajectory, keyframes, the per-frame states of
// slam.json and, where found, the ground truth and eval.json, with a time
// slider that replays the run (view/view_server.h, web/). Serves until
// Ctrl-C (or --seconds).
//
// Exit codes: 0 after --seconds, 128 + signal when stopped, 1 on an error
// (not an output folder, the address cannot be bound).

#include <iostream>

#include "apps/commands.h"
#include "apps/view_session.h"
#include "view/run_folder.h"

namespace firebot::cli {
namespace {

struct ViewCommandArgs {
  std::string folder;
  std::string groundtruth;
  double seconds = -1;
  ViewArgs view;
};

int run(const ViewCommandArgs& args) {
  view::RunFolder folder(args.folder, args.groundtruth, true);
  auto server = start_view_server(args.view, nullptr, &folder, "view");
  std::cerr << "view: serving " << folder.files().size() << " file(s) of " << args.folder;
  if (!folder.groundtruth_source().empty())
    std::cerr << ", ground truth " << folder.groundtruth_source().string() << " (aligned by "
              << folder.groundtruth_alignment() << ")";
  std::cerr << "; Ctrl-C stops\n";
  const int signal = serve_until_stopped(args.seconds);
  server->stop();
  return signal ? 128 + signal : 0;
}

void add_view_command(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("view", "Operator view in the browser over a `firebot slam` output folder: "
                                         "3D map, trajectory, plan view, replay slider");
  auto args = std::make_shared<ViewCommandArgs>();
  cmd->add_option("folder", args->folder, "The --out folder of `firebot slam` (map.ply, trajectory.tum, slam.json)")
      ->required();
  cmd->add_option("--groundtruth", args->groundtruth,
                  "Ground truth of the left camera (TUM or ASL) to draw beside the estimate (default: the one "
                  "eval.json names, else the dataset's groundtruth.tum)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--seconds", args->seconds, "Serve this long, then exit 0 (default: until Ctrl-C)");
  add_view_options(*cmd, args->view);
  cmd->callback([&action, args] { action = [args] { return run(*args); }; });
}

CommandRegistrar registrar("view", add_view_command);

}  // namespace
}  // namespace firebot::cli
