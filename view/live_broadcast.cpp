#include "view/live_broadcast.h"

#include <charconv>
#include <cmath>
#include <unordered_set>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/background_thread.h"

namespace firebot::view {

// ---- text helpers ------------------------------------------------------------------

std::string base64_encode(const unsigned char* data, std::size_t size) {
  static constexpr char alphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((size + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < size; i += 3) {
    const unsigned v = (data[i] << 16) | (data[i + 1] << 8) | data[i + 2];
    out += alphabet[(v >> 18) & 63];
    out += alphabet[(v >> 12) & 63];
    out += alphabet[(v >> 6) & 63];
    out += alphabet[v & 63];
  }
  if (i < size) {
    const unsigned v = (data[i] << 16) | (i + 1 < size ? data[i + 1] << 8 : 0);
    out += alphabet[(v >> 18) & 63];
    out += alphabet[(v >> 12) & 63];
    out += i + 1 < size ? alphabet[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

namespace {

// Millimetres are enough for a map drawn on a screen, and keep events short.
void append_number(std::string& out, double v, int decimals) {
  char buf[32];
  if (!std::isfinite(v)) v = 0;
  const auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed, decimals);
  out.append(buf, r.ptr);
}

void append_integer(std::string& out, std::uint64_t v) {
  char buf[24];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

std::string sse_event(const char* name, const std::string& data) {
  return std::string("event: ") + name + "\ndata: " + data + "\n\n";
}

double unix_ms_now() {
  return std::chrono::duration<double, std::milli>(std::chrono::system_clock::now().time_since_epoch()).count();
}

// {"reset":…,"map_id":…,"upsert":[id,x,y,z,i,…],"remove":[…]}
std::string points_event(bool reset, int map_id, const std::vector<std::pair<slam::Id, slam::LivePoint>>& upsert,
                         const std::vector<slam::Id>& remove) {
  std::string d = std::string("{\"reset\":") + (reset ? "true" : "false") + ",\"map_id\":" + std::to_string(map_id) +
                  ",\"upsert\":[";
  d.reserve(d.size() + upsert.size() * 36);
  bool first = true;
  for (const auto& [id, p] : upsert) {
    if (!first) d += ',';
    first = false;
    append_integer(d, id);
    d += ',';
    append_number(d, p.x, 3);
    d += ',';
    append_number(d, p.y, 3);
    d += ',';
    append_number(d, p.z, 3);
    d += ',';
    append_integer(d, p.intensity);
  }
  d += "],\"remove\":[";
  for (std::size_t i = 0; i < remove.size(); ++i) {
    if (i) d += ',';
    append_integer(d, remove[i]);
  }
  d += "]}";
  return sse_event("points", d);
}

std::string keyframes_event(bool reset, int map_id, const std::vector<slam::LiveKeyframe>& list) {
  std::string d = std::string("{\"reset\":") + (reset ? "true" : "false") + ",\"map_id\":" + std::to_string(map_id) +
                  ",\"list\":[";
  for (std::size_t i = 0; i < list.size(); ++i) {
    if (i) d += ',';
    append_integer(d, list[i].id);
    d += ',';
    append_number(d, list[i].x, 3);
    d += ',';
    append_number(d, list[i].y, 3);
    d += ',';
    append_number(d, list[i].z, 3);
  }
  d += "]}";
  return sse_event("keyframes", d);
}

bool moved(const slam::LivePoint& p, float x, float y, float z, std::uint8_t i) {
  // Below a millimetre the page would draw the same pixel.
  return std::abs(p.x - x) > 1e-3f || std::abs(p.y - y) > 1e-3f || std::abs(p.z - z) > 1e-3f || p.intensity != i;
}

}  // namespace

void frame_jpeg(const cv::Mat& img8, const cv::Mat& hot, int quality, cv::Mat& scratch,
                std::vector<unsigned char>& jpeg) {
  if (hot.empty() || hot.size() != img8.size()) {
    // Nothing hot: a grey JPEG.
    cv::imencode(".jpg", img8, jpeg, {cv::IMWRITE_JPEG_QUALITY, quality});
    return;
  }
  // Half the grey, half a flame colour (B, G, R) = (0, 90, 255), only where
  // hot: the structure stays visible. In a buffer kept between frames, as
  // fresh megabyte buffers cost a page fault per page on every frame.
  cv::cvtColor(img8, scratch, cv::COLOR_GRAY2BGR);
  for (int r = 0; r < img8.rows; ++r) {
    const std::uint8_t* h = hot.ptr<std::uint8_t>(r);
    const std::uint8_t* g = img8.ptr<std::uint8_t>(r);
    cv::Vec3b* out = scratch.ptr<cv::Vec3b>(r);
    for (int c = 0; c < img8.cols; ++c)
      if (h[c]) out[c] = cv::Vec3b(static_cast<std::uint8_t>(g[c] / 2), static_cast<std::uint8_t>(g[c] / 2 + 45),
                                   static_cast<std::uint8_t>(g[c] / 2 + 127));
  }
  cv::imencode(".jpg", scratch, jpeg, {cv::IMWRITE_JPEG_QUALITY, quality});
}

std::vector<unsigned char> frame_jpeg(const cv::Mat& img8, const cv::Mat& hot, int quality) {
  cv::Mat scratch;
  std::vector<unsigned char> jpeg;
  frame_jpeg(img8, hot.empty() || cv::countNonZero(hot) == 0 ? cv::Mat() : hot, quality, scratch, jpeg);
  return jpeg;
}

// ---- LiveBroadcast -----------------------------------------------------------------

LiveBroadcast::LiveBroadcast(slam::LiveFeed& feed, BroadcastOptions options) : feed_(feed), options_(options) {}

LiveBroadcast::~LiveBroadcast() { stop(); }

void LiveBroadcast::start() {
  if (!pump_.joinable())
    pump_ = std::thread([this] {
      become_background_thread("view-pump");  // never takes a core the SLAM wants
      pump_loop();
    });
}

void LiveBroadcast::stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopped_ = true;
  }
  cv_.notify_all();
  if (pump_.joinable()) pump_.join();
}

bool LiveBroadcast::stopped() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stopped_;
}

void LiveBroadcast::pump_loop() {
  // At most pump_hz, and as soon as the SLAM publishes after that: a frame
  // is encoded and sent the moment it comes, not at the next tick.
  const auto period = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(1.0 / std::max(0.5, options_.pump_hz)));
  while (!stopped()) {
    const auto next = std::chrono::steady_clock::now() + period;
    pump_once();
    {
      std::unique_lock<std::mutex> lock(mutex_);
      cv_.wait_until(lock, next, [this] { return stopped_; });
    }
    feed_.wait(std::chrono::milliseconds(200));
  }
}

double LiveBroadcast::slam_fps(std::uint64_t frames_published) {
  const auto now = std::chrono::steady_clock::now();
  rate_window_.emplace_back(now, frames_published);
  while (rate_window_.size() > 2 && now - rate_window_.front().first > std::chrono::seconds(2)) rate_window_.pop_front();
  const double span = std::chrono::duration<double>(now - rate_window_.front().first).count();
  if (span <= 0) return 0;
  return static_cast<double>(frames_published - rate_window_.front().second) / span;
}

std::string LiveBroadcast::frame_body(const slam::LiveFrame& f, double fps) {
  Json j = {{"seq", f.seq},
            {"index", f.index},
            {"t", f.t_s},
            {"state", slam::to_string(f.state)},
            {"has_pose", f.has_pose},
            {"p", {f.position.x(), f.position.y(), f.position.z()}},
            {"q", {f.rotation.w(), f.rotation.x(), f.rotation.y(), f.rotation.z()}},
            {"map_id", f.map_id},
            {"tracked", f.tracked},
            {"keypoints", f.keypoints},
            {"keyframes", f.keyframes},
            {"maps", f.maps},
            {"loops", f.loops},
            {"merges", f.merges},
            {"frame_ms", f.frame_ms},
            {"fps", fps},
            {"tracked_ms", f.tracked_unix_ms},
            {"width", f.img8.cols},
            {"height", f.img8.rows}};
  const int hot_pixels = f.hot.empty() ? 0 : cv::countNonZero(f.hot);
  j["hot_fraction"] = hot_pixels ? static_cast<double>(hot_pixels) / static_cast<double>(f.hot.total()) : 0.0;
  std::string s = j.dump();
  s.pop_back();  // the closing brace: sent_ms and behind are added per send
  s += ",\"features\":[";
  for (std::size_t i = 0; i < f.features.size(); ++i) {
    if (i) s += ',';
    append_number(s, f.features[i].x, 1);
    s += ',';
    append_number(s, f.features[i].y, 1);
  }
  s += "],\"jpeg\":\"";
  if (!f.img8.empty()) {
    frame_jpeg(f.img8, hot_pixels ? f.hot : cv::Mat(), options_.jpeg_quality, colour_, jpeg_);
    s += base64_encode(jpeg_.data(), jpeg_.size());
  }
  s += '"';
  return s;
}

void LiveBroadcast::apply_batch(const slam::LiveMapBatch& batch, std::vector<LogEntry>& out) {
  std::vector<std::pair<slam::Id, slam::LivePoint>> upsert;
  std::vector<slam::Id> remove;
  const bool new_map = batch.map_id != map_id_;
  if (new_map) {
    shown_.clear();
    keyframes_.clear();
    map_id_ = batch.map_id;
  }
  if (batch.full && !new_map) {
    std::unordered_set<slam::Id> present;
    present.reserve(batch.points.size());
    for (const slam::LivePoint& p : batch.points) present.insert(p.id);
    for (const auto& [id, shown] : shown_)
      if (!present.count(id)) remove.push_back(id);
    for (slam::Id id : remove) shown_.erase(id);
  }
  for (const slam::LivePoint& p : batch.points) {
    auto it = shown_.find(p.id);
    if (it != shown_.end() && !moved(p, it->second.x, it->second.y, it->second.z, it->second.intensity)) continue;
    shown_[p.id] = {p.x, p.y, p.z, p.intensity};
    upsert.emplace_back(p.id, p);
  }
  if (new_map || !upsert.empty() || !remove.empty())
    out.push_back({0, upsert.size(), points_event(new_map, map_id_, upsert, remove)});
  if (batch.full) {
    keyframes_ = batch.keyframes;
    out.push_back({0, keyframes_.size(), keyframes_event(true, map_id_, keyframes_)});
  } else if (!batch.keyframes.empty()) {
    keyframes_.insert(keyframes_.end(), batch.keyframes.begin(), batch.keyframes.end());
    out.push_back({0, batch.keyframes.size(), keyframes_event(false, map_id_, batch.keyframes)});
  }
}

std::vector<LiveBroadcast::LogEntry> LiveBroadcast::snapshot_entries() {
  std::vector<LogEntry> entries;
  std::vector<std::pair<slam::Id, slam::LivePoint>> chunk;
  bool first = true;
  auto flush = [&] {
    entries.push_back({0, chunk.size(), points_event(first, map_id_, chunk, {})});
    first = false;
    chunk.clear();
  };
  for (const auto& [id, p] : shown_) {
    chunk.emplace_back(id, slam::LivePoint{id, p.x, p.y, p.z, p.intensity});
    if (chunk.size() >= options_.snapshot_chunk_points) flush();
  }
  if (first || !chunk.empty()) flush();
  entries.push_back({0, keyframes_.size(), keyframes_event(true, map_id_, keyframes_)});
  return entries;
}

void LiveBroadcast::append(std::vector<LogEntry>&& entries) {
  // Called by the pump with the mutex held.
  for (LogEntry& e : entries) {
    e.seq = next_seq_++;
    log_seq_ = e.seq;
    log_points_ += e.points;
    log_.push_back(std::move(e));
  }
}

void LiveBroadcast::pump_once() {
  slam::LiveFeed::Taken taken = feed_.take();
  std::string body;
  const double fps = slam_fps(taken.frames_done);
  // Nobody watching: no JPEG to encode (the next frame comes within a tick).
  if (taken.frame && listeners_.load() == 0) taken.frame.reset();
  if (taken.frame) body = frame_body(*taken.frame, fps);
  std::vector<LogEntry> entries;
  for (const slam::LiveMapBatch& batch : taken.batches) apply_batch(batch, entries);
  std::size_t pending_points = 0;
  for (const LogEntry& e : entries) pending_points += e.points;
  const bool news = taken.frame || !entries.empty() || taken.finished != finished_seen_;
  finished_seen_ = taken.finished;
  bool compact = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    compact = log_points_ + pending_points > std::max(options_.max_log_points, 2 * shown_.size());
  }
  std::vector<LogEntry> snapshot;
  if (compact) snapshot = snapshot_entries();  // built outside the lock: clients keep reading the old log
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (compact) {
      log_.clear();
      log_points_ = 0;
      append(std::move(snapshot));
    } else {
      append(std::move(entries));
    }
    if (taken.frame) {
      frame_ = std::move(body);
      ++frame_seq_;
      frame_slam_seq_ = taken.frame->seq;
    }
    slam_frames_ = taken.frames_done;
    finished_ = taken.finished;
    completed_ = taken.completed;
    shown_count_ = shown_.size();
  }
  // Every stream's thread wakes on this: only when there is something to send.
  if (news) cv_.notify_all();
}

std::string LiveBroadcast::next_events(Cursor& cursor, std::chrono::milliseconds timeout) {
  std::unique_lock<std::mutex> lock(mutex_);
  cv_.wait_for(lock, timeout, [&] {
    return stopped_ || !cursor.started || log_seq_ > cursor.log_seq || frame_seq_ > cursor.frame_seq ||
           (finished_ && !cursor.end_sent);
  });
  std::string out;
  if (!cursor.started) {
    cursor.started = true;
    lock.unlock();
    out += sse_event("info", info().dump());
    lock.lock();
  }
  // The log's first entry is always a reset (the first map's first batch, or
  // a compacted snapshot), so replaying from it is right for a cursor that
  // is older than the log.
  for (const LogEntry& e : log_)
    if (e.seq > cursor.log_seq) out += e.text;
  cursor.log_seq = log_seq_;
  if (frame_seq_ > cursor.frame_seq && !frame_.empty()) {
    out += "event: frame\ndata: ";
    out += frame_;
    out += ",\"sent_ms\":";
    append_number(out, unix_ms_now(), 1);
    out += ",\"behind\":";
    append_integer(out, slam_frames_ >= frame_slam_seq_ ? slam_frames_ - frame_slam_seq_ : 0);
    out += "}\n\n";
    cursor.frame_seq = frame_seq_;
  }
  if (finished_ && !cursor.end_sent) {
    out += sse_event("end", std::string("{\"completed\":") + (completed_ ? "true" : "false") + "}");
    cursor.end_sent = true;
  }
  if (out.empty()) out = ": keep-alive\n\n";
  return out;
}

Json LiveBroadcast::info() const {
  const slam::LiveRunInfo run = feed_.info();
  std::lock_guard<std::mutex> lock(mutex_);
  return {{"dataset", run.dataset},
          {"pipeline", run.pipeline},
          {"config", run.config},
          {"completed", finished_ ? Json(completed_) : Json(nullptr)},
          {"width", run.width},
          {"height", run.height}};
}

std::size_t LiveBroadcast::map_points() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return shown_count_;
}

std::size_t LiveBroadcast::log_entries() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return log_.size();
}

}  // namespace firebot::view
