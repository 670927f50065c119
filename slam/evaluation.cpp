#include "slam/evaluation.h"

#include <Eigen/Geometry>
#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <numeric>
#include <stdexcept>
#include <tuple>

#include "core/error.h"
#include "datasets/asl_dataset.h"
#include "slam/map_evaluation.h"

namespace fs = std::filesystem;

namespace firebot::slam {
namespace {

constexpr double kMaxDeltaOvershoot = 1.5;  // RPE pairs spaced beyond 1.5 delta span a gap: dropped
constexpr double kMinSpread = 1e-12;        // [m^2] mean squared distance from the centroid for Sim3
constexpr double kRadToDeg = 180.0 / M_PI;

// |a - b| without signed overflow (timestamps may be anywhere in int64).
std::uint64_t time_distance(TimestampNs a, TimestampNs b) {
  return a >= b ? static_cast<std::uint64_t>(a) - static_cast<std::uint64_t>(b)
                : static_cast<std::uint64_t>(b) - static_cast<std::uint64_t>(a);
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string format_number(double v, const char* format = "%g") {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, format, v);
  return buffer;
}

// Angle of a rotation [rad], robust near 0 (acos of the trace is not).
double rotation_angle(const Eigen::Quaterniond& q) { return 2.0 * std::atan2(q.vec().norm(), std::abs(q.w())); }

// Cumulative ground-truth path length at each associated pose.
std::vector<double> cumulative_path(const std::vector<StampedPose>& gt) {
  std::vector<double> s(gt.size(), 0.0);
  for (std::size_t k = 1; k < gt.size(); ++k) s[k] = s[k - 1] + (gt[k].position - gt[k - 1].position).norm();
  return s;
}

bool touches(const std::vector<TimeWindow>& windows, TimestampNs a, TimestampNs b) {
  for (const TimeWindow& w : windows)
    if (a <= w.end_ns && w.begin_ns <= b) return true;
  return false;
}

Json stats_json(const ErrorStats& s, bool with_std) {
  if (s.count == 0) return nullptr;
  Json j{{"rmse", s.rmse}, {"mean", s.mean}, {"median", s.median}, {"max", s.max}};
  if (with_std) j["std"] = s.std;
  return j;
}

Json rpe_json(const RpeResult& r) {
  Json j{{"delta", r.delta.value},
         {"unit", r.delta.unit == RpeDelta::Unit::Metres ? "m" : "s"},
         {"pairs", r.pairs},
         {"mean_spacing", r.pairs ? Json(r.mean_spacing) : Json(nullptr)},
         {"mean_path_m", r.pairs ? Json(r.mean_path_m) : Json(nullptr)},
         {"translation_m", stats_json(r.translation_m, true)},
         {"rotation_deg", stats_json(r.rotation_deg, true)},
         {"translation_rmse_per_m", nullptr},
         {"translation_percent", nullptr}};
  if (r.translation_rmse_per_m) {
    j["translation_rmse_per_m"] = *r.translation_rmse_per_m;
    j["translation_percent"] = 100.0 * *r.translation_rmse_per_m;
  }
  if (r.ffc_touching_clear_translation) {
    j["ffc"] = {{"touching",
                 {{"pairs", r.ffc_touching_clear_translation->first.count},
                  {"translation_m", stats_json(r.ffc_touching_clear_translation->first, false)},
                  {"rotation_deg", stats_json(r.ffc_touching_clear_rotation->first, false)}}},
                {"clear",
                 {{"pairs", r.ffc_touching_clear_translation->second.count},
                  {"translation_m", stats_json(r.ffc_touching_clear_translation->second, false)},
                  {"rotation_deg", stats_json(r.ffc_touching_clear_rotation->second, false)}}}};
  }
  return j;
}

void write_text_file(const fs::path& file, const std::string& text, const char* what) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  if (!out) throw DataError(file, std::string("cannot open ") + what + " for writing");
  out << text;
  out.close();
  if (!out) throw DataError(file, "write error");
}

}  // namespace

// ---- names -------------------------------------------------------------------

std::string to_string(Alignment alignment) {
  switch (alignment) {
    case Alignment::None: return "none";
    case Alignment::SE3: return "se3";
    case Alignment::Sim3: return "sim3";
  }
  return "?";
}

Alignment parse_alignment(const std::string& text) {
  const std::string t = lower(text);
  if (t == "none") return Alignment::None;
  if (t == "se3") return Alignment::SE3;
  if (t == "sim3") return Alignment::Sim3;
  throw ConfigError("alignment \"" + text + "\": valid are se3, sim3, none");
}

std::string RpeDelta::name() const { return format_number(value) + (unit == Unit::Metres ? "m" : "s"); }

std::vector<RpeDelta> default_deltas() {
  return {RpeDelta{1.0, RpeDelta::Unit::Metres}, RpeDelta{1.0, RpeDelta::Unit::Seconds}};
}

RpeDelta parse_delta(const std::string& text) {
  const std::string t = lower(text);
  RpeDelta d;
  if (!t.empty() && (t.back() == 'm' || t.back() == 's')) {
    d.unit = t.back() == 'm' ? RpeDelta::Unit::Metres : RpeDelta::Unit::Seconds;
    const std::string number = t.substr(0, t.size() - 1);
    char* end = nullptr;
    d.value = std::strtod(number.c_str(), &end);
    if (!number.empty() && end == number.c_str() + number.size() && std::isfinite(d.value) && d.value > 0) return d;
  }
  throw ConfigError("delta \"" + text + "\": expected a positive number and a unit, m (metres of path) or s (seconds), e.g. 1m or 1s");
}

// ---- association and alignment ---------------------------------------------

IndexPairs associate(const std::vector<StampedPose>& estimate, const std::vector<StampedPose>& groundtruth,
                     TimestampNs max_difference_ns) {
  IndexPairs pairs;
  std::vector<std::uint64_t> differences;  // of the pairs kept so far
  const auto tolerance = static_cast<std::uint64_t>(std::max<TimestampNs>(max_difference_ns, 0));
  for (std::size_t i = 0; i < estimate.size(); ++i) {
    const TimestampNs t = estimate[i].t_ns;
    const auto after = std::lower_bound(groundtruth.begin(), groundtruth.end(), t,
                                        [](const StampedPose& p, TimestampNs v) { return p.t_ns < v; });
    std::size_t best = groundtruth.size();
    std::uint64_t best_difference = 0;
    // The one before wins a tie: that keeps the nearest-pose map monotonic.
    if (after != groundtruth.begin()) {
      best = static_cast<std::size_t>(after - groundtruth.begin()) - 1;
      best_difference = time_distance(t, groundtruth[best].t_ns);
    }
    if (after != groundtruth.end() && (best == groundtruth.size() || time_distance(after->t_ns, t) < best_difference)) {
      best = static_cast<std::size_t>(after - groundtruth.begin());
      best_difference = time_distance(after->t_ns, t);
    }
    if (best == groundtruth.size() || best_difference > tolerance) continue;
    // Nearest poses never decrease with time, so a shared one is the last pair's.
    if (!pairs.empty() && pairs.back().second == best) {
      if (best_difference < differences.back()) {
        pairs.back().first = i;
        differences.back() = best_difference;
      }
      continue;
    }
    pairs.emplace_back(i, best);
    differences.push_back(best_difference);
  }
  return pairs;
}

std::vector<StampedPose> interpolate_groundtruth(const std::vector<StampedPose>& groundtruth,
                                                 const std::vector<StampedPose>& estimate,
                                                 TimestampNs max_difference_ns) {
  std::vector<StampedPose> out;
  const auto tolerance = static_cast<std::uint64_t>(std::max<TimestampNs>(max_difference_ns, 0));
  // An end pose near enough, once (the output must stay strictly in time order).
  auto end_pose = [&](const StampedPose& end, TimestampNs t) {
    if (time_distance(end.t_ns, t) <= tolerance && (out.empty() || out.back().t_ns != end.t_ns)) out.push_back(end);
  };
  for (const StampedPose& e : estimate) {
    const auto after = std::lower_bound(groundtruth.begin(), groundtruth.end(), e.t_ns,
                                        [](const StampedPose& p, TimestampNs v) { return p.t_ns < v; });
    if (after == groundtruth.end()) {
      if (!groundtruth.empty()) end_pose(groundtruth.back(), e.t_ns);
      continue;
    }
    if (after->t_ns == e.t_ns) {
      end_pose(*after, e.t_ns);  // once, though an earlier stamp may have taken it as the first pose
      continue;
    }
    if (after == groundtruth.begin()) {
      end_pose(*after, e.t_ns);
      continue;
    }
    const StampedPose& a = *(after - 1);
    const StampedPose& b = *after;
    if (time_distance(b.t_ns, a.t_ns) > 2 * tolerance) continue;
    const double s = static_cast<double>(e.t_ns - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
    StampedPose p;
    p.t_ns = e.t_ns;
    p.position = (1.0 - s) * a.position + s * b.position;
    p.orientation = a.orientation.slerp(s, b.orientation).normalized();
    out.push_back(p);
  }
  return out;
}

StampedPose AlignmentResult::apply(const StampedPose& pose) const {
  StampedPose out = pose;
  out.position = apply(pose.position);
  out.orientation = Eigen::Quaterniond(rotation * pose.orientation.toRotationMatrix());
  out.orientation.normalize();
  return out;
}

AlignmentResult align(const std::vector<Eigen::Vector3d>& from, const std::vector<Eigen::Vector3d>& to,
                      Alignment type) {
  if (from.size() != to.size()) throw std::invalid_argument("align: point sets of different sizes");
  AlignmentResult result;
  result.type = type;
  if (type == Alignment::None) return result;
  if (from.size() < 3) throw std::invalid_argument("align: fewer than 3 points");
  // Umeyama (1991): the SVD of the cross-covariance of the centred sets.
  const double n = static_cast<double>(from.size());
  Eigen::Vector3d mean_from = Eigen::Vector3d::Zero(), mean_to = Eigen::Vector3d::Zero();
  for (std::size_t k = 0; k < from.size(); ++k) {
    mean_from += from[k] / n;
    mean_to += to[k] / n;
  }
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  double spread = 0;  // mean squared distance of `from` from its centroid
  for (std::size_t k = 0; k < from.size(); ++k) {
    const Eigen::Vector3d a = from[k] - mean_from;
    covariance += (to[k] - mean_to) * a.transpose() / n;
    spread += a.squaredNorm() / n;
  }
  if (type == Alignment::Sim3 && !(spread > kMinSpread))
    throw std::invalid_argument("align: the points do not spread, no scale can be found");
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(covariance, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Vector3d sign = Eigen::Vector3d::Ones();  // a reflection is turned into the nearest rotation
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0) sign[2] = -1;
  result.rotation = svd.matrixU() * sign.asDiagonal() * svd.matrixV().transpose();
  result.scale = type == Alignment::Sim3 ? svd.singularValues().dot(sign) / spread : 1.0;
  result.translation = mean_to - result.scale * result.rotation * mean_from;
  return result;
}

AlignmentResult align_by_orientations(const std::vector<StampedPose>& from, const std::vector<StampedPose>& to) {
  if (from.size() != to.size() || from.empty()) throw std::invalid_argument("align_by_orientations: bad sizes");
  Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
  Eigen::Vector3d mean_from = Eigen::Vector3d::Zero(), mean_to = Eigen::Vector3d::Zero();
  const double n = static_cast<double>(from.size());
  for (std::size_t k = 0; k < from.size(); ++k) {
    sum += to[k].orientation.toRotationMatrix() * from[k].orientation.toRotationMatrix().transpose();
    mean_from += from[k].position / n;
    mean_to += to[k].position / n;
  }
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(sum, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Vector3d sign = Eigen::Vector3d::Ones();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0) sign[2] = -1;
  AlignmentResult result;
  result.type = Alignment::SE3;
  result.rotation = svd.matrixU() * sign.asDiagonal() * svd.matrixV().transpose();
  result.translation = mean_to - result.rotation * mean_from;
  return result;
}

double lateral_spread(const std::vector<Eigen::Vector3d>& points) {
  if (points.size() < 2) return 0.0;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& p : points) mean += p / static_cast<double>(points.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3d& p : points) scatter += (p - mean) * (p - mean).transpose() / static_cast<double>(points.size());
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(scatter);  // eigenvalues ascending
  return std::sqrt(std::max(eigen.eigenvalues()[1], 0.0));
}

// ---- errors -------------------------------------------------------------------

ErrorStats error_stats(std::vector<double> values) {
  ErrorStats s;
  s.count = values.size();
  if (values.empty()) return s;
  const double n = static_cast<double>(values.size());
  double sum = 0, sum_sq = 0;
  for (double v : values) {
    sum += v;
    sum_sq += v * v;
    s.max = std::max(s.max, v);
  }
  s.mean = sum / n;
  s.rmse = std::sqrt(sum_sq / n);
  double var = 0;
  for (double v : values) var += (v - s.mean) * (v - s.mean);
  s.std = std::sqrt(var / n);
  const std::size_t mid = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(mid), values.end());
  s.median = values[mid];
  if (values.size() % 2 == 0)
    s.median = 0.5 * (s.median + *std::max_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(mid)));
  return s;
}

RpeResult relative_pose_error(const std::vector<StampedPose>& gt, const std::vector<StampedPose>& estimate,
                              const RpeDelta& delta, const std::vector<TimeWindow>& ffc_windows) {
  if (gt.size() != estimate.size()) throw std::invalid_argument("relative_pose_error: sizes differ");
  RpeResult r;
  r.delta = delta;
  const std::vector<double> path = cumulative_path(gt);
  std::vector<double> spacing_axis = path;  // what delta measures along
  if (delta.unit == RpeDelta::Unit::Seconds)
    for (std::size_t k = 0; k < gt.size(); ++k) spacing_axis[k] = ns_to_seconds(gt[k].t_ns - gt.front().t_ns);
  std::vector<double> trans, rot;
  std::vector<double> trans_by[2], rot_by[2];  // [0] touching a freeze, [1] clear
  double spacing_sum = 0, path_sum = 0;
  for (std::size_t i = 0; i < gt.size(); ++i) {
    const auto first = spacing_axis.begin() + static_cast<std::ptrdiff_t>(i) + 1;
    const auto it = std::lower_bound(first, spacing_axis.end(), spacing_axis[i] + delta.value);
    if (it == spacing_axis.end()) break;  // the later starts reach even less far
    const std::size_t j = static_cast<std::size_t>(it - spacing_axis.begin());
    const double spacing = spacing_axis[j] - spacing_axis[i];
    if (spacing > kMaxDeltaOvershoot * delta.value) continue;
    const Eigen::Quaterniond qg = gt[i].orientation.conjugate() * gt[j].orientation;
    const Eigen::Quaterniond qe = estimate[i].orientation.conjugate() * estimate[j].orientation;
    const Eigen::Vector3d tg = gt[i].orientation.conjugate() * (gt[j].position - gt[i].position);
    const Eigen::Vector3d te = estimate[i].orientation.conjugate() * (estimate[j].position - estimate[i].position);
    // E = (gt_i^-1 gt_j)^-1 (est_i^-1 est_j): t(E) = Rg^T (te - tg), whose norm is |te - tg|.
    const double e_t = (te - tg).norm();
    const double e_r = rotation_angle(qg.conjugate() * qe) * kRadToDeg;
    trans.push_back(e_t);
    rot.push_back(e_r);
    spacing_sum += spacing;
    path_sum += path[j] - path[i];
    if (!ffc_windows.empty()) {
      const int side = touches(ffc_windows, gt[i].t_ns, gt[j].t_ns) ? 0 : 1;
      trans_by[side].push_back(e_t);
      rot_by[side].push_back(e_r);
    }
  }
  r.pairs = trans.size();
  if (r.pairs > 0) {
    r.mean_spacing = spacing_sum / static_cast<double>(r.pairs);
    r.mean_path_m = path_sum / static_cast<double>(r.pairs);
  }
  r.translation_m = error_stats(trans);
  r.rotation_deg = error_stats(rot);
  const double per = delta.unit == RpeDelta::Unit::Metres ? delta.value : r.mean_path_m;
  if (r.pairs > 0 && per > 0) r.translation_rmse_per_m = r.translation_m.rmse / per;
  if (!ffc_windows.empty() && delta.unit == RpeDelta::Unit::Seconds) {
    r.ffc_touching_clear_translation = std::pair{error_stats(trans_by[0]), error_stats(trans_by[1])};
    r.ffc_touching_clear_rotation = std::pair{error_stats(rot_by[0]), error_stats(rot_by[1])};
  }
  return r;
}

TrajectoryEvaluation evaluate_trajectories(const std::vector<StampedPose>& estimate,
                                           const std::vector<StampedPose>& groundtruth, const EvalSettings& settings,
                                           const fs::path& estimate_file, const fs::path& groundtruth_file) {
  TrajectoryEvaluation ev;
  ev.estimate_poses = estimate.size();
  ev.groundtruth_poses = groundtruth.size();
  ev.ffc_windows = settings.ffc_windows.size();
  // Interpolated poses pair with the stamp they were made for.
  const std::vector<StampedPose> interpolated =
      settings.interpolate_groundtruth ? interpolate_groundtruth(groundtruth, estimate, settings.max_difference_ns)
                                       : std::vector<StampedPose>();
  const std::vector<StampedPose>& reference = settings.interpolate_groundtruth ? interpolated : groundtruth;
  ev.pairs = associate(estimate, reference, settings.max_difference_ns);
  if (ev.pairs.size() < 3)
    throw DataError(estimate_file, "only " + std::to_string(ev.pairs.size()) + " of its " +
                                       std::to_string(estimate.size()) + " poses lie within " +
                                       format_number(settings.max_difference_ns * 1e-6) + " ms of a pose of " +
                                       groundtruth_file.string() +
                                       " (3 needed): do both use the same clock and time unit?");
  std::vector<Eigen::Vector3d> from, to;
  std::vector<StampedPose> gt, est;
  for (auto [i, j] : ev.pairs) {
    from.push_back(estimate[i].position);
    to.push_back(reference[j].position);
    gt.push_back(reference[j]);
  }
  try {
    ev.alignment = align(from, to, settings.alignment);
  } catch (const std::invalid_argument&) {
    throw DataError(estimate_file, "the estimate does not move, so no Sim3 scale to " + groundtruth_file.string() +
                                       " can be found (use --align se3)");
  }
  std::vector<double> ate;
  for (std::size_t k = 0; k < ev.pairs.size(); ++k) {
    est.push_back(ev.alignment.apply(estimate[ev.pairs[k].first]));
    ate.push_back((gt[k].position - est[k].position).norm());
  }
  ev.ate = error_stats(ate);
  ev.lateral_spread_m = lateral_spread(to);
  ev.path_length_m = cumulative_path(gt).back();
  ev.duration_s = ns_to_seconds(gt.back().t_ns - gt.front().t_ns);
  for (const RpeDelta& d : settings.deltas) ev.rpe.push_back(relative_pose_error(gt, est, d, settings.ffc_windows));
  return ev;
}

Json to_json(const AlignmentResult& a) {
  Json rotation = Json::array();
  for (int r = 0; r < 3; ++r) rotation.push_back({a.rotation(r, 0), a.rotation(r, 1), a.rotation(r, 2)});
  return Json{{"type", to_string(a.type)},
              {"rotation", rotation},
              {"translation", {a.translation.x(), a.translation.y(), a.translation.z()}},
              {"scale", a.scale}};
}

Json to_json(const TrajectoryEvaluation& ev, const EvalSettings& settings, const fs::path& estimate_file,
             const fs::path& groundtruth_file) {
  Json rpe = Json::object();
  for (const RpeResult& r : ev.rpe) rpe[r.delta.name()] = rpe_json(r);
  return Json{{"schema", "firebot.eval/1"},
              {"estimate_file", estimate_file.string()},
              {"groundtruth_file", groundtruth_file.string()},
              {"estimate_poses", ev.estimate_poses},
              {"groundtruth_poses", ev.groundtruth_poses},
              {"max_difference_ms", static_cast<double>(settings.max_difference_ns) * 1e-6},
              {"alignment", to_json(ev.alignment)},
              {"lateral_spread_m", ev.lateral_spread_m},
              {"associated", ev.pairs.size()},
              {"duration_s", ev.duration_s},
              {"path_length_m", ev.path_length_m},
              {"ate", stats_json(ev.ate, true)},
              {"ate_percent_of_path", ev.path_length_m > 0 ? Json(100.0 * ev.ate.rmse / ev.path_length_m) : Json(nullptr)},
              {"rpe", rpe},
              {"ffc_windows", ev.ffc_windows}};
}

Json evaluate(const std::vector<StampedPose>& estimate, const std::vector<StampedPose>& groundtruth,
              const EvalSettings& settings, const fs::path& estimate_file, const fs::path& groundtruth_file) {
  return to_json(evaluate_trajectories(estimate, groundtruth, settings, estimate_file, groundtruth_file), settings,
                 estimate_file, groundtruth_file);
}

// ---- files ---------------------------------------------------------------------

std::string to_string(TrajectoryFrame frame) { return frame == TrajectoryFrame::Body ? "body" : "camera"; }

TrajectoryFrame parse_frame(const std::string& text) {
  const std::string t = lower(text);
  if (t == "camera") return TrajectoryFrame::Camera;
  if (t == "body") return TrajectoryFrame::Body;
  throw ConfigError("frame \"" + text + "\": valid are camera, body");
}

TrajectoryFrame frame_of_file(const fs::path& trajectory_file) {
  const std::string stem = trajectory_file.stem().string();
  const std::string suffix = "_body";
  const bool body = stem.size() >= suffix.size() && stem.compare(stem.size() - suffix.size(), suffix.size(), suffix) == 0;
  return body ? TrajectoryFrame::Body : TrajectoryFrame::Camera;
}

fs::path find_groundtruth(const fs::path& path, TrajectoryFrame frame) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw DataError(path, "does not exist");
  if (!fs::is_directory(path, ec)) return path;
  const fs::path body = path / "mav0" / "state_groundtruth_estimate0" / "data.csv";
  const fs::path camera = path / "groundtruth.tum";
  const bool body_first = frame == TrajectoryFrame::Body;
  for (const fs::path& candidate : {body_first ? body : camera, body_first ? camera : body})
    if (fs::is_regular_file(candidate, ec)) return candidate;
  throw DataError(path, "no ground truth in the folder (neither mav0/state_groundtruth_estimate0/data.csv nor groundtruth.tum)");
}

namespace {

StampedPose stamped_pose(const PoseStamped& p) {
  StampedPose s;
  s.t_ns = p.t_ns;
  s.position = Eigen::Vector3d(p.position[0], p.position[1], p.position[2]);
  const cv::Vec4d& q = p.quaternion_wxyz;
  s.orientation = Eigen::Quaterniond(q[0], q[1], q[2], q[3]).normalized();
  return s;
}

}  // namespace

GroundTruth load_groundtruth(const fs::path& path, TrajectoryFrame frame) {
  GroundTruth truth;
  truth.file = find_groundtruth(path, frame);  // also the "does not exist" and "no ground truth" errors
  std::error_code ec;
  if (!fs::is_directory(path, ec)) {
    truth.poses = read_trajectory(truth.file);
    return truth;
  }
  const SequenceGroundTruth sequence = read_sequence_groundtruth(path, read_cam0_T_BS(path));
  if (frame == TrajectoryFrame::Body) {
    for (const BodyState& s : sequence.body) truth.poses.push_back(stamped_pose(s.pose()));
    truth.file = sequence.body_file;
    truth.derived = sequence.body_derived;
  } else {
    for (const PoseStamped& p : sequence.camera) truth.poses.push_back(stamped_pose(p));
    truth.file = sequence.camera_file;
    truth.derived = sequence.camera_derived;
  }
  if (truth.poses.empty()) throw DataError(truth.file, "no pose");
  return truth;
}

fs::path find_scene(const fs::path& groundtruth_file) {
  fs::path root = groundtruth_file.parent_path();
  if (root.filename() == "state_groundtruth_estimate0" && root.parent_path().filename() == "mav0")
    root = root.parent_path().parent_path();
  const fs::path scene = root / "scene.json";
  std::error_code ec;
  return fs::is_regular_file(scene, ec) ? scene : fs::path();
}

std::vector<TimeWindow> ffc_windows_from_scene(const Json& scene, const fs::path& file) {
  std::vector<TimeWindow> windows;
  if (!scene.is_object() || !scene.contains("ffc_events")) return windows;
  const Json& events = scene["ffc_events"];
  if (!events.is_array()) throw DataError(file, "\"ffc_events\" is not an array");
  for (std::size_t k = 0; k < events.size(); ++k) {
    const Json& e = events[k];
    if (!e.is_object() || !e.contains("t_start_ns") || !e["t_start_ns"].is_number_integer() ||
        !e.contains("duration_s") || !e["duration_s"].is_number() || !(e["duration_s"].get<double>() >= 0))
      throw DataError(file, "ffc_events[" + std::to_string(k) + "]: needs an integer \"t_start_ns\" and \"duration_s\" >= 0");
    const TimestampNs start = e["t_start_ns"].get<TimestampNs>();
    windows.push_back({start, start + static_cast<TimestampNs>(std::llround(e["duration_s"].get<double>() * 1e9))});
  }
  return windows;
}

Json evaluate_files(const EvalOptions& options) {
  const GroundTruth truth = load_groundtruth(options.groundtruth, options.frame);
  const fs::path& gt_file = truth.file;
  const std::vector<StampedPose> estimate = read_trajectory(options.estimate);
  const std::vector<StampedPose>& groundtruth = truth.poses;
  const fs::path scene_file = options.scene.empty() ? find_scene(gt_file) : options.scene;
  EvalSettings settings = options.settings;
  // The body's ground truth comes at the IMU rate, not at the image stamps.
  if (options.frame == TrajectoryFrame::Body) settings.interpolate_groundtruth = true;
  std::optional<SceneGeometry> geometry;
  if (!scene_file.empty()) {
    const Json scene = read_json_file(scene_file.string());
    geometry = scene_geometry_from_json(scene, scene_file);
    settings.ffc_windows = ffc_windows_from_scene(scene, scene_file);
  }
  const TrajectoryEvaluation ev = evaluate_trajectories(estimate, groundtruth, settings, options.estimate, gt_file);
  Json j = to_json(ev, settings, options.estimate, gt_file);
  j["scene_file"] = scene_file.empty() ? Json(nullptr) : Json(scene_file.string());
  j["frame"] = to_string(options.frame);
  j["groundtruth_derived"] = truth.derived;  // through cam0's T_BS from the other frame's file
  j["groundtruth_interpolated"] = settings.interpolate_groundtruth;

  fs::path out = options.out_dir.empty() ? options.estimate.parent_path() : options.out_dir;
  if (out.empty()) out = ".";
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec) throw DataError(out, "cannot create the output folder: " + ec.message());
  j["plot"] = nullptr;
  if (options.write_svg) {
    std::vector<StampedPose> aligned;
    aligned.reserve(estimate.size());
    for (const StampedPose& p : estimate) aligned.push_back(ev.alignment.apply(p));
    const std::string title = options.estimate.filename().string() + ": ATE rmse " +
                              format_number(ev.ate.rmse, "%.3f") + " m over " +
                              format_number(ev.path_length_m, "%.1f") + " m (" + to_string(settings.alignment) + ")";
    write_text_file(out / "eval.svg", trajectory_svg(groundtruth, aligned, geometry ? &*geometry : nullptr, title),
                    "the plot");
    j["plot"] = (out / "eval.svg").string();
  }
  write_text_file(out / "eval.json", j.dump(1) + "\n", "the evaluation");
  return j;
}

// ---- plot ----------------------------------------------------------------------

namespace {

// Maps world coordinates of the two plotted axes to SVG pixels: equal
// aspect, y up.
struct PlotFrame {
  int u_axis = 0, v_axis = 1;
  double u0 = 0, v0 = 0, u1 = 1, v1 = 1;  // world bounds
  double scale = 1;                       // px per metre
  double left = 70, top = 40, width = 0, height = 0;
  double x(double u) const { return left + (u - u0) * scale; }
  double y(double v) const { return top + (v1 - v) * scale; }
};

std::string xml_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string px(double v) { return format_number(v, "%.1f"); }

// The two axes with the largest extent of the points, in index order.
std::pair<int, int> widest_axes(const std::vector<StampedPose>& poses) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(INFINITY), hi = -lo;
  for (const StampedPose& p : poses) {
    lo = lo.cwiseMin(p.position);
    hi = hi.cwiseMax(p.position);
  }
  const Eigen::Vector3d extent = poses.empty() ? Eigen::Vector3d(1, 1, 0) : Eigen::Vector3d(hi - lo);
  int narrowest = 0;
  for (int a = 1; a < 3; ++a)
    if (extent[a] < extent[narrowest]) narrowest = a;
  const int u = narrowest == 0 ? 1 : 0;
  const int v = narrowest == 2 ? 1 : 2;
  return {u, v};
}

PlotFrame plot_frame(const std::vector<StampedPose>& gt, const std::vector<StampedPose>& est, const SceneGeometry* scene) {
  PlotFrame f;
  std::tie(f.u_axis, f.v_axis) = scene ? std::pair{0, 1} : widest_axes(gt.empty() ? est : gt);
  double u0 = INFINITY, v0 = INFINITY, u1 = -INFINITY, v1 = -INFINITY;
  auto grow = [&](double u, double v) {
    if (!std::isfinite(u) || !std::isfinite(v)) return;
    u0 = std::min(u0, u), u1 = std::max(u1, u), v0 = std::min(v0, v), v1 = std::max(v1, v);
  };
  for (const auto* poses : {&gt, &est})
    for (const StampedPose& p : *poses) grow(p.position[f.u_axis], p.position[f.v_axis]);
  if (scene) {
    grow(0, 0);
    grow(scene->room.x(), scene->room.y());
  }
  if (!std::isfinite(u0)) u0 = v0 = 0, u1 = v1 = 1;
  const double extent = std::max({u1 - u0, v1 - v0, 1e-3});
  const double margin = 0.04 * extent;  // keeps lines off the frame
  f.u0 = u0 - margin, f.u1 = u1 + margin, f.v0 = v0 - margin, f.v1 = v1 + margin;
  f.scale = std::min(800.0 / (f.u1 - f.u0), 600.0 / (f.v1 - f.v0));
  f.width = (f.u1 - f.u0) * f.scale;
  f.height = (f.v1 - f.v0) * f.scale;
  return f;
}

// A round tick step (1, 2 or 5 times a power of ten) giving about 8 ticks.
double tick_step(double extent) {
  const double raw = extent / 8.0;
  const double power = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0})
    if (m * power >= raw) return m * power;
  return 10.0 * power;
}

void svg_axes(std::string& svg, const PlotFrame& f) {
  const char* names = "xyz";
  const double step = tick_step(std::max(f.u1 - f.u0, f.v1 - f.v0));
  svg += "<g font-size=\"11\" fill=\"#333\">\n";
  for (double u = std::ceil(f.u0 / step) * step; u <= f.u1; u += step) {
    svg += "<line x1=\"" + px(f.x(u)) + "\" y1=\"" + px(f.top) + "\" x2=\"" + px(f.x(u)) + "\" y2=\"" +
           px(f.top + f.height) + "\" stroke=\"#eee\"/>";
    svg += "<text x=\"" + px(f.x(u)) + "\" y=\"" + px(f.top + f.height + 15) + "\" text-anchor=\"middle\">" +
           format_number(std::abs(u) < 1e-9 ? 0.0 : u) + "</text>\n";
  }
  for (double v = std::ceil(f.v0 / step) * step; v <= f.v1; v += step) {
    svg += "<line x1=\"" + px(f.left) + "\" y1=\"" + px(f.y(v)) + "\" x2=\"" + px(f.left + f.width) + "\" y2=\"" +
           px(f.y(v)) + "\" stroke=\"#eee\"/>";
    svg += "<text x=\"" + px(f.left - 6) + "\" y=\"" + px(f.y(v) + 4) + "\" text-anchor=\"end\">" +
           format_number(std::abs(v) < 1e-9 ? 0.0 : v) + "</text>\n";
  }
  svg += "<rect x=\"" + px(f.left) + "\" y=\"" + px(f.top) + "\" width=\"" + px(f.width) + "\" height=\"" +
         px(f.height) + "\" fill=\"none\" stroke=\"#999\"/>\n";
  svg += "<text x=\"" + px(f.left + f.width / 2) + "\" y=\"" + px(f.top + f.height + 34) +
         "\" text-anchor=\"middle\" font-size=\"13\">" + names[f.u_axis] + " [m]</text>\n";
  const double ly = f.top + f.height / 2;
  svg += "<text x=\"20\" y=\"" + px(ly) + "\" text-anchor=\"middle\" font-size=\"13\" transform=\"rotate(-90 20 " +
         px(ly) + ")\">" + names[f.v_axis] + " [m]</text>\n</g>\n";
}

// The floor plan: walls, then objects on the floor (filled), objects above
// head height such as pipes (dashed outlines), fires in orange.
void svg_floor_plan(std::string& svg, const PlotFrame& f, const SceneGeometry& scene) {
  constexpr double kOverheadZ = 2.0;
  svg += "<g stroke-width=\"1\">\n";
  svg += "<rect x=\"" + px(f.x(0)) + "\" y=\"" + px(f.y(scene.room.y())) + "\" width=\"" +
         px(scene.room.x() * f.scale) + "\" height=\"" + px(scene.room.y() * f.scale) +
         "\" fill=\"none\" stroke=\"#555\" stroke-width=\"4\"/>\n";
  for (const SceneBox& b : scene.boxes) {
    const double c = std::cos(b.yaw), s = std::sin(b.yaw);
    std::string points;
    for (auto [a, r] : {std::pair{1, 1}, {-1, 1}, {-1, -1}, {1, -1}}) {
      const double lx = a * b.half.x(), ly = r * b.half.y();
      points += px(f.x(b.center.x() + c * lx - s * ly)) + "," + px(f.y(b.center.y() + s * lx + c * ly)) + " ";
    }
    const bool overhead = b.center.z() - b.half.z() > kOverheadZ;
    const char* style = b.fire ? "fill=\"#f4a582\" stroke=\"#d6604d\""
                        : overhead ? "fill=\"none\" stroke=\"#aaa\" stroke-dasharray=\"4 3\""
                                   : "fill=\"#d9d9d9\" stroke=\"#999\"";
    svg += "<polygon points=\"" + points + "\" " + style + "><title>" + xml_escape(b.name) + "</title></polygon>\n";
  }
  for (const SceneCylinder& cy : scene.cylinders)
    svg += "<circle cx=\"" + px(f.x(cy.cx)) + "\" cy=\"" + px(f.y(cy.cy)) + "\" r=\"" + px(cy.radius * f.scale) +
           "\" " + (cy.fire ? "fill=\"#f4a582\" stroke=\"#d6604d\"" : "fill=\"#888\" stroke=\"#555\"") + "><title>" +
           xml_escape(cy.name) + "</title></circle>\n";
  svg += "</g>\n";
}

// A path as polylines, broken where poses are more than `gap` apart in time
// (tracking lost) so that no straight jump is drawn.
void svg_path(std::string& svg, const PlotFrame& f, const std::vector<StampedPose>& poses, const char* colour) {
  constexpr TimestampNs kGapNs = 500'000'000;
  std::string points;
  auto flush = [&] {
    if (!points.empty())
      svg += std::string("<polyline fill=\"none\" stroke=\"") + colour +
             "\" stroke-width=\"1.6\" stroke-linejoin=\"round\" points=\"" + points + "\"/>\n";
    points.clear();
  };
  for (std::size_t k = 0; k < poses.size(); ++k) {
    if (k > 0 && poses[k].t_ns - poses[k - 1].t_ns > kGapNs) flush();
    const Eigen::Vector3d& p = poses[k].position;
    if (!p.allFinite()) continue;
    points += px(f.x(p[f.u_axis])) + "," + px(f.y(p[f.v_axis])) + " ";
  }
  flush();
}

// One row under the plot, where it hides nothing.
void svg_legend(std::string& svg, const PlotFrame& f, bool with_scene) {
  const double y = f.top + f.height + 56;
  svg += "<g font-size=\"12\">\n";
  double x = f.left;
  auto entry = [&](const char* colour, const char* label, double width) {
    svg += "<line x1=\"" + px(x) + "\" y1=\"" + px(y) + "\" x2=\"" + px(x + 24) + "\" y2=\"" + px(y) + "\" stroke=\"" +
           colour + "\" stroke-width=\"3\"/><text x=\"" + px(x + 30) + "\" y=\"" + px(y + 4) + "\">" + label + "</text>\n";
    x += width;
  };
  entry("#222", "ground truth", 120);
  entry("#d6604d", "estimate (aligned)", 150);
  if (with_scene) entry("#999", "floor plan (scene.json; dashed: above 2 m)", 0);
  svg += "</g>\n";
}

}  // namespace

std::string trajectory_svg(const std::vector<StampedPose>& groundtruth, const std::vector<StampedPose>& aligned_estimate,
                           const SceneGeometry* scene, const std::string& title) {
  const PlotFrame f = plot_frame(groundtruth, aligned_estimate, scene);
  const double w = std::max(f.left + f.width + 20, 560.0), h = f.top + f.height + 70;
  std::string svg = "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + px(w) + "\" height=\"" + px(h) +
                    "\" viewBox=\"0 0 " + px(w) + " " + px(h) + "\" font-family=\"sans-serif\">\n";
  svg += "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  svg += "<text x=\"" + px(f.left) + "\" y=\"24\" font-size=\"14\">" + xml_escape(title) + "</text>\n";
  svg_axes(svg, f);
  if (scene) svg_floor_plan(svg, f, *scene);
  svg_path(svg, f, groundtruth, "#222");
  svg_path(svg, f, aligned_estimate, "#d6604d");
  if (!groundtruth.empty()) {
    const Eigen::Vector3d& s = groundtruth.front().position;
    svg += "<circle cx=\"" + px(f.x(s[f.u_axis])) + "\" cy=\"" + px(f.y(s[f.v_axis])) +
           "\" r=\"4\" fill=\"#1a9850\"><title>start</title></circle>\n";
  }
  svg_legend(svg, f, scene != nullptr);
  svg += "</svg>\n";
  return svg;
}

}  // namespace firebot::slam
