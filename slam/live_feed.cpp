#include "slam/live_feed.h"

#include <algorithm>
#include <utility>

#include <opencv2/core.hpp>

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

LivePublisher::LivePublisher(LiveFeed& feed, LivePublisherOptions options, const Eigen::Matrix3d& R1)
    : feed_(feed), options_(options), R1_(R1) {}

namespace {
double unix_ms_now() {
  return std::chrono::duration<double, std::milli>(std::chrono::system_clock::now().time_since_epoch()).count();
}
}  // namespace

void LivePublisher::after_frame(SlamSystem& system, const StereoFrame& pair, const FrameResult& result,
                                double frame_ms, double t_s) {
  ++seq_;
  feed_.frame_done();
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
  frame.maps = static_cast<int>(system.atlas().map_count());
  frame.loops = system.loops_closed();
  frame.merges = system.maps_merged();
  frame.frame_ms = frame_ms;
  frame.tracked_unix_ms = unix_ms_now();
  pair.left.img8.copyTo(frame.img8);
  if (options_.hot_max_intensity > 0 && !pair.left.raw16.empty() && pair.left.raw16.type() == CV_16UC1)
    cv::compare(pair.left.raw16, cv::Scalar(options_.hot_max_intensity), frame.hot, cv::CMP_GT);
  frame.features = system.tracked_keypoints();

  if (result.map_id >= 0) {
    const auto since_full = std::chrono::duration<double>(now - last_full_).count();
    bool full = !any_full_ || result.map_id != last_map_ || since_full >= options_.full_refresh_s ||
                feed_.take_full_map_request();
    if (Map* map = system.atlas().map(result.map_id)) {
      std::lock_guard<std::mutex> lock(map->mutex());
      frame.keyframes = static_cast<int>(map->keyframes().size());
      full = full || map->corrections() != last_corrections_;
    }
    publish_map(system, result.map_id, full);
  }
  feed_.publish_frame(std::move(frame));
}

void LivePublisher::publish_map(SlamSystem& system, int map_id, bool full) {
  Map* map = system.atlas().map(map_id);
  if (!map) return;
  LiveMapBatch batch;
  batch.full = full;
  batch.map_id = map_id;
  {
    // Only copies under the lock: tracking and mapping wait on it.
    std::lock_guard<std::mutex> lock(map->mutex());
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
  }
  if (full) {
    any_full_ = true;
    last_full_ = std::chrono::steady_clock::now();
    last_map_ = map_id;
  }
  if (full || !batch.points.empty() || !batch.keyframes.empty()) feed_.publish_map(std::move(batch));
}

}  // namespace firebot::slam
