#include "slam/live_feed.h"

#include <algorithm>
#include <utility>

#include <opencv2/core.hpp>

#include "core/background_thread.h"
#include "slam/slam_system.h"

namespace firebot::slam {

// ---- LiveFeed ------------------------------------------------------------------

void LiveFeed::set_info(LiveRunInfo info) {
  std::lock_guard<std::mutex> lock(mutex_);
  info_ = std::move(info);
}

void LiveFeed::publish_frame(LiveFrame&& frame) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    frame_ = std::move(frame);
    news_ = true;
  }
  cv_.notify_all();
}

void LiveFeed::publish_map(LiveMapBatch&& batch) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (batch.full) batches_.clear();  // a full map supersedes everything before it
    if (batches_.size() >= max_pending_) {
      // The consumer is far behind: what is queued is dropped, and the next
      // batch will be the whole map again.
      batches_.clear();
      full_requested_ = true;
    } else {
      batches_.push_back(std::move(batch));
    }
    news_ = true;
  }
  cv_.notify_all();
}

void LiveFeed::finish(bool completed) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    finished_ = true;
    completed_ = completed;
    news_ = true;
  }
  cv_.notify_all();
}

bool LiveFeed::take_full_map_request() {
  std::lock_guard<std::mutex> lock(mutex_);
  return std::exchange(full_requested_, false);
}

LiveFeed::Taken LiveFeed::take() {
  std::lock_guard<std::mutex> lock(mutex_);
  Taken taken;
  taken.frame = std::move(frame_);
  frame_.reset();
  taken.batches = std::move(batches_);
  batches_.clear();
  taken.finished = finished_;
  taken.completed = completed_;
  taken.frames_done = frames_done();
  news_ = false;
  return taken;
}

void LiveFeed::wait(std::chrono::milliseconds timeout) {
  std::unique_lock<std::mutex> lock(mutex_);
  cv_.wait_for(lock, timeout, [this] { return news_; });
}

LiveRunInfo LiveFeed::info() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return info_;
}

// ---- LivePublisher ---------------------------------------------------------------

LivePublisher::LivePublisher(LiveFeed& feed, LivePublisherOptions options, const Eigen::Matrix3d& R1,
                             SlamSystem& system)
    : feed_(feed), options_(options), R1_(R1), system_(system) {
  sampler_ = std::thread([this] {
    // Normal priority, unlike the view's threads: it holds the map mutex
    // while it copies, and a copy preempted at idle priority would keep
    // tracking and mapping waiting for the lock.
    name_this_thread("live-map");
    sample_loop();
  });
}

LivePublisher::~LivePublisher() {
  {
    std::lock_guard<std::mutex> lock(stop_mutex_);
    stop_ = true;
  }
  stop_cv_.notify_all();
  sampler_.join();
  // The run is over: the map as it ended (nothing else holds the mutex now).
  if (current_map_ >= 0) sample_map(true);
}

namespace {
double unix_ms_now() {
  return std::chrono::duration<double, std::milli>(std::chrono::system_clock::now().time_since_epoch()).count();
}
}  // namespace

void LivePublisher::after_frame(const StereoFrame& pair, const FrameResult& result, double frame_ms, double t_s) {
  ++seq_;
  feed_.frame_done();
  if (result.map_id >= 0) current_map_ = result.map_id;
  const auto now = std::chrono::steady_clock::now();
  const double since_frame = std::chrono::duration<double>(now - last_frame_).count();
  if (any_frame_ && options_.max_rate_hz > 0 && since_frame < 1.0 / options_.max_rate_hz) return;
  any_frame_ = true;
  last_frame_ = now;

  LiveFrame frame;
  frame.seq = seq_;
  frame.index = result.index;
  frame.t_s = t_s;
  frame.state = result.state;
  frame.has_pose = result.has_pose;
  if (result.has_pose) {
    // Physical camera <- rectified camera, as OutputWriter::to_output_frame.
    const Pose T_wc = result.T_cw.inverse();
    frame.position = to_output(T_wc.translation());
    frame.rotation = Eigen::Quaterniond(R1_.transpose() * T_wc.linear() * R1_).normalized();
  }
  frame.map_id = result.map_id;
  frame.tracked = result.tracked;
  frame.keypoints = result.keypoints;
  frame.keyframes = keyframes_;
  frame.maps = static_cast<int>(system_.atlas().map_count());
  frame.loops = system_.loops_closed();
  frame.merges = system_.maps_merged();
  frame.frame_ms = frame_ms;
  frame.tracked_unix_ms = unix_ms_now();
  pair.left.img8.copyTo(frame.img8);
  if (options_.hot_max_intensity > 0 && !pair.left.raw16.empty() && pair.left.raw16.type() == CV_16UC1)
    cv::compare(pair.left.raw16, cv::Scalar(options_.hot_max_intensity), frame.hot, cv::CMP_GT);
  frame.features = system_.tracked_keypoints();
  feed_.publish_frame(std::move(frame));
}

void LivePublisher::sample_loop() {
  const auto period = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(std::max(0.02, options_.map_period_s)));
  std::unique_lock<std::mutex> lock(stop_mutex_);
  while (!stop_cv_.wait_for(lock, period, [this] { return stop_; })) {
    lock.unlock();
    const auto now = std::chrono::steady_clock::now();
    const int map_id = current_map_;
    const bool full = !any_full_ || map_id != last_map_ ||
                      std::chrono::duration<double>(now - last_full_).count() >= options_.full_refresh_s ||
                      feed_.take_full_map_request();
    if (map_id >= 0) sample_map(full);
    lock.lock();
  }
}

void LivePublisher::sample_map(bool full) {
  const int map_id = current_map_;
  Map* map = system_.atlas().map(map_id);
  if (!map) return;
  std::unique_lock<std::mutex> lock(map->mutex(), std::try_to_lock);
  if (!lock.owns_lock()) return;  // busy: next time
  full = full || map->corrections() != last_corrections_;
  LiveMapBatch batch;
  batch.full = full;
  batch.map_id = map_id;
  const auto& points = map->points();
  for (auto it = full ? points.begin() : points.upper_bound(last_point_); it != points.end(); ++it) {
    const MapPoint& p = it->second;
    if (p.bad) continue;
    const Eigen::Vector3f w = to_output(p.position).cast<float>();
    batch.points.push_back({p.id, w.x(), w.y(), w.z(), p.intensity});
  }
  const auto& keyframes = map->keyframes();
  for (auto it = full ? keyframes.begin() : keyframes.upper_bound(last_keyframe_); it != keyframes.end(); ++it) {
    if (it->second.bad) continue;
    const Eigen::Vector3f c = to_output(it->second.T_wc().translation()).cast<float>();
    batch.keyframes.push_back({it->first, c.x(), c.y(), c.z()});
  }
  if (!points.empty()) last_point_ = std::max(last_point_, points.rbegin()->first);
  if (!keyframes.empty()) last_keyframe_ = std::max(last_keyframe_, keyframes.rbegin()->first);
  last_corrections_ = map->corrections();
  keyframes_ = static_cast<int>(keyframes.size());
  lock.unlock();
  if (full) {
    any_full_ = true;
    last_full_ = std::chrono::steady_clock::now();
    last_map_ = map_id;
  }
  if (full || !batch.points.empty() || !batch.keyframes.empty()) feed_.publish_map(std::move(batch));
}

}  // namespace firebot::slam
