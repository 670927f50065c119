// `firebot doctor [--out DIR] [--dataset DIR...] [--print-manifest]`: checks
// what a run needs before a long run finds out: the shipped data files and
// their checksums (data_manifest.txt), write access and free disk in the
// output folder, the CPU's SIMD paths, and with --dataset a dry run of the
// reader over a whole sequence that lists every problem at once
// (datasets/sequence_check.h). Each problem says what to do. Exit 0 when all
// is well, 1 otherwise.

#include <algorithm>
#include <fstream>
#include <iostream>
#include <sstream>

#include "apps/commands.h"
#include "apps/usage.h"
#include "core/cpu_features.h"
#include "core/data_paths.h"
#include "core/error.h"
#include "core/run_environment.h"
#include "datasets/sequence_check.h"
#include "datasets/sim/simulator.h"

namespace firebot::cli {
namespace {

namespace fs = std::filesystem;

struct DoctorArgs {
  std::string out = ".";
  std::vector<std::string> datasets;
  bool print_manifest = false;
};

// Prints each check as it is made and counts the failures.
struct Report {
  int problems = 0;
  void section(const std::string& title) { std::cout << title << '\n'; }
  void ok(const std::string& what) { std::cout << "  ok    " << what << '\n'; }
  void note(const std::string& what) { std::cout << "  note  " << what << '\n'; }
  void fail(const std::string& what, const std::string& fix = "") {
    ++problems;
    std::cout << "  FAIL  " << what << (fix.empty() ? "" : "\n        fix: " + fix) << '\n';
  }
};

struct ManifestEntry {
  std::string checksum;
  fs::path file;  // relative to a data root
};

// data_manifest.txt: "<checksum>  <relative path>" per line, '#' comments.
std::vector<ManifestEntry> read_manifest(const fs::path& file) {
  std::ifstream in(file);
  if (!in) throw DataError(file, "cannot open");
  std::vector<ManifestEntry> entries;
  std::string line;
  for (std::size_t number = 1; std::getline(in, line); ++number) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    ManifestEntry entry;
    std::string path;
    if (!(fields >> entry.checksum >> path)) throw DataError(file, number, "expected \"CHECKSUM  PATH\"");
    entry.file = path;
    entries.push_back(entry);
  }
  return entries;
}

void check_data_files(Report& report) {
  report.section("data files (data_manifest.txt)");
  std::vector<ManifestEntry> manifest;
  try {
    const fs::path file = find_data_file("data_manifest.txt");
    manifest = read_manifest(file);
    report.ok("manifest " + file.string());
  } catch (const Error& e) {
    report.fail(e.what(), "reinstall (`cmake --install build/release --prefix PREFIX`) or run from the build tree");
    return;
  }
  for (const auto& entry : manifest) {
    fs::path found;
    try {
      found = find_data_file(entry.file);
    } catch (const Error& e) {
      report.fail(e.what(), "restore it (`git checkout -- " + entry.file.string() + "`) or reinstall");
      continue;
    }
    const std::string actual = file_checksum(found);
    if (actual == entry.checksum) report.ok(found.string());
    else
      report.fail(found.string() + ": checksum " + actual + ", the manifest says " + entry.checksum +
                      " (modified or damaged)",
                  "restore the shipped file (`git checkout -- " + entry.file.string() +
                      "` or reinstall); after a deliberate change regenerate the manifest (README)");
  }
  report.note("no vocabulary is shipped: loop closing and map merging need one (`firebot vocab train`)");
}

// Upper bounds on disk of the main job's 200 simulated pairs and of a whole
// drive, the largest over the garage presets: uncompressed 16-bit pairs plus
// the depth maps (PNG compresses them, so the real size is smaller). Each
// simulator is built once: building one (its scene) is most of doctor's time.
struct SimulationBytes {
  std::uintmax_t main_job = 0, whole_drive = 0;
};

SimulationBytes simulation_bytes() {
  SimulationBytes most;
  for (const auto& preset : sim::preset_names()) {
    if (preset == "tiny") continue;
    const sim::Simulator simulator(sim::resolve_options(preset, Json::object()));
    const auto& o = simulator.options();
    const std::uintmax_t pixels = static_cast<std::uintmax_t>(o.width) * static_cast<std::uintmax_t>(o.height);
    const auto drive = static_cast<std::uintmax_t>(simulator.frame_count());
    auto bytes = [&](std::uintmax_t pairs) {
      const std::uintmax_t depth_maps = o.depth_every > 0 ? pairs / static_cast<std::uintmax_t>(o.depth_every) : 0;
      return pairs * 2 * pixels * 2 + depth_maps * pixels * 2;
    };
    most.main_job = std::max(most.main_job, bytes(std::min<std::uintmax_t>(drive, 200)));
    most.whole_drive = std::max(most.whole_drive, bytes(drive));
  }
  return most;
}

std::string gigabytes(std::uintmax_t bytes) {
  std::ostringstream text;
  text.precision(3);
  text << static_cast<double>(bytes) / 1e9 << " GB";
  return text.str();
}

void check_output_folder(const fs::path& out, Report& report) {
  report.section("output folder " + out.string());
  // The folder may not exist yet (runs create it): check the nearest parent that does.
  fs::path existing = fs::absolute(out);
  std::error_code ec;
  while (!fs::exists(existing, ec) && existing.has_parent_path() && existing != existing.parent_path())
    existing = existing.parent_path();
  const fs::path probe = existing / ".firebot-doctor-probe";
  {
    std::ofstream file(probe);
    file << "probe";
    if (file) report.ok("writable (" + existing.string() + ")");
    else report.fail(existing.string() + ": cannot write here", "choose another --out, or fix the permissions");
  }
  fs::remove(probe, ec);
  const fs::space_info space = fs::space(existing, ec);
  if (ec) {
    report.fail(existing.string() + ": cannot read the free space (" + ec.message() + ")");
    return;
  }
  // The main job (scripts/run.sh) simulates 200 pairs: without room for them
  // nothing runs. A whole drive (`simulate --frames 0`) is only sometimes
  // wanted, so lacking room for it is a warning.
  const SimulationBytes sizes = simulation_bytes();
  const std::uintmax_t main_job = sizes.main_job;
  const std::uintmax_t whole_drive = sizes.whole_drive;
  const std::string free_text = gigabytes(space.available) + " free";
  if (space.available < main_job)
    report.fail(free_text + "; 200 simulated pairs (scripts/run.sh) take up to " + gigabytes(main_job),
                "free some space, or write elsewhere (--out)");
  else if (space.available < whole_drive)
    report.note(free_text + "; a whole simulated drive (`simulate --frames 0`) takes up to " + gigabytes(whole_drive) +
                ": simulate fewer pairs (--frames N) or write elsewhere");
  else report.ok(free_text + "; a whole simulated drive takes up to " + gigabytes(whole_drive));
}

void check_cpu(Report& report) {
  report.section("CPU " + cpu_model());
  // Not a failure: every SIMD path has a portable fallback, only slower.
  if (cpu_has_avx2() && cpu_has_popcnt()) report.ok("SIMD paths: " + simd_paths());
  else report.note("SIMD paths: " + simd_paths() + ": SURF, Hamming and L2 matching take their slower portable code");
}

void check_dataset(const fs::path& root, Report& report) {
  report.section("dataset " + root.string());
  const SequenceCheck check = check_sequence(root);
  if (check.pairs > 0)
    report.ok(std::to_string(check.pairs) + " pairs, " + std::to_string(check.bit_depth) + "-bit, " +
              std::to_string(check.imu_samples) + " IMU samples");
  for (const auto& problem : check.problems) report.fail(problem);
  for (const auto& note : check.notes) report.note(note);
}

int print_manifest() {
  std::ifstream in(find_data_file("data_manifest.txt"));
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream fields(line);
    std::string checksum, path;
    if (line.empty() || line[0] == '#' || !(fields >> checksum >> path)) std::cout << line << '\n';
    else std::cout << file_checksum(find_data_file(path)) << "  " << path << '\n';
  }
  return kExitOk;
}

int run(const DoctorArgs& args) {
  if (args.print_manifest) return print_manifest();
  Report report;
  check_data_files(report);
  check_output_folder(args.out, report);
  check_cpu(report);
  for (const auto& dataset : args.datasets) check_dataset(dataset, report);
  if (report.problems == 0) {
    std::cout << "doctor: all is well\n";
    return kExitOk;
  }
  std::cout << "doctor: " << report.problems << " problem" << (report.problems == 1 ? "" : "s") << '\n';
  return kExitInputError;
}

void add_doctor_command(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("doctor", "Check what a run needs: data files, output folder, disk, CPU, a dataset");
  auto args = std::make_shared<DoctorArgs>();
  cmd->add_option("--out", args->out, "Output folder to check (write access, free disk)")->capture_default_str();
  cmd->add_option("--dataset", args->datasets, "ASL sequence to read through, listing every problem (repeatable)");
  cmd->add_flag("--print-manifest", args->print_manifest,
                "Print data_manifest.txt with the checksums of the files as they are now");
  cmd->callback([&action, args] { action = [args] { return run(*args); }; });
}

const CommandRegistrar kRegisterDoctor("doctor", add_doctor_command);

}  // namespace
}  // namespace firebot::cli
