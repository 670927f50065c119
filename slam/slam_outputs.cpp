#include "slam/slam_outputs.h"

#include <algorithm>
#include <fstream>
#include <numeric>

#include "core/error.h"
#include "core/run_environment.h"
#include "datasets/asl_dataset.h"
#include "slam/point_cloud.h"
#include "slam/trajectory.h"

namespace firebot::slam {
namespace fs = std::filesystem;
namespace {

StampedPose stamped(TimestampNs t, const Pose& T_wc) {
  StampedPose s;
  s.t_ns = t;
  s.position = T_wc.translation();
  s.orientation = Eigen::Quaterniond(T_wc.rotation()).normalized();
  return s;
}

void write_text(const fs::path& file, const std::string& text) { write_file_atomically(file, text); }

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const std::size_t i = static_cast<std::size_t>(pos);
  const double f = pos - static_cast<double>(i);
  return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v[i];
}

bool tracked_state(FrameState s) {
  return s == FrameState::Tracking || s == FrameState::Relocalised || s == FrameState::NewMap;
}

}  // namespace

OutputWriter::OutputWriter(const SlamRunOptions& options, const AslDataset& dataset, const Rectification& rect,
                           const StereoCamera& camera)
    : options_(options), dataset_path_(dataset.root().string()), dataset_pairs_(dataset.pairs().size()), camera_(camera) {
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R1_(r, c) = rect.R1(r, c);
  if (const auto& cal = dataset.calibration())
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) T_BS_.matrix()(r, c) = cal->left.T_BS(r, c);
  fs::create_directories(options.out_dir);
  if (!fs::is_directory(options.out_dir)) throw DataError(options.out_dir, "cannot create the output folder");
}

void OutputWriter::frame(const FrameResult& result, double ms) { records_.push_back({result, ms, false}); }

void OutputWriter::dropped(std::size_t index, TimestampNs t_ns) {
  Record r;
  r.result.index = index;
  r.result.t_ns = t_ns;
  r.dropped = true;
  records_.push_back(r);
}

void OutputWriter::interpolate_frozen(const std::vector<std::size_t>& posed, std::vector<Pose>& poses) const {
  auto frozen = [&](std::size_t k) { return records_[posed[k]].result.state == FrameState::Frozen; };
  std::size_t k = 0;
  while (k < posed.size()) {
    if (!frozen(k)) {
      ++k;
      continue;
    }
    std::size_t end = k;
    while (end < posed.size() && frozen(end)) ++end;
    // Only a freeze with tracked poses on both sides, in the same map, is
    // filled in; one at the end of the run keeps the motion model's poses.
    if (k > 0 && end < posed.size() &&
        records_[posed[k - 1]].result.map_id == records_[posed[end]].result.map_id) {
      const Pose& A = poses[k - 1];
      const Pose& B = poses[end];
      const double ta = static_cast<double>(records_[posed[k - 1]].result.t_ns);
      const double tb = static_cast<double>(records_[posed[end]].result.t_ns);
      const Eigen::Quaterniond qa(A.rotation()), qb(B.rotation());
      for (std::size_t j = k; j < end; ++j) {
        const double f = tb > ta ? (static_cast<double>(records_[posed[j]].result.t_ns) - ta) / (tb - ta) : 0.0;
        Pose T = Pose::Identity();
        T.linear() = qa.slerp(f, qb).toRotationMatrix();
        T.translation() = (1.0 - f) * A.translation() + f * B.translation();
        poses[j] = T;
      }
    }
    k = end;
  }
}

Pose OutputWriter::to_output_frame(const Pose& T_w_rect) const {
  Pose S = Pose::Identity();  // physical camera -> rectified camera
  S.linear() = R1_;
  return S.inverse() * T_w_rect * S;
}

namespace {

// What loop closing did: the vocabulary, counts, and every loop and merge
// with the keyframes it joined and how far the query keyframe moved.
Json loop_closing_json(const SlamSystem& system) {
  const LoopCloser* closer = system.loop_closer();
  if (!closer) return {{"enabled", false}};
  const auto& info = system.vocabulary()->info();
  const LoopClosingStats& st = closer->stats();
  Json events = Json::array();
  for (const LoopEvent& e : closer->events())
    events.push_back({{"kind", e.kind}, {"query_keyframe", e.query_keyframe}, {"match_keyframe", e.match_keyframe},
                      {"query_map", e.query_map}, {"match_map", e.match_map}, {"t_query", e.t_query_s},
                      {"t_match", e.t_match_s}, {"score", e.score}, {"bow_matches", e.bow_matches},
                      {"inliers", e.inliers}, {"correction_m", e.correction_m}, {"correction_deg", e.correction_deg},
                      {"points_fused", e.points_fused}, {"keyframes_moved", e.keyframes_moved},
                      {"pose_graph_cost_before", e.pose_graph_cost_before},
                      {"pose_graph_cost_after", e.pose_graph_cost_after}});
  return {{"enabled", true},
          {"vocabulary",
           {{"file", system.config().loop_closing.vocabulary}, {"descriptor", info.descriptor_type},
            {"pipeline", info.pipeline_name}, {"words", system.vocabulary()->words()},
            {"branching", info.branching}, {"levels", info.levels}, {"scoring", places::to_string(info.scoring)}}},
          {"keyframes", st.keyframes}, {"queries", st.queries}, {"candidates", st.candidates},
          {"consistent", st.consistent}, {"rejected", st.rejected}, {"loops", st.loops}, {"merges", st.merges},
          {"global_ba_runs", st.global_ba_runs}, {"events", events}};
}

// The IMU's report, with gravity also in the output frame (the first
// frame's physical camera, as trajectory.tum), so it compares with the
// ground truth directly.
Json imu_json(const SlamSystem& system, const Eigen::Matrix3d& R1) {
  if (!system.imu()) return {{"enabled", false}};
  Json j = system.imu()->report();
  const Eigen::Vector3d g = R1.transpose() * system.imu()->gravity_w();
  j["gravity_output_frame"] = {g[0], g[1], g[2]};
  return j;
}

}  // namespace

Json OutputWriter::write(SlamSystem& system, bool completed, int signal, const std::string& error) {
  const fs::path out = options_.out_dir;
  Atlas& atlas = system.atlas();
  std::vector<std::unique_lock<std::mutex>> locks;
  for (const auto& m : atlas.maps()) locks.emplace_back(m->mutex());

  // A keyframe culled since is found through its parent (Map::keyframe_pose).
  auto keyframe_pose = [&](Id id) -> std::optional<Pose> {
    for (const auto& m : atlas.maps())
      if (auto T = m->keyframe_pose(id)) return T;
    return std::nullopt;
  };

  // Trajectories: every pose as it stands after the last bundle adjustment.
  std::vector<std::size_t> posed;  // indices into records_
  std::vector<Pose> world_poses;   // T_wc in the output frame, one per posed record
  for (std::size_t i = 0; i < records_.size(); ++i) {
    const Record& r = records_[i];
    if (r.dropped || !r.result.has_pose) continue;
    Pose T_cw = r.result.T_cw;
    if (const auto ref = r.result.reference_keyframe ? keyframe_pose(r.result.reference_keyframe) : std::nullopt)
      T_cw = r.result.T_c_ref * *ref;
    posed.push_back(i);
    world_poses.push_back(to_output_frame(T_cw.inverse()));
  }
  if (options_.config.atlas.interpolate_frozen) interpolate_frozen(posed, world_poses);
  std::vector<StampedPose> camera_poses, body_poses;
  std::vector<Eigen::Vector3d> positions;
  std::vector<Eigen::Matrix3d> rotations;
  const Pose T_SB = T_BS_.inverse();
  for (std::size_t k = 0; k < posed.size(); ++k) {
    const TimestampNs t = records_[posed[k]].result.t_ns;
    const Pose& T_wc = world_poses[k];
    camera_poses.push_back(stamped(t, T_wc));
    body_poses.push_back(stamped(t, T_BS_ * T_wc * T_SB));
    positions.push_back(T_wc.translation());
    rotations.push_back(T_wc.rotation());
  }
  write_tum(out / "trajectory.tum", camera_poses);
  write_tum(out / "trajectory_body.tum", body_poses);

  std::vector<StampedPose> keyframe_poses;
  Json keyframes = Json::array(), maps = Json::array();
  std::vector<CloudPoint> cloud;
  std::size_t keyframe_bytes = 0, point_bytes = 0, keyframe_count = 0;
  for (const auto& m : atlas.maps()) {
    int live = 0;
    for (const auto& [id, kf] : m->keyframes()) {
      keyframe_poses.push_back(stamped(kf.features.t_ns, to_output_frame(kf.T_wc())));
      keyframes.push_back({{"id", id}, {"map", m->id()}, {"index", kf.features.index},
                           {"t", ns_to_seconds(kf.features.t_ns)}, {"keypoints", kf.features.size()},
                           {"points", std::count_if(kf.points.begin(), kf.points.end(), [](Id p) { return p != 0; })}});
      keyframe_bytes += kf.features.size() * (sizeof(cv::KeyPoint) + 2 * sizeof(float) + sizeof(int) + 1 + sizeof(Id)) +
                        kf.features.descriptors.total() * kf.features.descriptors.elemSize() + sizeof(KeyFrame);
      ++keyframe_count;
    }
    for (const auto& [id, p] : m->points()) {
      if (p.bad) continue;
      ++live;
      CloudPoint c;
      c.position = (R1_.transpose() * p.position).cast<float>();
      c.intensity = p.intensity;
      c.observations = static_cast<std::uint32_t>(p.observations.size());
      c.map_id = static_cast<std::uint32_t>(m->id());
      cloud.push_back(c);
      point_bytes += sizeof(MapPoint) + p.observations.size() * 48;  // a std::map node per observation
    }
    maps.push_back({{"id", m->id()}, {"keyframes", m->keyframes().size()}, {"points", live}});
  }
  std::sort(keyframe_poses.begin(), keyframe_poses.end(), [](const auto& a, const auto& b) { return a.t_ns < b.t_ns; });
  write_tum(out / "keyframes.tum", keyframe_poses);
  write_ply(out / "map.ply", cloud);

  const MapFilterConfig& mf = options_.config.map_filter;
  FloorPlane floor;
  const bool floor_from_trajectory_ok = mf.floor_from_trajectory && positions.size() >= 2;
  if (floor_from_trajectory_ok) floor = floor_from_trajectory(positions, rotations, mf.camera_height_m);
  else floor = floor_at_height(Eigen::Vector3d(0, -1, 0), -mf.floor_height_m);
  MapFilterParams filter;
  filter.min_height_above_floor_m = mf.min_height_above_floor_m;
  filter.neighbour_radius_m = mf.neighbour_radius_m;
  filter.min_neighbours = mf.min_neighbours;
  const std::vector<CloudPoint> filtered = filter_map(cloud, floor, filter);
  write_ply(out / "map_filtered.ply", filtered);

  // Per-frame records and totals.
  Json frames = Json::array();
  std::vector<double> ms;
  std::vector<double> stage_ms[3];
  int tracked = 0, frozen = 0, lost = 0, not_initialised = 0, dropped = 0, relocalised = 0, bridged = 0;
  for (const Record& r : records_) {
    Json f = {{"index", r.result.index}, {"t", ns_to_seconds(r.result.t_ns)}};
    if (r.dropped) {
      f["state"] = "dropped";
      ++dropped;
    } else {
      f["state"] = to_string(r.result.state);
      f["map"] = r.result.map_id;
      f["tracked"] = r.result.tracked;
      f["keypoints"] = r.result.keypoints;
      f["stereo"] = r.result.stereo;
      f["keyframe"] = r.result.new_keyframe != 0;
      if (!system.deterministic()) {
        f["ms"] = r.ms;
        f["stages_ms"] = {{"prepare", r.result.prepare_ms}, {"frontend", r.result.frontend_ms},
                          {"tracking", r.result.tracking_ms}};
      }
      stage_ms[0].push_back(r.result.prepare_ms);
      stage_ms[1].push_back(r.result.frontend_ms);
      stage_ms[2].push_back(r.result.tracking_ms);
      ms.push_back(r.ms);
      const FrameState s = r.result.state;
      tracked += tracked_state(s);
      frozen += s == FrameState::Frozen;
      lost += s == FrameState::Lost;
      not_initialised += s == FrameState::NotInitialised;
      relocalised += s == FrameState::Relocalised;
      bridged += s == FrameState::Bridged;
    }
    frames.push_back(f);
  }
  const MappingStats& st = system.mapping_stats();
  Json totals = {{"frames", records_.size()},
                 {"tracked", tracked},
                 {"frozen", frozen},
                 {"lost", lost},
                 {"not_initialised", not_initialised},
                 {"relocalised", relocalised},
                 {"bridged", bridged},
                 {"dropped", dropped},
                 {"maps", atlas.maps().size()},
                 {"keyframes", keyframe_count},
                 {"map_points", cloud.size()},
                 {"map_points_filtered", filtered.size()},
                 {"mapping",
                  {{"keyframes_processed", st.keyframes}, {"points_triangulated", st.points_triangulated},
                   {"points_fused", st.points_fused}, {"points_culled", st.points_culled},
                   {"keyframes_culled", st.keyframes_culled}, {"ba_runs", st.ba_runs},
                   {"ba_iterations", st.ba_iterations}, {"ba_outliers", st.ba_outliers}}}};
  const double mean_ms = ms.empty() ? 0.0 : std::accumulate(ms.begin(), ms.end(), 0.0) / static_cast<double>(ms.size());
  Json timing = {{"created_utc", utc_now()},
                 {"environment", build_environment()},
                 {"median_ms_per_frame", percentile(ms, 0.5)},
                 {"mean_ms_per_frame", mean_ms},
                 {"p90_ms_per_frame", percentile(ms, 0.9)},
                 {"mapping_ms_per_keyframe", st.keyframes ? st.total_ms / st.keyframes : 0.0},
                 {"ba_ms_per_keyframe", st.keyframes ? st.ba_ms / st.keyframes : 0.0},
                 {"median_stage_ms",
                  {{"prepare", percentile(stage_ms[0], 0.5)}, {"frontend", percentile(stage_ms[1], 0.5)},
                   {"tracking", percentile(stage_ms[2], 0.5)}}},
                 {"max_ms_per_frame", ms.empty() ? 0.0 : *std::max_element(ms.begin(), ms.end())},
                 {"loop_closing_ms", system.loop_closer() ? system.loop_closer()->stats().total_ms : 0.0},
                 {"global_ba_ms", system.loop_closer() ? system.loop_closer()->stats().global_ba_ms : 0.0},
                 {"self_calibration_ms", self_calibration_ms_},
                 {"peak_rss_bytes", peak_rss_bytes()},
                 {"bytes_per_keyframe", keyframe_count ? keyframe_bytes / keyframe_count : 0},
                 {"bytes_per_map_point", cloud.empty() ? 0 : point_bytes / cloud.size()}};

  Json run = {{"schema", "firebot.slam-run/1"},
              {"completed", completed},
              {"interrupted_by_signal", signal},
              {"error", error.empty() ? Json() : Json(error)},
              {"dataset", {{"path", dataset_path_}, {"pairs", dataset_pairs_}}},
              {"mode",
               {{"deterministic", system.deterministic()}, {"realtime", options_.realtime},
                {"threads", system.deterministic() ? 1 : 3}}},
              {"camera",
               {{"fx", camera_.fx}, {"fy", camera_.fy}, {"cx", camera_.cx}, {"cy", camera_.cy},
                {"baseline_m", camera_.baseline}, {"width", camera_.size.width}, {"height", camera_.size.height}}},
              {"floor",
               {{"from_trajectory", floor_from_trajectory_ok},
                {"normal", {floor.normal.x(), floor.normal.y(), floor.normal.z()}},
                {"offset", floor.offset}}},
              {"config", options_.config.effective},
              {"totals", totals},
              {"stereo_rows", system.stereo_rows().to_json()},
              {"self_calibration", self_calibration_},
              {"loop_closing", loop_closing_json(system)},
              {"imu", imu_json(system, R1_)},
              {"maps", maps},
              {"keyframes", keyframes},
              {"frames", frames}};
  if (system.deterministic()) {
    write_text(out / "timing.json", timing.dump(1) + "\n");
  } else {
    run["timing"] = timing;
  }
  write_text(out / "slam.json", run.dump(1) + "\n");
  if (system.deterministic()) run["timing"] = timing;  // returned to the caller, not written
  return run;
}

}  // namespace firebot::slam
