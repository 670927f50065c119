#include "slam/slam_system.h"

#include <algorithm>
#include <chrono>
#include <future>
#include <iostream>
#include <optional>

#include "core/error.h"
#include "core/progress.h"
#include "core/run_environment.h"
#include "datasets/asl_dataset.h"
#include "features/frame_preparation.h"
#include "slam/map_file.h"
#include "slam/slam_outputs.h"

namespace firebot::slam {
namespace fs = std::filesystem;

// ---- the system ---------------------------------------------------------------------

SlamSystem::SlamSystem(const SlamConfig& config, const StereoCamera& camera, bool deterministic)
    : config_(config),
      camera_(camera),
      deterministic_(deterministic || !config.mapping.threaded),
      pipeline_(std::make_unique<Pipeline>(config.pipeline, config.file + ": pipeline")),
      frontend_(std::make_unique<StereoFrontend>(*pipeline_, camera_, config_.frontend)),
      tracker_(config_, camera_, frontend_->levels(), atlas_),
      mapper_(config_, camera_, frontend_->levels(), atlas_) {
  if (!config_.loop_closing.vocabulary.empty()) {
    vocabulary_ = std::make_unique<places::Vocabulary>(places::Vocabulary::load(config_.loop_closing.vocabulary));
    const DescriptorInfo info = pipeline_->descriptor()->info();
    // The frontend hands float descriptors on as CV_32F rows.
    const int cv_type = info.binary() ? CV_8U : CV_32F;
    vocabulary_->check_compatible(pipeline_->name(), places::pipeline_hash(config_.pipeline), pipeline_->descriptor_type(),
                                  info.length, cv_type, info.norm,
                                  config_.file + ": \"loop_closing\": \"vocabulary\" " + config_.loop_closing.vocabulary);
    loop_closer_ = std::make_unique<LoopCloser>(config_, camera_, frontend_->levels(), atlas_, *vocabulary_);
    tracker_.set_similar_keyframes([this](const FrameFeatures& frame, const Map& map) {
      return loop_closer_->similar_keyframes(frame, map, 3);
    });
  }
  if (!deterministic_) {
    // The right image gets its own plugin instances: plugins are not
    // required to be safe for concurrent calls on one object.
    right_pipeline_ = std::make_unique<Pipeline>(config.pipeline, config.file + ": pipeline");
    right_frontend_ = std::make_unique<StereoFrontend>(*right_pipeline_, camera_, config_.frontend);
    mapping_thread_ = std::thread([this] { mapping_loop(); });
  }
}

SlamSystem::~SlamSystem() {
  {
    std::lock_guard<std::mutex> lock(queue_mutex_);
    stop_ = true;
  }
  queue_cv_.notify_all();
  if (mapping_thread_.joinable()) mapping_thread_.join();
}

void SlamSystem::mapping_loop() {
  for (;;) {
    std::pair<Map*, Id> job;
    {
      std::unique_lock<std::mutex> lock(queue_mutex_);
      queue_cv_.wait(lock, [this] { return stop_ || !queue_.empty(); });
      if (queue_.empty()) return;  // stop_ with nothing left
      job = queue_.front();
      queue_.pop_front();
      busy_ = true;
    }
    try {
      map_keyframe(*job.first, job.second);
    } catch (...) {
      std::lock_guard<std::mutex> lock(queue_mutex_);
      if (!mapping_error_) mapping_error_ = std::current_exception();
    }
    {
      std::lock_guard<std::mutex> lock(queue_mutex_);
      busy_ = false;
    }
    idle_cv_.notify_all();
  }
}

bool SlamSystem::mapping_idle() {
  if (deterministic_) return true;
  std::lock_guard<std::mutex> lock(queue_mutex_);
  if (mapping_error_) std::rethrow_exception(mapping_error_);
  return queue_.empty() && !busy_;
}

void SlamSystem::map_keyframe(Map& map, Id keyframe) {
  mapper_.process(map, keyframe);
  if (loop_closer_ && loop_closer_->process(map, keyframe)) {
    // Read here, in the thread that writes the closer's stats.
    loops_closed_ = loop_closer_->stats().loops;
    maps_merged_ = loop_closer_->stats().merges;
  }
}

void SlamSystem::hand_to_mapping(Map& map, Id keyframe) {
  if (deterministic_) {
    map_keyframe(map, keyframe);
    return;
  }
  {
    std::lock_guard<std::mutex> lock(queue_mutex_);
    queue_.emplace_back(&map, keyframe);
  }
  queue_cv_.notify_one();
}

void SlamSystem::finish() {
  if (deterministic_) return;
  std::unique_lock<std::mutex> lock(queue_mutex_);
  idle_cv_.wait(lock, [this] { return queue_.empty() && !busy_; });
  if (mapping_error_) std::rethrow_exception(mapping_error_);
}

namespace {
MapFileHeader header_for(const SlamConfig& config, const places::Vocabulary* vocabulary) {
  MapFileHeader h;
  h.pipeline_name = config.pipeline.value("name", "");
  h.pipeline_hash = places::pipeline_hash(config.pipeline);
  h.vocabulary_hash = vocabulary ? vocabulary->fingerprint() : "";
  return h;
}
}  // namespace

void SlamSystem::save_map(const fs::path& file) {
  finish();
  save_atlas(file, atlas_, header_for(config_, vocabulary_.get()));
}

void SlamSystem::load_map(const fs::path& file) {
  if (!atlas_.empty()) throw Error("load_map: the SLAM has started already; load a map before the first frame");
  load_atlas(file, atlas_, header_for(config_, vocabulary_.get()));
  if (loop_closer_) loop_closer_->index_atlas();
}

void SlamSystem::enable_imu(std::unique_ptr<ImuFusion> imu) {
  imu_ = std::move(imu);
  const ImuFusion* fusion = imu_.get();
  tracker_.set_motion_prior([fusion](TimestampNs t) { return fusion->predict(t); }, fusion->bridge_s());
  mapper_.set_inertial([fusion] { return fusion->mapping_context(); });
}

std::vector<std::string> SlamSystem::take_imu_messages() {
  return imu_ ? imu_->take_messages() : std::vector<std::string>{};
}

void SlamSystem::feed_imu(const FrameResult& r) {
  if (!imu_) return;
  // A new map's first pose is a prediction (or the origin), not a measurement.
  const bool visual = r.state == FrameState::Tracking || r.state == FrameState::Relocalised;
  long epoch = -1;
  if (!atlas_.empty()) {
    Map& map = atlas_.current();
    std::lock_guard<std::mutex> lock(map.mutex());
    epoch = static_cast<long>(map.id()) * 1000000L + map.corrections();
  }
  imu_->on_frame(r.t_ns, visual ? std::optional<Pose>(r.T_cw) : std::nullopt, epoch);
}

FrameFeatures SlamSystem::features(const StereoFrame& pair) {
  if (deterministic_) return frontend_->process(pair);
  // Right image beside the left one; the stereo search needs both.
  auto right_future = std::async(std::launch::async, [&] { return right_frontend_->describe_only(pair.right, pair.index, false); });
  FrameFeatures left = frontend_->describe_only(pair.left, pair.index, true);
  const FrameFeatures right = right_future.get();
  left.t_ns = pair.t_ns;
  frontend_->match_stereo(left, right, pair.left, pair.right);
  return left;
}

namespace {
double ms_between(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}
}  // namespace

FrameResult SlamSystem::track(FrameFeatures&& f) {
  const auto t0 = std::chrono::steady_clock::now();
  const bool idle = mapping_idle();
  FrameResult r = tracker_.track(std::move(f), idle);
  feed_imu(r);
  if (r.new_keyframe && imu_ && imu_->usable()) {
    // The keyframe's inertial state, before local mapping sees it.
    Map& map = atlas_.current();
    std::lock_guard<std::mutex> lock(map.mutex());
    if (KeyFrame* kf = map.keyframe(r.new_keyframe)) {
      kf->has_inertial = true;
      kf->velocity = imu_->state().v_wb;
      kf->bias = imu_->bias();
    }
  }
  r.tracking_ms = ms_between(t0, std::chrono::steady_clock::now());
  if (r.new_keyframe) hand_to_mapping(atlas_.current(), r.new_keyframe);
  return r;
}

FrameResult SlamSystem::process(const StereoFrame& pair, bool fresh) {
  if (!fresh) {
    FrameResult r = tracker_.propagate_frozen(pair.index, pair.t_ns);
    feed_imu(r);
    return r;
  }
  const auto t0 = std::chrono::steady_clock::now();
  FrameFeatures f = features(pair);
  const double frontend_ms = ms_between(t0, std::chrono::steady_clock::now());
  FrameResult r = track(std::move(f));
  r.frontend_ms = frontend_ms;
  return r;
}

FrameResult SlamSystem::process(StereoFrame& pair, FramePreparation& preparation) {
  const auto t0 = std::chrono::steady_clock::now();
  if (deterministic_) {
    const bool fresh = preparation.prepare(pair);
    const double prepare_ms = ms_between(t0, std::chrono::steady_clock::now());
    FrameResult r = process(pair, fresh);
    r.prepare_ms = prepare_ms;
    return r;
  }
  // Two lanes, one per camera: preparation then detection and description.
  // The sides share nothing but the read-only rectification and config.
  auto right_lane = std::async(std::launch::async, [&] {
    preparation.prepare(pair.right, Side::Right);
    return pair.right.frozen ? FrameFeatures{} : right_frontend_->describe_only(pair.right, pair.index, false);
  });
  preparation.prepare(pair.left, Side::Left);
  const double prepare_ms = ms_between(t0, std::chrono::steady_clock::now());
  FrameFeatures left;
  if (!pair.left.frozen) left = frontend_->describe_only(pair.left, pair.index, true);
  const FrameFeatures right = right_lane.get();
  if (pair.left.frozen || pair.right.frozen) {
    FrameResult r = tracker_.propagate_frozen(pair.index, pair.t_ns);
    feed_imu(r);
    r.prepare_ms = prepare_ms;
    return r;
  }
  left.t_ns = pair.t_ns;
  frontend_->match_stereo(left, right, pair.left, pair.right);
  const double frontend_ms = ms_between(t0, std::chrono::steady_clock::now()) - prepare_ms;
  FrameResult r = track(std::move(left));
  r.prepare_ms = prepare_ms;
  r.frontend_ms = frontend_ms;
  return r;
}

// ---- the run ------------------------------------------------------------------------

namespace {

struct LoadedDataset {
  std::unique_ptr<AslDataset> dataset;
  Rectification rectification;
};

LoadedDataset open_dataset(const fs::path& root, double alpha) {
  LoadedDataset d;
  d.dataset = std::make_unique<AslDataset>(root);
  const auto& calibration = d.dataset->calibration();
  if (!calibration)
    throw DataError(root / "mav0/cam0/sensor.yaml",
                    "no stereo calibration (cam0 and cam1 sensor.yaml with intrinsics and T_BS are needed; "
                    "`firebot calib` makes them)");
  if (d.dataset->pairs().empty()) throw DataError(root, "no stereo pairs (cam0 and cam1 share no timestamps)");
  d.rectification = build_rectification(*calibration, alpha);
  return d;
}

void blank_if_blacked_out(StereoFrame& pair, double t_s, const std::vector<std::pair<double, double>>& blackouts) {
  for (const auto& [start, end] : blackouts)
    if (t_s >= start && t_s < end) {
      // A covered lens or dense smoke: a flat image, so no detector fires.
      // Its level drifts a little from frame to frame, or the frozen-frame
      // detector would take it for an FFC freeze and propagate the pose.
      const double drift = static_cast<double>(pair.index % 64);
      for (Frame* f : {&pair.left, &pair.right}) {
        if (!f->raw16.empty()) f->raw16.setTo(cv::Scalar(f->source_bit_depth == 8 ? 96 + drift : 20000 + 8 * drift));
        if (!f->img8.empty()) f->img8.setTo(cv::Scalar(96 + drift));
      }
      return;
    }
}

// The IMU of the sequence for thermal-inertial mode, or a DataError that
// says what is missing.
std::unique_ptr<ImuFusion> open_imu(const ImuParams& params, const AslDataset& dataset, const Rectification& rect) {
  const fs::path folder = dataset.root() / "mav0" / "imu0";
  if (!dataset.imu_error().empty()) throw Error("thermal-inertial mode (--imu): " + dataset.imu_error());
  if (!dataset.imu_model())
    throw DataError(folder / "sensor.yaml", "thermal-inertial mode (--imu) needs the IMU's sensor.yaml (noise densities, T_BS)");
  if (dataset.imu().empty())
    throw DataError(folder / "data.csv", "thermal-inertial mode (--imu) needs IMU samples and there are none");
  Eigen::Matrix3d R1;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R1(r, c) = rect.R1(r, c);
  const Pose T_cb = camera_from_imu(*dataset.calibration(), *dataset.imu_model(), R1);
  auto fusion = std::make_unique<ImuFusion>(params, *dataset.imu_model(), dataset.imu(), (folder / "data.csv").string(), T_cb);
  fusion->add_read_warnings(dataset.imu_warnings());
  for (const std::string& line : fusion->take_messages()) std::cerr << line << "\n";
  return fusion;
}

std::string describe(const StereoSelfCalibration& s) {
  return "the stereo calibration does not fit these cameras: " + s.reason +
         ". Corrected the right camera for this run (distortion " + s.correction.text() +
         "; slam.json \"self_calibration\"). Recalibrate (firebot calib stereo) for a calibration that fits.";
}

}  // namespace

namespace {
// The run's description for the live view, and the publisher that feeds it.
std::unique_ptr<LivePublisher> start_live_feed(LiveFeed& feed, const SlamRunOptions& options,
                                               const LoadedDataset& loaded, SlamSystem& system) {
  LiveRunInfo info;
  info.dataset = options.dataset.string();
  info.pipeline = system.pipeline().name();
  info.config = options.config.file.empty() ? "built-in defaults" : options.config.file;
  info.width = loaded.rectification.size.width;
  info.height = loaded.rectification.size.height;
  feed.set_info(std::move(info));
  LivePublisherOptions publisher;
  if (options.config.thermal.hot_mask_enabled) publisher.hot_max_intensity = options.config.thermal.agc.max_intensity;
  Eigen::Matrix3d R1;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R1(r, c) = loaded.rectification.R1(r, c);
  return std::make_unique<LivePublisher>(feed, publisher, R1, system);
}
}  // namespace

SlamRunSummary run_slam(const SlamRunOptions& options) {
  LoadedDataset loaded = open_dataset(options.dataset, options.config.rectification_alpha);
  const AslDataset& dataset = *loaded.dataset;
  const StereoCamera camera = StereoCamera::from_rectification(loaded.rectification);
  FrameSelection selection;
  selection.first = options.first;
  if (options.count) selection.count = options.count;
  selection.stride = std::max<std::size_t>(1, options.stride);
  const std::vector<std::size_t> indices = dataset.select(selection);

  OutputWriter writer(options, dataset, loaded.rectification, camera);
  SlamSystem system(options.config, camera, options.deterministic);
  if (options.config.self_calibration.enabled && !indices.empty()) {
    const StereoSelfCalibration calibration =
        self_calibrate(dataset, indices, options.config, system.pipeline(), loaded.rectification);
    if (calibration.applied) {
      // P1 and P2 stay, so `camera` (and the system's) is the same.
      loaded.rectification =
          corrected_rectification(*dataset.calibration(), loaded.rectification, calibration.correction);
      std::cerr << "note: " << describe(calibration) << "\n";
    }
    writer.self_calibration(calibration.to_json(true), calibration.elapsed_ms);
  } else {
    writer.self_calibration(StereoSelfCalibration{}.to_json(false), 0.0);
  }
  if (options.config.imu.enabled) system.enable_imu(open_imu(options.config.imu, dataset, loaded.rectification));
  if (!options.load_map.empty()) system.load_map(options.load_map);
  FramePreparation preparation(options.config.thermal, loaded.rectification);
  PrefetchingReader reader(dataset, indices);
  Progress progress("slam", indices.size(), options.progress);

  // After `system`, so its map sampler stops before the system goes.
  std::unique_ptr<LivePublisher> live;
  if (options.live) live = start_live_feed(*options.live, options, loaded, system);

  SlamRunSummary summary;
  const auto wall_start = std::chrono::steady_clock::now();
  TimestampNs first_t = -1;
  const double period_s = indices.size() > 1 ? ns_to_seconds(dataset.pairs()[indices.back()].t_ns - dataset.pairs()[indices.front()].t_ns) /
                                                   static_cast<double>(indices.size() - 1)
                                             : 0.05;
  try {
    while (true) {
      if (options.stop_signal && options.stop_signal->load()) {
        summary.signal = options.stop_signal->load();
        break;
      }
      std::optional<StereoFrame> pair = reader.next();
      if (!pair) break;
      if (first_t < 0) first_t = pair->t_ns;
      blank_if_blacked_out(*pair, ns_to_seconds(pair->t_ns - first_t), options.blackouts);
      if (options.realtime) {
        // Play at the recording's pace: wait for early frames, drop late ones.
        const double due = ns_to_seconds(pair->t_ns - first_t);
        const double now = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
        if (now > due + period_s) {
          writer.dropped(pair->index, pair->t_ns);
          progress.advance();
          continue;
        }
        if (due > now) std::this_thread::sleep_for(std::chrono::duration<double>(due - now));
      }
      const auto t0 = std::chrono::steady_clock::now();
      const FrameResult result = system.process(*pair, preparation);
      const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      writer.frame(result, ms);
      if (live) live->after_frame(*pair, result, ms, ns_to_seconds(pair->t_ns - first_t));
      for (const std::string& line : system.take_imu_messages()) std::cerr << line << "\n";
      progress.advance();
    }
    system.finish();
  } catch (const std::exception& e) {
    progress.finish();
    try {
      system.finish();
    } catch (...) {
      // the first error is the one reported
    }
    writer.write(system, false, 0, e.what());
    if (options.live) options.live->finish(false);
    if (!options.save_map.empty()) {
      try {
        system.save_map(options.save_map);  // what was mapped so far is not lost
      } catch (...) {
        // the first error is the one reported
      }
    }
    throw;
  }
  progress.finish();
  summary.completed = summary.signal == 0;
  summary.run = writer.write(system, summary.completed, summary.signal, "");
  // A calibration that does not fit the cameras is silent otherwise: the run
  // tracks, only its depths and scale are off (slam/stereo_rows.h).
  if (const auto warning = system.stereo_rows().warning()) std::cerr << "warning: " << *warning << "\n";
  if (system.imu())
    if (const auto warning = system.imu()->rotation_warning()) std::cerr << "warning: imu: " << *warning << "\n";
  if (!options.save_map.empty()) system.save_map(options.save_map);
  if (options.live) options.live->finish(summary.completed);
  return summary;
}

}  // namespace firebot::slam
