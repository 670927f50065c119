#pragma once
// Trajectory accuracy of an estimate against ground truth, with the metrics
// evo users expect (absolute trajectory error after alignment, relative pose
// error per distance and per time), written as eval.json (schema
// firebot.eval/1) and plotted as eval.svg.
//
// Definitions (all on the associated poses, in time order):
// - Association: each estimate is paired with the ground-truth pose nearest
//   in time if within max_difference; when two estimates have the same
//   nearest ground-truth pose, the nearer one keeps it and the other stays
//   unpaired. The pairs are one-to-one and increase in both indices.
// - Alignment: gt_p ~ s R est_p + t, least squares over the associated
//   positions (Umeyama); SE3 fixes s = 1, None is the identity. Aligned
//   estimate pose: orientation R q_est, position s R p_est + t.
// - ATE: e_k = |gt_p_k - aligned_p_k|. rmse = sqrt(mean e^2); std is the
//   population standard deviation; median of an even count is the mean of
//   the two middle values.
// - path_length_m: sum of |gt_p_{k+1} - gt_p_k| over the associated poses;
//   ate_percent_of_path = 100 * ate.rmse / path_length_m.
// - RPE for a delta d (metres of ground-truth path or seconds): every
//   associated pose i starts one pair (i, j), j the first pose with spacing
//   (path length or time from i) >= d; pairs with spacing > 1.5 d (a gap in
//   the data) are dropped. E = (gt_i^-1 gt_j)^-1 (est_i^-1 est_j) on the
//   aligned estimate; translation error |t(E)| [m], rotation error the angle
//   of R(E) [deg]. translation_rmse_per_m = translation rmse / d for a
//   metre delta, / mean ground-truth path length of the pairs for a time
//   delta (null when that is 0). translation_percent = 100 * that.
// - RPE around FFC freezes (optional): the pairs of each time delta split
//   into those whose time span [t_i, t_j] overlaps a freeze window and the
//   others.

#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/params.h"
#include "slam/trajectory.h"

namespace firebot::slam {

enum class Alignment { None, SE3, Sim3 };
std::string to_string(Alignment alignment);  // "none", "se3", "sim3"
// From "none", "se3", "sim3" (any case); ConfigError naming the valid ones.
Alignment parse_alignment(const std::string& text);

// An RPE spacing: metres of ground-truth path or seconds.
struct RpeDelta {
  enum class Unit { Metres, Seconds };
  double value = 1.0;
  Unit unit = Unit::Metres;
  std::string name() const;  // "1m", "0.5s": the key in eval.json
};
// From "<number>m" or "<number>s" with number > 0; ConfigError otherwise.
RpeDelta parse_delta(const std::string& text);

// 1m and 1s.
std::vector<RpeDelta> default_deltas();

// A time span [begin, end] (e.g. an FFC freeze).
struct TimeWindow {
  TimestampNs begin_ns = 0, end_ns = 0;
};

struct EvalSettings {
  Alignment alignment = Alignment::SE3;
  std::vector<RpeDelta> deltas = default_deltas();
  TimestampNs max_difference_ns = 20'000'000;  // association tolerance (20 ms)
  std::vector<TimeWindow> ffc_windows;         // empty: no split of the RPE
  // Interpolate the ground truth to the estimate's stamps before the
  // association (interpolate_groundtruth()): for ground truth at another
  // rate, e.g. the body's at the IMU rate against 20 Hz camera poses.
  bool interpolate_groundtruth = false;
};

// The ground truth at the stamps of `estimate`, in time order: the pose at
// the very stamp, or between the two around it (linear position, slerp
// orientation) when they are at most 2 max_difference_ns apart (the gaps
// nearest association bridges). Before its first or after its last pose,
// that pose itself (with its own stamp, once) when within max_difference_ns:
// the pair nearest association would make. Other stamps get none.
std::vector<StampedPose> interpolate_groundtruth(const std::vector<StampedPose>& groundtruth,
                                                 const std::vector<StampedPose>& estimate,
                                                 TimestampNs max_difference_ns);

// (estimate index, ground-truth index) pairs as defined above.
using IndexPairs = std::vector<std::pair<std::size_t, std::size_t>>;
IndexPairs associate(const std::vector<StampedPose>& estimate, const std::vector<StampedPose>& groundtruth,
                     TimestampNs max_difference_ns = 20'000'000);

struct AlignmentResult {
  Alignment type = Alignment::None;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  double scale = 1.0;
  Eigen::Vector3d apply(const Eigen::Vector3d& p) const { return scale * (rotation * p) + translation; }
  StampedPose apply(const StampedPose& pose) const;
};
// Least-squares alignment of `from` onto `to` (same size, >= 3 points for
// SE3 / Sim3). Throws std::invalid_argument for fewer points or, for Sim3,
// points that do not spread (no scale can be found).
AlignmentResult align(const std::vector<Eigen::Vector3d>& from, const std::vector<Eigen::Vector3d>& to,
                      Alignment type);

// The SE3 alignment from orientations: the rotation nearest to the mean of
// R_to_k R_from_k^T, then the translation between the centroids. For
// trajectories whose positions do not fix a rotation (a straight line, a
// standstill), where align() leaves the rotation about the line arbitrary.
// Throws std::invalid_argument for different sizes or no poses.
AlignmentResult align_by_orientations(const std::vector<StampedPose>& from, const std::vector<StampedPose>& to);
// The standard deviation of the points along their second principal axis:
// below a few centimetres the points lie on a line (or a point) and their
// Umeyama rotation about it is noise.
double lateral_spread(const std::vector<Eigen::Vector3d>& points);

struct ErrorStats {
  std::size_t count = 0;
  double rmse = 0, mean = 0, median = 0, max = 0, std = 0;
};
// Statistics as defined above; all zero for no values.
ErrorStats error_stats(std::vector<double> values);

struct RpeResult {
  RpeDelta delta;
  std::size_t pairs = 0;
  double mean_spacing = 0;   // of the pairs, in the delta's unit
  double mean_path_m = 0;    // mean ground-truth path length of the pairs
  ErrorStats translation_m;
  ErrorStats rotation_deg;
  std::optional<double> translation_rmse_per_m;
  // Only for time deltas with FFC windows: pairs touching a freeze / clear of them.
  std::optional<std::pair<ErrorStats, ErrorStats>> ffc_touching_clear_translation;
  std::optional<std::pair<ErrorStats, ErrorStats>> ffc_touching_clear_rotation;
};

// Relative pose errors for one delta. `gt` and `estimate` are the associated
// poses (same size, index k paired), the estimate already aligned.
RpeResult relative_pose_error(const std::vector<StampedPose>& gt, const std::vector<StampedPose>& estimate,
                              const RpeDelta& delta, const std::vector<TimeWindow>& ffc_windows = {});

struct TrajectoryEvaluation {
  std::size_t estimate_poses = 0, groundtruth_poses = 0;
  IndexPairs pairs;
  AlignmentResult alignment;
  // lateral_spread() of the associated ground truth: below ~0.25 m the
  // positions lie on a line and the alignment's rotation about it is not
  // determined by them (ATE hardly depends on it; a map would).
  double lateral_spread_m = 0;
  double path_length_m = 0;
  double duration_s = 0;  // of the associated ground truth
  ErrorStats ate;
  std::vector<RpeResult> rpe;
  std::size_t ffc_windows = 0;
};

// Associates, aligns and measures. DataError naming both files when fewer
// than 3 poses associate, or when Sim3 is asked of an estimate that does
// not move. The names only go into messages.
TrajectoryEvaluation evaluate_trajectories(const std::vector<StampedPose>& estimate,
                                           const std::vector<StampedPose>& groundtruth, const EvalSettings& settings,
                                           const std::filesystem::path& estimate_file = "estimate",
                                           const std::filesystem::path& groundtruth_file = "groundtruth");

// {type, rotation (3 rows), translation, scale}: eval.json's "alignment".
Json to_json(const AlignmentResult& alignment);

// The eval.json object (schema firebot.eval/1) of an evaluation.
Json to_json(const TrajectoryEvaluation& evaluation, const EvalSettings& settings,
             const std::filesystem::path& estimate_file, const std::filesystem::path& groundtruth_file);

// evaluate_trajectories() then to_json().
Json evaluate(const std::vector<StampedPose>& estimate, const std::vector<StampedPose>& groundtruth,
              const EvalSettings& settings, const std::filesystem::path& estimate_file,
              const std::filesystem::path& groundtruth_file);

struct SceneGeometry;  // slam/map_evaluation.h

// SVG plot of the (aligned) estimate over the ground truth, equal aspect,
// axes in metres, legend; with a scene, its floor plan underneath in the
// x-y plane, otherwise the plane of the ground truth's two largest extents.
std::string trajectory_svg(const std::vector<StampedPose>& groundtruth, const std::vector<StampedPose>& aligned_estimate,
                           const SceneGeometry* scene, const std::string& title);

// Which frame a trajectory (and the ground truth it is compared with) is of:
// the left camera (trajectory.tum, groundtruth.tum) or the body = IMU
// (trajectory_body.tum, mav0/state_groundtruth_estimate0/data.csv).
enum class TrajectoryFrame { Camera, Body };
std::string to_string(TrajectoryFrame frame);  // "camera", "body"
// From "camera" or "body" (any case); ConfigError naming the valid ones.
TrajectoryFrame parse_frame(const std::string& text);
// By the file name: a stem ending in "_body" (trajectory_body.tum) is the
// body's, anything else the camera's.
TrajectoryFrame frame_of_file(const std::filesystem::path& trajectory_file);

// The ground-truth file of `path`: the path itself if it is a file, else in
// a dataset folder the file of `frame` when it has one (camera:
// groundtruth.tum, body: mav0/state_groundtruth_estimate0/data.csv), else
// the other. DataError naming the folder when it has neither.
std::filesystem::path find_groundtruth(const std::filesystem::path& path,
                                       TrajectoryFrame frame = TrajectoryFrame::Camera);

struct GroundTruth {
  std::vector<StampedPose> poses;
  std::filesystem::path file;  // what they were read from
  bool derived = false;        // from the other frame's file through cam0's T_BS
};
// The ground truth of `path` in `frame`. A file is read as it is (the caller
// says which frame it holds); a dataset folder gives its camera or body
// ground truth, derived from the other frame's through cam0's T_BS
// (mav0/cam0/sensor.yaml; identity without it) when the folder lacks that
// frame's own file (datasets/asl_dataset.h: read_sequence_groundtruth).
GroundTruth load_groundtruth(const std::filesystem::path& path, TrajectoryFrame frame);
// The dataset folder's scene.json next to a ground-truth file
// (DATASET/groundtruth.tum or DATASET/mav0/state_groundtruth_estimate0/data.csv);
// empty when there is none.
std::filesystem::path find_scene(const std::filesystem::path& groundtruth_file);
// FFC freeze windows of a simulator scene.json ("ffc_events": t_start_ns,
// duration_s; both cameras). DataError naming the file for malformed events.
std::vector<TimeWindow> ffc_windows_from_scene(const Json& scene, const std::filesystem::path& file);

// Everything `firebot eval` does.
struct EvalOptions {
  std::filesystem::path estimate;     // TUM or ASL file
  std::filesystem::path groundtruth;  // TUM or ASL file, or a dataset folder
  // The estimate's frame: which ground truth of a dataset folder it is
  // compared with. The body's is interpolated to the estimate's stamps.
  TrajectoryFrame frame = TrajectoryFrame::Camera;
  std::filesystem::path scene;        // empty: find_scene() of the ground truth
  std::filesystem::path out_dir;      // empty: the estimate's folder
  EvalSettings settings;              // ffc_windows are filled from the scene
  bool write_svg = true;
};
// Reads both trajectories (and the scene when there is one), evaluates,
// writes OUT/eval.json and OUT/eval.svg, and returns the json.
Json evaluate_files(const EvalOptions& options);

}  // namespace firebot::slam
