#pragma once
// What a running SLAM shows the outside while it runs (the operator view,
// `firebot slam --serve`): the latest frame and the map as it grows.
//
// LiveFeed is a mailbox between the SLAM's thread (the producer) and one
// consumer thread (the view server's pump). The producer only ever holds its
// mutex to move a value in: it never waits for the consumer, whatever the
// consumer or its clients do. Frames overwrite each other (only the latest
// matters); map batches queue up to a bound, and when the consumer falls
// further behind they are dropped and the producer is asked for the whole
// map next time instead (wants_full_map()).
//
// LivePublisher decides what to put into the feed: after each frame, in the
// SLAM's thread, the frame at most `max_rate_hz` (wall clock); from a thread
// of its own that reads the map only when its mutex is free, the points and
// keyframes that are new since the last batch, and every `full_refresh_s`,
// after a loop closure or merge and on a new map, the whole current map
// (bundle adjustment moves points; the consumer diffs the full map against
// what it has). Everything is
// in the output world frame of map.ply and trajectory.tum (the first
// physical left camera's).

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "core/frame.h"
#include "slam/map.h"
#include "slam/tracking.h"

namespace firebot::slam {

class SlamSystem;

struct LivePoint {
  Id id = 0;
  float x = 0, y = 0, z = 0;
  std::uint8_t intensity = 0;
};

struct LiveKeyframe {
  Id id = 0;
  float x = 0, y = 0, z = 0;  // camera centre
};

struct LiveFrame {
  std::uint64_t seq = 0;  // frames the SLAM finished before this one + 1
  std::size_t index = 0;
  double t_s = 0;  // since the run's first frame
  FrameState state = FrameState::NotInitialised;
  bool has_pose = false;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();              // camera centre, world
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();    // camera -> world
  int map_id = -1, tracked = 0, keypoints = 0, keyframes = 0, maps = 0, loops = 0, merges = 0;
  double frame_ms = 0;
  double tracked_unix_ms = 0;  // when the SLAM finished it (system clock)
  cv::Mat img8;                // the rectified left 8-bit image (owned copy)
  cv::Mat hot;                 // CV_8UC1, 255 where raw > I_max; empty when no hot mask
  std::vector<cv::Point2f> features;  // tracked keypoints in img8
};

struct LiveMapBatch {
  bool full = false;  // the whole current map (else what is new since the last batch)
  int map_id = -1;
  std::vector<LivePoint> points;
  std::vector<LiveKeyframe> keyframes;
};

struct LiveRunInfo {
  std::string dataset, pipeline, config;
  int width = 0, height = 0;
};

class LiveFeed {
 public:
  explicit LiveFeed(std::size_t max_pending_batches = 64) : max_pending_(max_pending_batches) {}

  // ---- producer (the SLAM's thread) ----
  void set_info(LiveRunInfo info);
  void publish_frame(LiveFrame&& frame);
  void publish_map(LiveMapBatch&& batch);
  // Every frame the SLAM finished, published or not (for the rate and
  // "frames behind"); lock-free.
  void frame_done() { frames_done_.fetch_add(1, std::memory_order_relaxed); }
  // The run has ended (also after an error: completed false).
  void finish(bool completed);
  // True once after batches were dropped: the next batch should be full.
  bool take_full_map_request();

  // ---- consumer ----
  struct Taken {
    std::optional<LiveFrame> frame;  // the latest, when there is a new one
    std::vector<LiveMapBatch> batches;
    bool finished = false, completed = false;
    std::uint64_t frames_done = 0;
  };
  Taken take();
  // Waits until something was published after the last take() or `timeout`.
  void wait(std::chrono::milliseconds timeout);
  LiveRunInfo info() const;
  std::uint64_t frames_done() const { return frames_done_.load(std::memory_order_relaxed); }

 private:
  const std::size_t max_pending_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  LiveRunInfo info_;
  std::optional<LiveFrame> frame_;
  std::vector<LiveMapBatch> batches_;
  bool finished_ = false, completed_ = false, full_requested_ = false, news_ = false;
  std::atomic<std::uint64_t> frames_done_{0};
};

struct LivePublisherOptions {
  double max_rate_hz = 10;      // frames into the feed, at most (the view's pump rate)
  double full_refresh_s = 2.0;  // the whole map at least this often
  int hot_max_intensity = 0;    // > 0: raw values above it are hot (the AGC's I_max)
  double map_period_s = 0.2;    // new points and keyframes this often
};

class LivePublisher {
 public:
  // R1: the rectification's rotation of the left camera (rectified <- physical).
  // Starts the map sampler's thread; the destructor stops it (before the
  // SlamSystem goes: declare the publisher after the system).
  LivePublisher(LiveFeed& feed, LivePublisherOptions options, const Eigen::Matrix3d& R1, SlamSystem& system);
  ~LivePublisher();
  LivePublisher(const LivePublisher&) = delete;
  LivePublisher& operator=(const LivePublisher&) = delete;

  // After each frame, in the SLAM's thread: at most max_rate_hz a copy of
  // the image and the pose, never a lock of the map.
  void after_frame(const StereoFrame& pair, const FrameResult& result, double frame_ms, double t_s);

 private:
  // The map is read by a thread of its own every `map_period_s`, and only
  // when its mutex is free (try_lock): tracking and mapping never wait for it.
  void sample_loop();
  void sample_map(bool full);
  Eigen::Vector3d to_output(const Eigen::Vector3d& p_rect) const { return R1_.transpose() * p_rect; }

  LiveFeed& feed_;
  LivePublisherOptions options_;
  Eigen::Matrix3d R1_;
  SlamSystem& system_;
  std::uint64_t seq_ = 0;
  std::chrono::steady_clock::time_point last_frame_{};
  bool any_frame_ = false;
  std::atomic<int> current_map_{-1}, keyframes_{0};

  // The sampler's own state.
  std::chrono::steady_clock::time_point last_full_{};
  bool any_full_ = false;
  int last_map_ = -1, last_corrections_ = 0;
  Id last_point_ = 0, last_keyframe_ = 0;  // the newest sent (ids grow)
  std::mutex stop_mutex_;
  std::condition_variable stop_cv_;
  bool stop_ = false;
  std::thread sampler_;
};

}  // namespace firebot::slam
