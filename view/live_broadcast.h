#pragma once
// Turns a running SLAM's LiveFeed (slam/live_feed.h) into the Server-Sent
// Events of the operator view (web/API.md), for any number of clients.
//
// One pump thread takes what the SLAM published, at most `pump_hz` times a
// second and at once when it comes after that: it encodes the
// latest frame once (JPEG with hot pixels tinted, tracked features, pose,
// counts) and turns map batches into incremental `points` / `keyframes`
// events: new points as upserts, and for a whole-map batch the difference to
// what was sent (moved points, removed points), or a reset on a new map.
// Those events go into one log shared by every client; a client is a cursor
// into it. When the log holds more points than the map twice over (and more
// than `max_log_points`) it is compacted into one snapshot of the map that
// starts with a reset, so a client far behind or new simply replays the log
// from its start and memory stays bounded whatever the clients do. No
// client state lives in the SLAM's thread, and the SLAM never waits for a
// client (LiveFeed's rules).

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <mutex>
#include <string>
#include <thread>
#include <unordered_map>
#include <vector>

#include "core/params.h"
#include "slam/live_feed.h"

namespace firebot::view {

struct BroadcastOptions {
  double pump_hz = 10;
  int jpeg_quality = 80;
  std::size_t max_log_points = 500000;
  std::size_t snapshot_chunk_points = 50000;  // points per event of a snapshot
};

class LiveBroadcast {
 public:
  explicit LiveBroadcast(slam::LiveFeed& feed, BroadcastOptions options = {});
  ~LiveBroadcast();
  LiveBroadcast(const LiveBroadcast&) = delete;
  LiveBroadcast& operator=(const LiveBroadcast&) = delete;

  void start();  // the pump thread
  void stop();   // joins it; clients waiting in next_events() return

  // Where one client is in the stream.
  struct Cursor {
    bool started = false;
    std::uint64_t log_seq = 0;    // the last log entry sent
    std::uint64_t frame_seq = 0;  // the last frame sent
    bool end_sent = false;
  };
  // The events the client has not had yet; waits up to `timeout` for news,
  // then returns an SSE comment (a keep-alive that also finds dead clients).
  std::string next_events(Cursor& cursor, std::chrono::milliseconds timeout);

  // The server counts its open streams here: with none, frames are not
  // encoded at all (the map log is kept, for whoever connects).
  void attach() { ++listeners_; }
  void detach() { --listeners_; }

  // /api/info's live part.
  Json info() const;
  // One step of the pump (the thread calls it; tests call it directly).
  void pump_once();
  bool stopped() const;

  // For tests and the status: the points the clients' map holds now.
  std::size_t map_points() const;
  std::size_t log_entries() const;

 private:
  struct LogEntry {
    std::uint64_t seq;
    std::size_t points;
    std::string text;  // whole SSE events
  };
  struct ShownPoint {
    float x, y, z;
    std::uint8_t intensity;
  };
  void pump_loop();
  std::string frame_body(const slam::LiveFrame& frame, double fps);
  void apply_batch(const slam::LiveMapBatch& batch, std::vector<LogEntry>& out);
  std::vector<LogEntry> snapshot_entries();
  void append(std::vector<LogEntry>&& entries);
  double slam_fps(std::uint64_t frames_published);

  slam::LiveFeed& feed_;
  BroadcastOptions options_;

  // The pump's own state (only the pump thread touches it).
  std::unordered_map<slam::Id, ShownPoint> shown_;
  std::vector<slam::LiveKeyframe> keyframes_;
  int map_id_ = -1;
  std::uint64_t next_seq_ = 1;
  bool finished_seen_ = false;
  std::deque<std::pair<std::chrono::steady_clock::time_point, std::uint64_t>> rate_window_;
  cv::Mat colour_;                   // the tinted image, kept between frames
  std::vector<unsigned char> jpeg_;  // likewise the JPEG

  // Shared with the clients.
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<LogEntry> log_;
  std::size_t log_points_ = 0;
  std::uint64_t log_seq_ = 0;
  std::string frame_;  // the latest frame event's JSON without its closing brace
  std::uint64_t frame_seq_ = 0, frame_slam_seq_ = 0, slam_frames_ = 0;
  bool finished_ = false, completed_ = false, stopped_ = false;
  std::size_t shown_count_ = 0;
  std::atomic<int> listeners_{0};

  std::thread pump_;
};

// Helpers, public for their tests.
std::string base64_encode(const unsigned char* data, std::size_t size);
// The AGC'd image as a JPEG, hot pixels tinted red-orange, grey when `hot`
// is empty; `scratch` and `jpeg` may be kept from call to call. The second
// form also gives grey for a mask with nothing hot.
void frame_jpeg(const cv::Mat& img8, const cv::Mat& hot, int quality, cv::Mat& scratch, std::vector<unsigned char>& jpeg);
std::vector<unsigned char> frame_jpeg(const cv::Mat& img8, const cv::Mat& hot, int quality);

}  // namespace firebot::view
