#pragma once
// The SLAM as one object with a step function, and the whole run of a
// sequence (`firebot slam`) on top of it.
//
// SlamSystem owns the frontend, tracker, local mapper and atlas. In the
// default mode local mapping runs in its own thread and the right image's
// features are computed beside the left's; with `deterministic` everything
// runs in the caller's thread in a fixed order, so the same input gives the
// same bytes. No threads are started by a constructor that can fail, and
// the destructor stops and joins them, also during an exception.

#include <atomic>
#include <condition_variable>
#include <deque>
#include <filesystem>
#include <memory>
#include <mutex>
#include <thread>

#include "core/calibration.h"
#include "features/frame_preparation.h"
#include "features/pipeline.h"
#include "slam/frontend.h"
#include "slam/imu_fusion.h"
#include "slam/live_feed.h"
#include "slam/local_mapping.h"
#include "slam/loop_closing.h"
#include "slam/map.h"
#include "slam/slam_config.h"
#include "slam/tracking.h"

namespace firebot::slam {

class SlamSystem {
 public:
  SlamSystem(const SlamConfig& config, const StereoCamera& camera, bool deterministic);
  ~SlamSystem();
  SlamSystem(const SlamSystem&) = delete;
  SlamSystem& operator=(const SlamSystem&) = delete;

  // One prepared (rectified) pair; `fresh` false when core flagged it frozen.
  FrameResult process(const StereoFrame& pair, bool fresh);
  // One loaded pair: prepared here (both sides at once in the default
  // mode, each side's preparation beside its feature detection), then
  // processed. `prepare_ms` of the result is the preparation's share.
  FrameResult process(StereoFrame& pair, FramePreparation& preparation);
  // Waits until local mapping has processed every keyframe handed to it.
  void finish();

  // The atlas to and from a map file (slam/map_file.h). A loaded atlas is
  // tracked into (relocalisation, with the vocabulary's help) and extended;
  // load before the first frame. A file of another pipeline or vocabulary
  // is refused, naming both.
  void save_map(const std::filesystem::path& file);
  // Thermal-inertial mode: the IMU's prediction becomes tracking's motion
  // prior (and bridge). Before the first frame.
  void enable_imu(std::unique_ptr<ImuFusion> imu);
  // Null in stereo mode.
  const ImuFusion* imu() const { return imu_.get(); }
  // Console lines of the IMU since the last call.
  std::vector<std::string> take_imu_messages();
  void load_map(const std::filesystem::path& file);

  const Atlas& atlas() const { return atlas_; }
  Atlas& atlas() { return atlas_; }
  const MappingStats& mapping_stats() const { return mapper_.stats(); }
  // Null when the config names no vocabulary (no loop closing).
  const LoopCloser* loop_closer() const { return loop_closer_.get(); }
  const places::Vocabulary* vocabulary() const { return vocabulary_.get(); }
  const Pipeline& pipeline() const { return *pipeline_; }
  const StereoCamera& camera() const { return camera_; }
  const SlamConfig& config() const { return config_; }
  bool deterministic() const { return deterministic_; }
  // Loops closed and maps merged so far; safe from any thread (the closer's
  // own stats are written by the mapping thread).
  int loops_closed() const { return loops_closed_; }
  int maps_merged() const { return maps_merged_; }
  // Where the last frame's tracked keypoints lie in the left image (empty
  // when it was not tracked); the caller's thread, after process().
  const std::vector<cv::Point2f>& tracked_keypoints() const { return tracker_.tracked_keypoints(); }
  // The row differences of the stereo matches so far (the calibration's
  // fit, slam/stereo_rows.h); the caller's thread, after process().
  const StereoRowStats& stereo_rows() const { return frontend_->row_stats(); }

 private:
  void mapping_loop();
  void hand_to_mapping(Map& map, Id keyframe);
  void map_keyframe(Map& map, Id keyframe);  // local mapping, then loop closing
  bool mapping_idle();
  FrameFeatures features(const StereoFrame& pair);
  FrameResult track(FrameFeatures&& features);
  void feed_imu(const FrameResult& result);

  SlamConfig config_;
  StereoCamera camera_;
  bool deterministic_;
  std::unique_ptr<Pipeline> pipeline_, right_pipeline_;
  std::unique_ptr<StereoFrontend> frontend_, right_frontend_;
  Atlas atlas_;
  Tracker tracker_;
  LocalMapper mapper_;
  std::unique_ptr<places::Vocabulary> vocabulary_;
  std::unique_ptr<LoopCloser> loop_closer_;
  std::unique_ptr<ImuFusion> imu_;
  std::atomic<int> loops_closed_{0}, maps_merged_{0};

  std::mutex queue_mutex_;
  std::condition_variable queue_cv_, idle_cv_;
  std::deque<std::pair<Map*, Id>> queue_;
  bool busy_ = false, stop_ = false;
  std::exception_ptr mapping_error_;
  std::thread mapping_thread_;
};

struct SlamRunOptions {
  std::filesystem::path dataset;
  std::filesystem::path out_dir;
  SlamConfig config;
  bool deterministic = false;
  bool realtime = false;
  std::size_t first = 0, count = 0, stride = 1;  // count 0 = all
  std::filesystem::path load_map, save_map;       // empty: none
  int progress = -1;                             // Progress's enabled flag
  const std::atomic<int>* stop_signal = nullptr; // nonzero: stop, write outputs (the signal number)
  // [start, end) seconds from the first frame in which both images are
  // blanked (uniform), as if the lenses were covered.
  std::vector<std::pair<double, double>> blackouts;
  // Not null: every frame and the growing map are published into it
  // (slam/live_feed.h; `firebot slam --serve`), and finish() is called at the end.
  LiveFeed* live = nullptr;
};

struct SlamRunSummary {
  bool completed = false;
  int signal = 0;  // the signal that stopped the run, 0 if none
  Json run;        // what slam.json holds
};

// Runs the SLAM over the dataset and writes trajectory.tum,
// trajectory_body.tum, keyframes.tum, map.ply, map_filtered.ply and slam.json
// (and timing.json in deterministic mode) into out_dir. The outputs are also
// written, with "completed": false, when an error stops the run (then the
// error propagates) or a stop signal arrives.
SlamRunSummary run_slam(const SlamRunOptions& options);

}  // namespace firebot::slam
