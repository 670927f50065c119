#include "view/run_folder.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/yaml_file.h"
#include "slam/trajectory.h"

namespace fs = std::filesystem;

namespace firebot::view {

const std::vector<std::string>& servable_output_names() {
  static const std::vector<std::string> names = {"map.ply",      "map_filtered.ply", "trajectory.tum",
                                                 "trajectory_body.tum", "keyframes.tum", "slam.json",
                                                 "eval.json",    "eval.svg",         "timing.json"};
  return names;
}

namespace {

constexpr const char* kGroundtruthName = "groundtruth.tum";

bool plain_file(const fs::path& p) {
  std::error_code ec;
  return fs::symlink_status(p, ec).type() == fs::file_type::regular;
}

std::optional<std::string> slurp(const fs::path& p) {
  try {
    return read_whole_file(p);
  } catch (const Error&) {
    return std::nullopt;
  }
}

// The pose of `poses` nearest in time to t.
const slam::StampedPose& nearest(const std::vector<slam::StampedPose>& poses, TimestampNs t) {
  auto it = std::lower_bound(poses.begin(), poses.end(), t,
                             [](const slam::StampedPose& p, TimestampNs v) { return p.t_ns < v; });
  if (it == poses.end()) return poses.back();
  if (it != poses.begin() && t - std::prev(it)->t_ns < it->t_ns - t) return *std::prev(it);
  return *it;
}

}  // namespace

RunFolder::RunFolder(fs::path dir, fs::path groundtruth, bool require_outputs) : dir_(std::move(dir)) {
  if (require_outputs) {
    std::error_code ec;
    if (!fs::is_directory(dir_, ec)) throw DataError(dir_, "not a folder (give a `firebot slam --out` folder)");
    if (!plain_file(dir_ / "map.ply") && !plain_file(dir_ / "trajectory.tum"))
      throw DataError(dir_, "holds neither map.ply nor trajectory.tum: not a `firebot slam` output folder");
  }
  load_groundtruth(std::move(groundtruth));
}

std::optional<Json> RunFolder::read_json(const std::string& name) const {
  const auto text = slurp(dir_ / name);
  if (!text) return std::nullopt;
  Json j = Json::parse(*text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return std::nullopt;
  return j;
}

void RunFolder::load_groundtruth(fs::path given) {
  const bool explicit_file = !given.empty();
  std::optional<Json> eval = read_json("eval.json");
  if (!explicit_file) {
    // eval.json names the ground truth it was computed against; else the
    // dataset's own file, if the run's dataset is still where it was.
    if (eval && (*eval)["groundtruth_file"].is_string())
      given = (*eval)["groundtruth_file"].get<std::string>();
    else if (auto run = read_json("slam.json"); run && (*run)["dataset"]["path"].is_string())
      given = fs::path((*run)["dataset"]["path"].get<std::string>()) / kGroundtruthName;
    if (given.empty() || !plain_file(given)) return;
  }
  std::vector<slam::StampedPose> truth;
  try {
    truth = slam::read_trajectory(given);
  } catch (const Error&) {
    if (explicit_file) throw;
    return;  // a ground truth found by guessing that does not read is left out
  }
  std::vector<slam::StampedPose> estimate;
  if (plain_file(dir_ / "trajectory.tum")) {
    try {
      estimate = slam::read_trajectory(dir_ / "trajectory.tum");
    } catch (const Error&) {
      estimate.clear();
    }
  }
  // eval.json's alignment maps the estimate onto the ground truth
  // (p_gt = s R p + t); its inverse brings the truth into the estimate's frame.
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  double s = 1.0;
  bool aligned = false;
  if (eval) {
    const Json& a = (*eval)["alignment"];
    try {
      if (a.is_object() && a["rotation"].is_array() && a["rotation"].size() == 3) {
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 3; ++c) R(r, c) = a["rotation"].at(r).at(c).get<double>();
        for (int k = 0; k < 3; ++k) t(k) = a["translation"].at(k).get<double>();
        s = a["scale"].get<double>();
        aligned = s > 0 && std::isfinite(s) && R.allFinite() && t.allFinite();
      }
    } catch (const Json::exception&) {
      aligned = false;
    }
  }
  std::vector<slam::StampedPose> mapped;
  mapped.reserve(truth.size());
  if (aligned) {
    const Eigen::Quaterniond Rq(R.transpose());
    for (const slam::StampedPose& g : truth)
      mapped.push_back({g.t_ns, R.transpose() * (g.position - t) / s, (Rq * g.orientation).normalized()});
    alignment_ = "eval.json";
  } else {
    // The estimate's world is its first pose: the truth at that time is put there.
    const slam::StampedPose first_est = estimate.empty() ? truth.front() : estimate.front();
    const slam::StampedPose& g0 = nearest(truth, first_est.t_ns);
    Eigen::Isometry3d T_est = Eigen::Isometry3d::Identity(), T_gt0 = Eigen::Isometry3d::Identity();
    T_est.linear() = first_est.orientation.toRotationMatrix();
    T_est.translation() = first_est.position;
    T_gt0.linear() = g0.orientation.toRotationMatrix();
    T_gt0.translation() = g0.position;
    const Eigen::Isometry3d M = T_est * T_gt0.inverse();
    const Eigen::Quaterniond Mq(M.linear());
    for (const slam::StampedPose& g : truth)
      mapped.push_back({g.t_ns, M * g.position, (Mq * g.orientation).normalized()});
    alignment_ = "first pose";
  }
  groundtruth_tum_ = "# ground truth in the estimate's world frame\n" + slam::tum_text(mapped);
  groundtruth_source_ = given;
}

std::vector<std::string> RunFolder::files() const {
  std::vector<std::string> names;
  for (const std::string& name : servable_output_names())
    if (plain_file(dir_ / name)) names.push_back(name);
  if (!groundtruth_tum_.empty()) names.push_back(kGroundtruthName);
  return names;
}

std::optional<std::string> RunFolder::read(const std::string& name) const {
  if (name == kGroundtruthName) {
    if (groundtruth_tum_.empty()) return std::nullopt;
    return groundtruth_tum_;
  }
  const auto& allowed = servable_output_names();
  if (std::find(allowed.begin(), allowed.end(), name) == allowed.end()) return std::nullopt;
  if (!plain_file(dir_ / name)) return std::nullopt;
  return slurp(dir_ / name);
}

Json RunFolder::run_info() const {
  Json info = {{"dataset", nullptr}, {"pipeline", nullptr}, {"config", nullptr}, {"completed", nullptr}};
  const auto run = read_json("slam.json");
  if (!run) return info;
  const Json& r = *run;
  try {
  if (r.contains("dataset") && r["dataset"].is_object() && r["dataset"].value("path", Json()).is_string())
    info["dataset"] = r["dataset"]["path"];
  if (r.contains("completed") && r["completed"].is_boolean()) info["completed"] = r["completed"];
  if (r.contains("config") && r["config"].is_object()) {
    const Json& c = r["config"];
    if (c.contains("pipeline") && c["pipeline"].is_object() && c["pipeline"].value("name", Json()).is_string())
      info["pipeline"] = c["pipeline"]["name"];
  }
  if (r.contains("camera") && r["camera"].is_object()) {
    info["width"] = r["camera"].value("width", 0);
    info["height"] = r["camera"].value("height", 0);
  }
  } catch (const Json::exception&) {
    // a slam.json of other types: what was read so far stays
  }
  return info;
}

}  // namespace firebot::view
