#include "datasets/import/ros2_bag.h"

#include <sqlite3.h>

#include <algorithm>
#include <fstream>
#include <map>
#include <memory>
#include <set>
#include <sstream>

#include "core/error.h"
#include "core/progress.h"
#include "datasets/import/cdr.h"
#include "datasets/import/ros_calibration.h"
#include "datasets/import/ros_images.h"

namespace firebot {
namespace fs = std::filesystem;

namespace {

// ---------------------------------------------------------------------------
// The storage: one or more .db3 files
// ---------------------------------------------------------------------------

struct SqliteCloser {
  void operator()(sqlite3* db) const { sqlite3_close(db); }
};
struct StatementCloser {
  void operator()(sqlite3_stmt* s) const { sqlite3_finalize(s); }
};
using Database = std::unique_ptr<sqlite3, SqliteCloser>;
using Statement = std::unique_ptr<sqlite3_stmt, StatementCloser>;

// The storage plugin named in metadata.yaml, "" without the file.
std::string storage_identifier(const fs::path& folder) {
  std::ifstream in(folder / "metadata.yaml");
  std::string line;
  while (std::getline(in, line)) {
    const std::size_t k = line.find("storage_identifier:");
    if (k == std::string::npos) continue;
    std::string value = line.substr(k + 19);
    value.erase(0, value.find_first_not_of(" \t\"'"));
    value.erase(value.find_last_not_of(" \t\r\"'") + 1);
    return value;
  }
  return {};
}

std::vector<fs::path> database_files(const fs::path& bag) {
  std::error_code ec;
  if (fs::is_regular_file(bag, ec)) return {bag};
  if (!fs::is_directory(bag, ec)) throw DataError(bag, "not found (expected a rosbag2 folder or a .db3 file)");
  const std::string storage = storage_identifier(bag);
  if (storage == "mcap")
    throw DataError(bag / "metadata.yaml",
                    "the bag uses MCAP storage, which is not read yet; convert it to sqlite3 with `ros2 bag convert` "
                    "(an output_options file with storage_id: sqlite3)");
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(bag))
    if (entry.path().extension() == ".db3") files.push_back(entry.path());
  std::sort(files.begin(), files.end());  // <name>_0.db3, <name>_1.db3, ... in recording order
  if (files.empty())
    throw DataError(bag, "holds no .db3 file" + (storage.empty() ? std::string() : " (storage '" + storage + "')"));
  return files;
}

Database open_database(const fs::path& file) {
  sqlite3* raw = nullptr;
  const int rc = sqlite3_open_v2(file.c_str(), &raw, SQLITE_OPEN_READONLY, nullptr);
  Database db(raw);
  if (rc != SQLITE_OK) throw DataError(file, std::string("cannot be opened as sqlite3: ") + sqlite3_errstr(rc));
  return db;
}

Statement prepare(sqlite3* db, const std::string& sql, const fs::path& file) {
  sqlite3_stmt* raw = nullptr;
  if (sqlite3_prepare_v2(db, sql.c_str(), -1, &raw, nullptr) != SQLITE_OK)
    throw DataError(file, std::string("is not a readable rosbag2 database (") + sqlite3_errmsg(db) +
                              "); a recording cut short may be repaired with `sqlite3 FILE .recover`");
  return Statement(raw);
}

struct Topic {
  std::string name, type;
};

std::map<std::int64_t, Topic> read_topics(sqlite3* db, const fs::path& file) {
  Statement s = prepare(db, "SELECT id, name, type FROM topics", file);
  std::map<std::int64_t, Topic> topics;
  int rc;
  while ((rc = sqlite3_step(s.get())) == SQLITE_ROW) {
    const auto* name = reinterpret_cast<const char*>(sqlite3_column_text(s.get(), 1));
    const auto* type = reinterpret_cast<const char*>(sqlite3_column_text(s.get(), 2));
    topics[sqlite3_column_int64(s.get(), 0)] = {name ? name : "", type ? type : ""};
  }
  if (rc != SQLITE_DONE) throw DataError(file, std::string("topics table unreadable: ") + sqlite3_errmsg(db));
  return topics;
}

std::string listing(const std::map<std::int64_t, Topic>& topics) {
  std::string text;
  for (const auto& [id, t] : topics) text += (text.empty() ? "" : ", ") + t.name + " (" + t.type + ")";
  return text.empty() ? "none" : text;
}

// ---------------------------------------------------------------------------
// CDR messages
// ---------------------------------------------------------------------------

struct Header {
  TimestampNs stamp = 0;
  std::string frame_id;
};

Header read_header(CdrReader& r) {
  Header h;
  const std::int32_t sec = r.i32();
  const std::uint32_t nanosec = r.u32();
  h.stamp = static_cast<TimestampNs>(sec) * 1'000'000'000LL + static_cast<TimestampNs>(nanosec);
  h.frame_id = r.string();
  return h;
}

void write_header(CdrWriter& w, const Ros2Stamp& stamp, const std::string& frame_id) {
  w.i32(stamp.sec);
  w.u32(stamp.nanosec);
  w.string(frame_id);
}

RosCameraInfo read_camera_info(CdrReader& r, std::string& frame_id) {
  RosCameraInfo info;
  frame_id = read_header(r).frame_id;
  info.frame_id = frame_id;
  info.height = static_cast<int>(r.u32());
  info.width = static_cast<int>(r.u32());
  info.distortion_model = r.string();
  info.D = r.f64_sequence();
  r.f64_array(info.K.val, 9);
  r.f64_array(info.R.val, 9);
  r.f64_array(info.P.val, 12);
  return info;  // binning and roi follow; not needed
}

// sensor_msgs/msg/Image or CompressedImage (by `type`) into pixels.
cv::Mat read_image(const std::string& type, CdrReader& r, const std::string& where, Header& h) {
  h = read_header(r);
  if (type == "sensor_msgs/msg/CompressedImage") {
    const std::string format = r.string();
    const auto [data, size] = r.bytes();
    return decode_ros_compressed(format, data, size, where);
  }
  RosImageView view;
  view.height = r.u32();
  view.width = r.u32();
  view.encoding = r.string();
  view.big_endian = r.u8() != 0;
  view.step = r.u32();
  std::tie(view.data, view.size) = r.bytes();
  return decode_ros_image(view, where);
}

// sensor_msgs/msg/Imu; the sample's time is the header stamp.
ImuSample read_imu(CdrReader& r, Header& h) {
  h = read_header(r);
  double orientation[4], covariance[9];
  r.f64_array(orientation, 4);
  r.f64_array(covariance, 9);
  ImuSample s;
  s.t_ns = h.stamp;
  r.f64_array(s.gyro.val, 3);
  r.f64_array(covariance, 9);
  r.f64_array(s.accel.val, 3);
  return s;
}

// tf2_msgs/msg/TFMessage (/tf_static).
std::vector<RosTransform> read_tf_message(CdrReader& r) {
  std::vector<RosTransform> transforms;
  const std::uint32_t n = r.sequence_length(8);
  for (std::uint32_t i = 0; i < n; ++i) {
    RosTransform t;
    t.parent = read_header(r).frame_id;
    t.child = r.string();
    r.f64_array(t.t.val, 3);
    double q[4];  // x y z w
    r.f64_array(q, 4);
    t.R = rotation_from_quaternion(q[3], q[0], q[1], q[2]);
    transforms.push_back(t);
  }
  return transforms;
}

class Ros2Importer {
 public:
  Ros2Importer(const BagTopics& topics, ImportSink& sink, std::string source)
      : topics_(topics), sink_(sink), source_(std::move(source)) {}

  void handle(const Topic& topic, TimestampNs receive_ns, const std::uint8_t* data, std::size_t size,
              std::size_t index) {
    const std::string where = source_ + " " + topic.name + " #" + std::to_string(index);
    CdrReader r(data, size, where);
    for (int cam = 0; cam < 2; ++cam) {
      if (topic.name == (cam == 0 ? topics_.left : topics_.right)) {
        image(cam, topic.type, r, receive_ns, where);
        return;
      }
      if (topic.name == (cam == 0 ? topics_.left_info : topics_.right_info)) {
        std::string frame;
        if (!stream_.calibration.info[cam]) stream_.calibration.info[cam] = read_camera_info(r, frame);
        return;
      }
    }
    if (topic.name == topics_.imu) {
      Header h;
      ImuSample s = read_imu(r, h);
      if (topics_.receive_time) s.t_ns = receive_ns;
      if (stream_.calibration.imu_frame.empty()) stream_.calibration.imu_frame = h.frame_id;
      sink_.add_imu(s, where);
      return;
    }
    if (topic.name == "/tf_static") {
      for (RosTransform& t : read_tf_message(r)) stream_.calibration.tf_static.push_back(std::move(t));
    }
  }

  const RosCalibration& calibration() const { return stream_.calibration; }
  TimestampNs last_stamp() const { return stream_.last_stamp; }

 private:
  void image(int cam, const std::string& type, CdrReader& r, TimestampNs receive_ns, const std::string& where) {
    Header h;
    cv::Mat pixels = read_image(type, r, where, h);
    const TimestampNs stamp = topics_.receive_time ? receive_ns : h.stamp;
    stream_.add_image(sink_, cam, stamp, h.frame_id, std::move(pixels), where);
  }

  const BagTopics& topics_;
  ImportSink& sink_;
  std::string source_;
  RosStream stream_;
};

void require_topic(const std::map<std::int64_t, Topic>& topics, const std::string& name,
                   const std::set<std::string>& allowed, const fs::path& bag, const std::string& role) {
  for (const auto& [id, t] : topics) {
    if (t.name != name) continue;
    if (allowed.count(t.type)) return;
    std::string names;
    for (const std::string& a : allowed) names += (names.empty() ? "" : " or ") + a;
    throw DataError(bag, "topic '" + name + "' (" + role + ") is " + t.type + ", expected " + names);
  }
  throw DataError(bag, "has no topic '" + name + "' (" + role + "); topics there: " + listing(topics));
}

std::size_t message_count(sqlite3* db, const fs::path& file) {
  Statement s = prepare(db, "SELECT COUNT(*) FROM messages", file);
  return sqlite3_step(s.get()) == SQLITE_ROW ? static_cast<std::size_t>(sqlite3_column_int64(s.get(), 0)) : 0;
}

}  // namespace

void decode_ros2_message_for_fuzzing(const std::string& type, const std::uint8_t* data, std::size_t size) {
  const std::string where = "fuzz " + type;
  CdrReader r(data, size, where);
  Header h;
  if (type == "sensor_msgs/msg/Image" || type == "sensor_msgs/msg/CompressedImage") {
    read_image(type, r, where, h);
  } else if (type == "sensor_msgs/msg/Imu") {
    read_imu(r, h);
  } else if (type == "sensor_msgs/msg/CameraInfo") {
    std::string frame;
    read_camera_info(r, frame);
  } else if (type == "tf2_msgs/msg/TFMessage") {
    read_tf_message(r);
  } else {
    throw ConfigError("decode_ros2_message_for_fuzzing: unknown type " + type);
  }
}

std::vector<BagTopicStats> list_ros2_bag(const fs::path& bag) {
  std::map<std::string, BagTopicStats> stats;
  std::map<std::string, std::pair<std::int64_t, std::int64_t>> span;
  for (const fs::path& file : database_files(bag)) {
    Database db = open_database(file);
    const auto topics = read_topics(db.get(), file);
    Statement s = prepare(db.get(), "SELECT topic_id, COUNT(*), MIN(timestamp), MAX(timestamp) FROM messages GROUP BY topic_id", file);
    while (sqlite3_step(s.get()) == SQLITE_ROW) {
      const auto it = topics.find(sqlite3_column_int64(s.get(), 0));
      if (it == topics.end()) continue;
      BagTopicStats& st = stats[it->second.name];
      st.topic = it->second.name;
      st.type = it->second.type;
      st.count += static_cast<std::size_t>(sqlite3_column_int64(s.get(), 1));
      const std::int64_t b = sqlite3_column_int64(s.get(), 2), e = sqlite3_column_int64(s.get(), 3);
      auto sp = span.find(st.topic);
      if (sp == span.end())
        span[st.topic] = {b, e};
      else
        sp->second = {std::min(sp->second.first, b), std::max(sp->second.second, e)};
    }
    for (const auto& [id, t] : topics)
      if (!stats.count(t.name)) stats[t.name] = {t.name, t.type, 0, 0.0};
  }
  std::vector<BagTopicStats> result;
  for (auto& [name, st] : stats) {
    const auto sp = span.find(name);
    if (sp != span.end() && st.count > 1 && sp->second.second > sp->second.first)
      st.rate_hz = static_cast<double>(st.count - 1) / ns_to_seconds(sp->second.second - sp->second.first);
    result.push_back(st);
  }
  return result;
}

void import_ros2_bag(const fs::path& bag, const BagTopics& topics, ImportSink& sink, int progress) {
  const std::vector<fs::path> files = database_files(bag);
  const std::string image_msg = "sensor_msgs/msg/Image", compressed_msg = "sensor_msgs/msg/CompressedImage";
  std::vector<Database> databases;
  std::size_t total = 0;
  std::map<std::int64_t, Topic> first_topics;
  for (const fs::path& file : files) {
    databases.push_back(open_database(file));
    if (first_topics.empty()) first_topics = read_topics(databases.back().get(), file);
    total += message_count(databases.back().get(), file);
  }
  if (topics.left.empty() || topics.right.empty())
    throw ConfigError("import ros2bag: --left and --right topics are required; topics there: " + listing(first_topics));
  require_topic(first_topics, topics.left, {image_msg, compressed_msg}, bag, "--left");
  require_topic(first_topics, topics.right, {image_msg, compressed_msg}, bag, "--right");
  if (!topics.imu.empty()) require_topic(first_topics, topics.imu, {"sensor_msgs/msg/Imu"}, bag, "--imu");
  if (!topics.left_info.empty())
    require_topic(first_topics, topics.left_info, {"sensor_msgs/msg/CameraInfo"}, bag, "--left-info");
  if (!topics.right_info.empty())
    require_topic(first_topics, topics.right_info, {"sensor_msgs/msg/CameraInfo"}, bag, "--right-info");

  const std::string source = bag.filename().string();
  sink.source_info()["format"] = "ROS 2 bag (sqlite3)";
  nlohmann::json listed = nlohmann::json::object();
  for (const auto& [id, t] : first_topics) listed[t.name] = t.type;
  sink.source_info()["topics"] = listed;
  Ros2Importer importer(topics, sink, source);
  Progress bar("import", total, progress);
  std::size_t index = 0;
  for (std::size_t f = 0; f < files.size(); ++f) {
    sqlite3* db = databases[f].get();
    const auto file_topics = read_topics(db, files[f]);
    Statement s = prepare(db, "SELECT topic_id, timestamp, data FROM messages ORDER BY id", files[f]);
    int rc;
    bool past_window = false;
    while ((rc = sqlite3_step(s.get())) == SQLITE_ROW) {
      bar.advance();
      const auto it = file_topics.find(sqlite3_column_int64(s.get(), 0));
      ++index;
      if (it == file_topics.end()) continue;
      const auto* data = static_cast<const std::uint8_t*>(sqlite3_column_blob(s.get(), 2));
      const std::size_t size = static_cast<std::size_t>(sqlite3_column_bytes(s.get(), 2));
      importer.handle(it->second, sqlite3_column_int64(s.get(), 1), data, size, index - 1);
      if (index % 64 == 0 && importer.last_stamp() != 0 && !sink.before_window_end(importer.last_stamp())) {
        past_window = true;
        break;
      }
    }
    if (past_window) break;
    if (rc != SQLITE_DONE)
      sink.problem("bag damaged", files[f].string() + ": reading stopped at message " + std::to_string(index) + ": " +
                                      sqlite3_errmsg(db) + "; the messages before it were imported");
  }
  bar.finish();
  importer.calibration().apply_to(sink, source);
}

// ---------------------------------------------------------------------------
// Encoders and writer (tests)
// ---------------------------------------------------------------------------

std::vector<std::uint8_t> encode_ros2_image(const Ros2Stamp& stamp, const std::string& frame_id,
                                            const std::string& encoding, std::uint32_t width, std::uint32_t height,
                                            std::uint32_t step, const std::vector<std::uint8_t>& data,
                                            bool big_endian_pixels, bool little_endian_cdr) {
  CdrWriter w(little_endian_cdr);
  write_header(w, stamp, frame_id);
  w.u32(height);
  w.u32(width);
  w.string(encoding);
  w.u8(big_endian_pixels ? 1 : 0);
  w.u32(step);
  w.bytes(data.data(), data.size());
  return w.buffer();
}

std::vector<std::uint8_t> encode_ros2_compressed_image(const Ros2Stamp& stamp, const std::string& frame_id,
                                                       const std::string& format, const std::vector<std::uint8_t>& data) {
  CdrWriter w(true);
  write_header(w, stamp, frame_id);
  w.string(format);
  w.bytes(data.data(), data.size());
  return w.buffer();
}

std::vector<std::uint8_t> encode_ros2_imu(const Ros2Stamp& stamp, const double gyro[3], const double accel[3],
                                          bool little_endian_cdr) {
  CdrWriter w(little_endian_cdr);
  write_header(w, stamp, "imu");
  const double orientation[4] = {0, 0, 0, 1}, covariance[9] = {};
  w.f64_array(orientation, 4);
  w.f64_array(covariance, 9);
  w.f64_array(gyro, 3);
  w.f64_array(covariance, 9);
  w.f64_array(accel, 3);
  w.f64_array(covariance, 9);
  return w.buffer();
}

std::vector<std::uint8_t> encode_ros2_camera_info(const Ros2Stamp& stamp, const RosCameraInfo& info,
                                                  bool little_endian_cdr) {
  CdrWriter w(little_endian_cdr);
  write_header(w, stamp, info.frame_id);
  w.u32(static_cast<std::uint32_t>(info.height));
  w.u32(static_cast<std::uint32_t>(info.width));
  w.string(info.distortion_model);
  w.f64_sequence(info.D);
  w.f64_array(info.K.val, 9);
  w.f64_array(info.R.val, 9);
  w.f64_array(info.P.val, 12);
  for (int i = 0; i < 6; ++i) w.u32(0);  // binning x, y; roi x, y, height, width
  w.u8(0);                                // roi do_rectify
  return w.buffer();
}

struct Ros2BagWriter::Impl {
  fs::path folder, file;
  Database db;
  std::vector<std::pair<std::string, std::string>> topics;
  std::map<int, std::size_t> counts;
  std::int64_t first = 0, last = 0;
  bool open = true;
};

Ros2BagWriter::Ros2BagWriter(const fs::path& folder) : impl_(new Impl) {
  impl_->folder = folder;
  fs::create_directories(folder);
  impl_->file = folder / (folder.filename().string() + "_0.db3");
  sqlite3* raw = nullptr;
  if (sqlite3_open(impl_->file.c_str(), &raw) != SQLITE_OK) {
    sqlite3_close(raw);
    delete impl_;
    throw DataError(folder, "cannot create the bag database");
  }
  impl_->db.reset(raw);
  const char* schema =
      "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL, "
      "serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL);"
      "CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, timestamp INTEGER NOT NULL, "
      "data BLOB NOT NULL);"
      "CREATE INDEX timestamp_idx ON messages (timestamp ASC);"
      "BEGIN;";  // one transaction: a commit per message would take a disk sync each
  sqlite3_exec(impl_->db.get(), schema, nullptr, nullptr, nullptr);
}

Ros2BagWriter::~Ros2BagWriter() {
  try {
    close();
  } catch (const Error&) {
    // A destructor must not throw; close() reports errors when called.
  }
  delete impl_;
}

int Ros2BagWriter::add_topic(const std::string& name, const std::string& type) {
  impl_->topics.push_back({name, type});
  const int id = static_cast<int>(impl_->topics.size());
  Statement s = prepare(impl_->db.get(), "INSERT INTO topics VALUES (?, ?, ?, 'cdr', '')", impl_->file);
  sqlite3_bind_int(s.get(), 1, id);
  sqlite3_bind_text(s.get(), 2, name.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(s.get(), 3, type.c_str(), -1, SQLITE_TRANSIENT);
  if (sqlite3_step(s.get()) != SQLITE_DONE) throw DataError(impl_->file, "cannot add topic " + name);
  return id;
}

void Ros2BagWriter::write(int topic_id, std::int64_t receive_time_ns, const std::vector<std::uint8_t>& cdr) {
  Statement s = prepare(impl_->db.get(), "INSERT INTO messages (topic_id, timestamp, data) VALUES (?, ?, ?)", impl_->file);
  sqlite3_bind_int(s.get(), 1, topic_id);
  sqlite3_bind_int64(s.get(), 2, receive_time_ns);
  sqlite3_bind_blob(s.get(), 3, cdr.data(), static_cast<int>(cdr.size()), SQLITE_TRANSIENT);
  if (sqlite3_step(s.get()) != SQLITE_DONE) throw DataError(impl_->file, "cannot write a message");
  if (impl_->counts.empty() || receive_time_ns < impl_->first) impl_->first = receive_time_ns;
  impl_->last = std::max(impl_->last, receive_time_ns);
  ++impl_->counts[topic_id];
}

void Ros2BagWriter::close() {
  if (!impl_->open) return;
  impl_->open = false;
  sqlite3_exec(impl_->db.get(), "COMMIT;", nullptr, nullptr, nullptr);
  impl_->db.reset();
  std::ofstream out(impl_->folder / "metadata.yaml");
  out << "rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: sqlite3\n"
      << "  relative_file_paths:\n    - " << impl_->file.filename().string() << "\n  duration:\n    nanoseconds: "
      << (impl_->last - impl_->first) << "\n  starting_time:\n    nanoseconds_since_epoch: " << impl_->first
      << "\n  topics_with_message_count:\n";
  for (std::size_t i = 0; i < impl_->topics.size(); ++i)
    out << "    - topic_metadata:\n        name: " << impl_->topics[i].first
        << "\n        type: " << impl_->topics[i].second << "\n        serialization_format: cdr\n"
        << "      message_count: " << impl_->counts[static_cast<int>(i + 1)] << '\n';
  if (!out) throw DataError(impl_->folder / "metadata.yaml", "cannot write");
}

}  // namespace firebot
