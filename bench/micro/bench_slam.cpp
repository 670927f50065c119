// Stages of the stereo SLAM (slam/) on real simulated garage frames, single
// threaded, with the SLAM's own preparation (its thermal and rectification
// settings, slam::slam_config_from_json({}, ...) defaults):
//
// - BM_Slam_FrontendPair/<pipeline>: StereoFrontend::process on one prepared
//   640x512 pair (the middle of the garage-hot drive): detect both images,
//   describe, stereo search along the rows, sub-pixel refinement. SURF-BRIEF
//   is the SLAM's default config; ORB-BRIEF, ORB and GFTT-BRIEF are the rows
//   of configs/thesis.json. Counters: keypoints (left), stereo (left
//   keypoints with a stereo match).
// - BM_Slam_TrackFrame: Tracker::track of one frame against the map, over a
//   short sequence (kSequenceFrames pairs from the middle of the garage-hot
//   drive, SURF-BRIEF features computed once). The map is initialised from
//   the sequence's first frame and grown over kWarmupFrames frames (with
//   local mapping of their keyframes) before the first timed frame; then
//   each iteration tracks the next frame, round-robin, with the local
//   mapping of a new keyframe and the copy of the features outside the
//   timed region (PauseTiming); at the end of the sequence the state is
//   rebuilt, untimed. Counters (means per tracked frame): keypoints, stereo,
//   tracked (the map-point observations left as inliers of the final pose
//   optimisation), keyframes and lost (shares of the frames); rounds (state
//   rebuilds).
// - BM_Slam_LocalBA: local_bundle_adjustment on the window LocalMapper
//   builds for the last keyframe of the sequence above (the keyframe and
//   its covisible keyframes free, the keyframes that only see their points
//   fixed), after a deterministic run of the tracker and the local mapper
//   over the sequence. The map's state is already adjusted, so the problem
//   is perturbed deterministically before each solve (points by 1 % of
//   their depth, free poses by 1 cm and 0.2 deg) to give the solver the
//   work of a fresh keyframe; copying the problem is untimed. Counters:
//   keyframes (free), fixed_keyframes, points, observations, iterations
//   (of the solve), outliers, sequence_keyframes (of the map),
//   run_mean_iterations (the mean of the sequence's real BA runs, for
//   comparison).
// - BM_Slam_PoseOptimisation: optimise_pose (tracking's pose-only problem,
//   4 rounds of outlier re-classification) on up to 300 stereo / monocular
//   observations of the last keyframe's map points, from its pose moved by
//   3 cm and 0.5 deg. Counters: observations, inliers.
//
// Runs in well under a minute (most of it building the sequence once):
//   build/micro/bench/micro/firebot_micro --benchmark_filter='Slam|BM_Reference'
// ("Reference" alone would also run the simulator's per-pixel reference.)
// The filter keeps BM_Reference_OrbDetectAndCompute (textured image, the
// historical reference) and BM_Reference_OrbDetectAndCompute_GarageHot in the
// same invocation. Quote a stage as the ratio of its time to the
// reference's time of the same run, e.g. "FrontendPair/SURF-BRIEF = 4.1 x
// BM_Reference_OrbDetectAndCompute"; the garage-hot reference gives the same
// ratio on the same kind of image. Timings from different runs or machines
// are not comparable; ratios of one run are.

#include <benchmark/benchmark.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <set>
#include <stdexcept>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/calibration.h"
#include "datasets/sim/simulator.h"
#include "features/frame_preparation.h"
#include "features/pipeline.h"
#include "slam/frontend.h"
#include "slam/local_mapping.h"
#include "slam/map.h"
#include "slam/optimizer.h"
#include "slam/slam_config.h"
#include "slam/stereo_camera.h"
#include "slam/tracking.h"

namespace {

namespace slam = firebot::slam;
using firebot::Json;

constexpr int kSequenceFrames = 100;  // ~5 s of the drive at 20 Hz: about 10 keyframes
constexpr std::size_t kWarmupFrames = 5;
constexpr std::size_t kPoseObservations = 300;

slam::SlamConfig config_for(const std::string& pipeline) {
  if (pipeline == "SURF-BRIEF") return slam::slam_config_from_json(Json::object(), "default");
  const Json json = {{"pipeline_config", FIREBOT_SOURCE_DIR "/configs/thesis.json"}, {"pipeline_name", pipeline}};
  return slam::slam_config_from_json(json, "bench_slam(" + pipeline + ")");
}

// The first kSequenceFrames pairs from the middle of the garage-hot drive,
// prepared as run_slam() does, their default (SURF-BRIEF) features, and
// the map of a deterministic run of tracking and local mapping over them.
struct SlamSequence {
  slam::SlamConfig config = config_for("SURF-BRIEF");
  firebot::Rectification rectification;
  slam::StereoCamera camera;
  firebot::StereoFrame first_pair;  // prepared: the frontend benchmarks' pair
  std::unique_ptr<firebot::Pipeline> pipeline;
  std::unique_ptr<slam::StereoFrontend> frontend;  // its levels() serve tracking and mapping
  std::vector<slam::FrameFeatures> features;
  std::vector<bool> fresh;  // false: frozen (FFC), propagated, not tracked

  // The deterministic run's result.
  slam::Atlas atlas;
  std::unique_ptr<slam::Tracker> tracker;
  std::unique_ptr<slam::LocalMapper> mapper;

  SlamSequence() {
    cv::setNumThreads(1);
    const firebot::sim::Simulator simulator(firebot::sim::resolve_options("garage-hot", Json::object()));
    const int start = simulator.frame_count() / 2;  // as bench_frames.h: fire and smoke in view
    rectification = firebot::build_rectification(simulator.calibration(), config.rectification_alpha);
    camera = slam::StereoCamera::from_rectification(rectification);
    pipeline = std::make_unique<firebot::Pipeline>(config.pipeline, "bench_slam: pipeline");
    frontend = std::make_unique<slam::StereoFrontend>(*pipeline, camera, config.frontend);
    firebot::FramePreparation preparation(config.thermal, rectification);
    for (int k = 0; k < kSequenceFrames && start + k < simulator.frame_count(); ++k) {
      const int index = start + k;
      firebot::StereoFrame pair = simulator.render_pair(index);
      const bool is_fresh = preparation.prepare(pair);
      if (k == 0) first_pair = pair;
      features.push_back(is_fresh ? frontend->process(pair) : slam::FrameFeatures{});
      features.back().t_ns = pair.t_ns;
      features.back().index = pair.index;
      fresh.push_back(is_fresh);
    }
    tracker = std::make_unique<slam::Tracker>(config, camera, frontend->levels(), atlas);
    mapper = std::make_unique<slam::LocalMapper>(config, camera, frontend->levels(), atlas);
    for (std::size_t k = 0; k < features.size(); ++k) step(*tracker, *mapper, atlas, k);
  }

  slam::FrameFeatures copy_features(std::size_t k) const {
    slam::FrameFeatures f = features[k];
    f.descriptors = features[k].descriptors.clone();  // the keyframe keeps it: no sharing with the stored one
    return f;
  }

  // One frame as SlamSystem::process in deterministic mode.
  slam::FrameResult step(slam::Tracker& t, slam::LocalMapper& m, slam::Atlas& a, std::size_t k) const {
    if (!fresh[k]) return t.propagate_frozen(features[k].index, features[k].t_ns);
    slam::FrameResult r = t.track(copy_features(k), true);
    if (r.new_keyframe) m.process(a.current(), r.new_keyframe);
    return r;
  }

  // The newest live keyframe of the current map.
  const slam::KeyFrame& last_keyframe() const {
    const auto& kfs = atlas.maps().back()->keyframes();
    for (auto it = kfs.rbegin(); it != kfs.rend(); ++it)
      if (!it->second.bad) return it->second;
    throw std::runtime_error("bench_slam: the sequence made no keyframe");
  }
};

const SlamSequence& sequence() {
  static const SlamSequence s;
  return s;
}

void frontend_pair(benchmark::State& state, const std::string& name) {
  cv::setNumThreads(1);
  const SlamSequence& s = sequence();
  const slam::SlamConfig config = config_for(name);
  const firebot::Pipeline pipeline(config.pipeline, "bench_slam: " + name);
  slam::StereoFrontend frontend(pipeline, s.camera, config.frontend);
  slam::FrameFeatures f = frontend.process(s.first_pair);  // sets the levels from the first frame, as in a run
  for (auto _ : state) {
    f = frontend.process(s.first_pair);
    benchmark::DoNotOptimize(f.keypoints.data());
  }
  state.counters["keypoints"] = static_cast<double>(f.size());
  state.counters["stereo"] = static_cast<double>(f.stereo_count());
}

void BM_Slam_TrackFrame(benchmark::State& state) {
  cv::setNumThreads(1);
  const SlamSequence& s = sequence();
  struct Replay {
    slam::Atlas atlas;
    slam::Tracker tracker;
    slam::LocalMapper mapper;
    std::size_t next = 0;
    explicit Replay(const SlamSequence& seq)
        : tracker(seq.config, seq.camera, seq.frontend->levels(), atlas),
          mapper(seq.config, seq.camera, seq.frontend->levels(), atlas) {}
  };
  std::unique_ptr<Replay> replay;
  double keypoints = 0, stereo = 0, tracked = 0, keyframes = 0, lost = 0, rounds = 0;
  for (auto _ : state) {
    state.PauseTiming();
    // Frozen frames are propagated, not tracked: untimed, like the rebuild.
    while (replay && replay->next < s.features.size() && !s.fresh[replay->next])
      s.step(replay->tracker, replay->mapper, replay->atlas, replay->next++);
    if (!replay || replay->next >= s.features.size()) {
      replay.reset();
      replay = std::make_unique<Replay>(s);
      while (replay->next < kWarmupFrames || !s.fresh[replay->next])
        s.step(replay->tracker, replay->mapper, replay->atlas, replay->next++);
      ++rounds;
    }
    slam::FrameFeatures f = s.copy_features(replay->next);
    state.ResumeTiming();
    const slam::FrameResult r = replay->tracker.track(std::move(f), true);
    state.PauseTiming();
    if (r.new_keyframe) replay->mapper.process(replay->atlas.current(), r.new_keyframe);
    ++replay->next;
    keypoints += r.keypoints;
    stereo += r.stereo;
    tracked += r.tracked;
    keyframes += r.new_keyframe != 0;
    lost += r.state == slam::FrameState::Lost;
    state.ResumeTiming();
  }
  replay.reset();  // after the loop: untimed
  using C = benchmark::Counter;
  state.counters["keypoints"] = C(keypoints, C::kAvgIterations);
  state.counters["stereo"] = C(stereo, C::kAvgIterations);
  state.counters["tracked"] = C(tracked, C::kAvgIterations);
  state.counters["keyframes"] = C(keyframes, C::kAvgIterations);
  state.counters["lost"] = C(lost, C::kAvgIterations);
  state.counters["rounds"] = rounds;
}

// Deterministic perturbations (no RNG state shared with anything else).
double wobble(std::size_t i, int axis) { return std::sin(12.9898 * static_cast<double>(i) + 78.233 * axis); }

slam::Pose perturbed(const slam::Pose& T, double metres, double degrees, std::size_t seed) {
  const Eigen::Vector3d axis = Eigen::Vector3d(wobble(seed, 1), wobble(seed, 2), wobble(seed, 3)).normalized();
  slam::Pose D = slam::Pose::Identity();
  D.linear() = Eigen::AngleAxisd(degrees * EIGEN_PI / 180.0, axis).toRotationMatrix();
  D.translation() = metres * Eigen::Vector3d(wobble(seed, 4), wobble(seed, 5), wobble(seed, 6)).normalized();
  return D * T;
}

// The window LocalMapper::bundle_adjust builds for `keyframe_id`.
slam::BaProblem local_window(const SlamSequence& s, const slam::Map& map, slam::Id keyframe_id) {
  slam::BaProblem problem;
  std::vector<slam::Id> window = {keyframe_id};
  for (const auto& [kf, shared] : map.covisible(keyframe_id)) {
    if (static_cast<int>(window.size()) > s.config.mapping.covisible_keyframes) break;
    window.push_back(kf);
  }
  std::set<slam::Id> free_set(window.begin(), window.end()), points, fixed;
  for (slam::Id k : window)
    for (slam::Id p : map.keyframes().at(k).points)
      if (const slam::MapPoint* mp = p ? map.point(p) : nullptr; mp && !mp->bad) points.insert(p);
  for (slam::Id p : points)
    for (const auto& [kf, idx] : map.point(p)->observations)
      if (!free_set.count(kf)) fixed.insert(kf);
  const slam::Id first = map.keyframes().begin()->first;
  std::map<slam::Id, int> index;
  const auto add_pose = [&](slam::Id k, bool is_fixed) {
    index[k] = static_cast<int>(problem.poses.size());
    problem.poses.push_back(map.keyframes().at(k).T_cw);
    problem.pose_fixed.push_back(is_fixed);
  };
  for (slam::Id k : window) add_pose(k, k == first);
  for (slam::Id k : fixed) add_pose(k, true);
  if (std::none_of(problem.pose_fixed.begin(), problem.pose_fixed.end(), [](bool b) { return b; }))
    problem.pose_fixed[0] = true;
  for (slam::Id p : points) {
    const slam::MapPoint& mp = *map.point(p);
    const int pi = static_cast<int>(problem.points.size());
    problem.points.push_back(mp.position);
    for (const auto& [k, idx] : mp.observations) {
      if (!index.count(k)) continue;
      const slam::FrameFeatures& f = map.keyframes().at(k).features;
      const auto i = static_cast<std::size_t>(idx);
      slam::BaObservation o;
      o.pose = index[k];
      o.point = pi;
      o.obs = {f.keypoints[i].pt.x, f.keypoints[i].pt.y, f.depth[i] > 0 ? static_cast<double>(f.right_u[i]) : -1.0};
      o.information = s.frontend->levels().information(f.levels[i]);
      problem.observations.push_back(o);
    }
  }
  return problem;
}

void BM_Slam_LocalBA(benchmark::State& state) {
  const SlamSequence& s = sequence();
  const slam::Map& map = *s.atlas.maps().back();
  const slam::KeyFrame& kf = s.last_keyframe();
  slam::BaProblem base = local_window(s, map, kf.id);
  // Give the solver a fresh keyframe's work: the stored map is adjusted already.
  for (std::size_t i = 0; i < base.points.size(); ++i) {
    const double depth = (kf.T_cw * base.points[i]).norm();
    base.points[i] += 0.01 * depth * Eigen::Vector3d(wobble(i, 7), wobble(i, 8), wobble(i, 9)) / std::sqrt(3.0);
  }
  int free_poses = 0;
  for (std::size_t i = 0; i < base.poses.size(); ++i)
    if (!base.pose_fixed[i]) {
      base.poses[i] = perturbed(base.poses[i], 0.01, 0.2, i);
      ++free_poses;
    }
  slam::BaResult result;
  for (auto _ : state) {
    state.PauseTiming();
    slam::BaProblem problem = base;
    state.ResumeTiming();
    result = slam::local_bundle_adjustment(s.camera, problem, s.config.mapping.ba_iterations);
    benchmark::DoNotOptimize(problem.points.data());
    state.PauseTiming();
    problem = {};  // freed untimed
    state.ResumeTiming();
  }
  const slam::MappingStats& st = s.mapper->stats();
  state.counters["keyframes"] = free_poses;
  state.counters["fixed_keyframes"] = static_cast<double>(base.poses.size()) - free_poses;
  state.counters["points"] = static_cast<double>(base.points.size());
  state.counters["observations"] = static_cast<double>(base.observations.size());
  state.counters["iterations"] = result.iterations;
  state.counters["outliers"] = result.outliers;
  state.counters["sequence_keyframes"] = static_cast<double>(map.keyframes().size());
  state.counters["run_mean_iterations"] = st.ba_runs ? static_cast<double>(st.ba_iterations) / st.ba_runs : 0.0;
}

void BM_Slam_PoseOptimisation(benchmark::State& state) {
  const SlamSequence& s = sequence();
  const slam::Map& map = *s.atlas.maps().back();
  const slam::KeyFrame& kf = s.last_keyframe();
  std::vector<slam::PoseObservation> base;
  int stereo = 0;
  for (std::size_t i = 0; i < kf.points.size() && base.size() < kPoseObservations; ++i) {
    const slam::MapPoint* p = kf.points[i] ? map.point(kf.points[i]) : nullptr;
    if (!p || p->bad) continue;
    const slam::FrameFeatures& f = kf.features;
    slam::PoseObservation o;
    o.obs = {f.keypoints[i].pt.x, f.keypoints[i].pt.y, f.depth[i] > 0 ? static_cast<double>(f.right_u[i]) : -1.0};
    o.point = p->position;
    o.information = s.frontend->levels().information(f.levels[i]);
    stereo += o.obs.stereo();
    base.push_back(o);
  }
  const slam::Pose start = perturbed(kf.T_cw, 0.03, 0.5, 1);
  int inliers = 0;
  for (auto _ : state) {
    std::vector<slam::PoseObservation> obs = base;  // ~300 small structs: negligible next to the solve
    slam::Pose T = start;
    inliers = slam::optimise_pose(s.camera, T, obs, s.config.tracking.optimisation_rounds);
    benchmark::DoNotOptimize(T.data());
  }
  state.counters["observations"] = static_cast<double>(base.size());
  state.counters["stereo"] = stereo;
  state.counters["inliers"] = inliers;
}

// Registered at start, one per pipeline (names with '-' are no identifiers).
const bool kRegisteredSlam = [] {
  for (const char* name : {"SURF-BRIEF", "ORB-BRIEF", "ORB", "GFTT-BRIEF"})
    benchmark::RegisterBenchmark((std::string("BM_Slam_FrontendPair/") + name).c_str(),
                                 [name](benchmark::State& state) { frontend_pair(state, name); })
        ->Unit(benchmark::kMillisecond);
  return true;
}();

BENCHMARK(BM_Slam_TrackFrame)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Slam_LocalBA)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Slam_PoseOptimisation)->Unit(benchmark::kMillisecond);

}  // namespace
