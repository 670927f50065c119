// The operator view's server side: the live feed's mailbox rules, the
// broadcast's incremental events and log compaction, the run folder's
// allow-list and ground-truth alignment, and the HTTP server's safety (path
// traversal, tokens, a client that stops reading, many connections).

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <opencv2/imgcodecs.hpp>
#include <chrono>
#include <map>
#include <set>
#include <sstream>
#include <thread>

#include "core/error.h"
#include "slam/live_feed.h"
#include "slam/point_cloud.h"
#include "slam/trajectory.h"
#include "tests/tests_support.h"
#include "view/live_broadcast.h"
#include "view/run_folder.h"
#include "view/view_server.h"
#include "view/web_assets.h"

using namespace firebot;
using firebot::testing::TempDir;
using firebot::testing::write_text;

namespace {

// ---- SSE parsing (what the page does) --------------------------------------------

struct Event {
  std::string name;
  Json data;
};

std::vector<Event> parse_events(const std::string& text) {
  std::vector<Event> events;
  std::istringstream in(text);
  std::string line, name, data;
  while (std::getline(in, line)) {
    if (line.rfind("event: ", 0) == 0) name = line.substr(7);
    else if (line.rfind("data: ", 0) == 0) data = line.substr(6);
    else if (line.empty() && !name.empty()) {
      events.push_back({name, Json::parse(data)});
      name.clear();
      data.clear();
    }
  }
  return events;
}

// The page's map: id -> (x, y, z, intensity), from points events.
void apply_points(std::map<std::uint64_t, std::vector<double>>& map, const Json& d) {
  if (d["reset"].get<bool>()) map.clear();
  const Json& u = d["upsert"];
  for (std::size_t i = 0; i + 4 < u.size(); i += 5)
    map[u[i].get<std::uint64_t>()] = {u[i + 1].get<double>(), u[i + 2].get<double>(), u[i + 3].get<double>(),
                                      u[i + 4].get<double>()};
  for (const Json& id : d["remove"]) map.erase(id.get<std::uint64_t>());
}

slam::LiveMapBatch batch(bool full, int map_id, std::vector<slam::LivePoint> points,
                         std::vector<slam::LiveKeyframe> keyframes = {}) {
  slam::LiveMapBatch b;
  b.full = full;
  b.map_id = map_id;
  b.points = std::move(points);
  b.keyframes = std::move(keyframes);
  return b;
}

slam::LiveFrame small_frame(std::uint64_t seq) {
  slam::LiveFrame f;
  f.seq = seq;
  f.index = seq - 1;
  f.state = slam::FrameState::Tracking;
  f.has_pose = true;
  f.position = {1, 2, 3};
  f.img8 = cv::Mat(32, 40, CV_8UC1, cv::Scalar(100));
  f.hot = cv::Mat::zeros(32, 40, CV_8UC1);
  f.hot(cv::Rect(0, 0, 10, 8)).setTo(255);  // 80 of 1280 pixels
  f.features = {{5.5f, 6.3f}, {10, 20}};
  f.tracked_unix_ms = 1.0e12;
  return f;
}

// ---- raw HTTP over a socket (so no client library rewrites the path) -------------

int connect_local(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  REQUIRE(fd >= 0);
  timeval tv{5, 0};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<std::uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  REQUIRE(::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0);
  return fd;
}

void send_all(int fd, const std::string& text) {
  std::size_t sent = 0;
  while (sent < text.size()) {
    const ssize_t n = ::send(fd, text.data() + sent, text.size() - sent, MSG_NOSIGNAL);
    REQUIRE(n > 0);
    sent += static_cast<std::size_t>(n);
  }
}

struct Reply {
  int status = 0;
  std::string headers, body;
};

// One request with "Connection: close"; reads to the end.
Reply http_get(int port, const std::string& target, const std::string& extra_headers = "") {
  const int fd = connect_local(port);
  send_all(fd, "GET " + target + " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n" + extra_headers + "\r\n");
  std::string all;
  char buf[65536];
  while (true) {
    const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
    if (n <= 0) break;
    all.append(buf, static_cast<std::size_t>(n));
  }
  ::close(fd);
  Reply r;
  const std::size_t end = all.find("\r\n\r\n");
  if (all.rfind("HTTP/1.1 ", 0) == 0) r.status = std::stoi(all.substr(9, 3));
  r.headers = all.substr(0, end);
  r.body = end == std::string::npos ? "" : all.substr(end + 4);
  return r;
}

// A run folder as `firebot slam` leaves it (what the offline view needs).
void write_run_folder(const std::filesystem::path& dir) {
  std::vector<slam::CloudPoint> cloud(3);
  for (int i = 0; i < 3; ++i) cloud[static_cast<std::size_t>(i)].position = Eigen::Vector3f(float(i), 0.f, 1.f);
  slam::write_ply(dir / "map.ply", cloud);
  write_text(dir / "trajectory.tum", "1.0 0 0 0 0 0 0 1\n2.0 1 0 0 0 0 0 1\n");
  write_text(dir / "slam.json", R"({"completed": true, "dataset": {"path": "/nowhere"},
    "config": {"pipeline": {"name": "SURF-BRIEF"}}, "camera": {"width": 640, "height": 512}, "frames": []})");
  write_text(dir / "notes.txt", "a file that is not an output\n");
}

// The served ground truth, read back: it must lie on write_run_folder's
// estimate, (0,0,0) then (1,0,0) with identity rotations.
void check_truth_equals_estimate(const view::RunFolder& folder, const std::filesystem::path& dir) {
  write_text(dir / "out.tum", *folder.read("groundtruth.tum"));
  const auto poses = slam::read_trajectory(dir / "out.tum");
  REQUIRE(poses.size() == 2);
  CHECK(poses[0].position.norm() == Approx(0).margin(1e-6));
  CHECK((poses[1].position - Eigen::Vector3d(1, 0, 0)).norm() == Approx(0).margin(1e-6));
  CHECK(poses[1].orientation.angularDistance(Eigen::Quaterniond::Identity()) == Approx(0).margin(1e-6));
}

// A server on loopback, any free port.
view::ViewServerOptions loopback_any_port(const std::string& token = "") {
  view::ViewServerOptions options;
  options.port = 0;
  options.token = token;
  return options;
}

template <typename Predicate>
bool eventually(Predicate done, double seconds) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < end) {
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return done();
}

}  // namespace

TEST_CASE("base64 of the RFC 4648 test vectors", "[view]") {
  auto b64 = [](const std::string& s) {
    return view::base64_encode(reinterpret_cast<const unsigned char*>(s.data()), s.size());
  };
  CHECK(b64("") == "");
  CHECK(b64("f") == "Zg==");
  CHECK(b64("fo") == "Zm8=");
  CHECK(b64("foo") == "Zm9v");
  CHECK(b64("foob") == "Zm9vYg==");
  CHECK(b64("fooba") == "Zm9vYmE=");
  CHECK(b64("foobar") == "Zm9vYmFy");
}

TEST_CASE("live feed: frames overwrite, batches queue to a bound, then a full map is asked for", "[view]") {
  slam::LiveFeed feed(3);
  feed.publish_frame(small_frame(1));
  feed.publish_frame(small_frame(2));
  for (int i = 0; i < 3; ++i) feed.publish_map(batch(false, 0, {{static_cast<slam::Id>(i + 1), 0, 0, 0, 0}}));
  CHECK_FALSE(feed.take_full_map_request());
  slam::LiveFeed::Taken t = feed.take();
  REQUIRE(t.frame);
  CHECK(t.frame->seq == 2);  // only the latest frame
  CHECK(t.batches.size() == 3);
  for (int i = 0; i < 4; ++i) feed.publish_map(batch(false, 0, {{static_cast<slam::Id>(i + 10), 0, 0, 0, 0}}));
  CHECK(feed.take_full_map_request());  // the 4th found the queue full
  CHECK_FALSE(feed.take_full_map_request());
  CHECK(feed.take().batches.empty());  // the queued ones were dropped
  feed.publish_map(batch(false, 0, {{1, 0, 0, 0, 0}}));
  feed.publish_map(batch(true, 0, {{1, 0, 0, 0, 0}, {2, 0, 0, 0, 0}}));
  t = feed.take();
  REQUIRE(t.batches.size() == 1);  // a full map supersedes what came before
  CHECK(t.batches[0].full);
  feed.frame_done();
  feed.finish(true);
  t = feed.take();
  CHECK(t.finished);
  CHECK(t.completed);
  CHECK(t.frames_done == 1);
}

TEST_CASE("broadcast: info, reset, incremental upserts, moves and removals, new map", "[view]") {
  slam::LiveFeed feed;
  feed.set_info({"/data/garage", "SURF-BRIEF", "default.json", 40, 32});
  view::LiveBroadcast broadcast(feed);
  view::LiveBroadcast::Cursor client;

  feed.publish_map(batch(true, 0, {{1, 0, 0, 1, 10}, {2, 1, 0, 1, 20}, {3, 2, 0, 1, 30}}, {{7, 0, 0, 0}}));
  broadcast.pump_once();
  std::vector<Event> ev = parse_events(broadcast.next_events(client, std::chrono::milliseconds(0)));
  REQUIRE(ev.size() == 3);
  CHECK(ev[0].name == "info");
  CHECK(ev[0].data["pipeline"] == "SURF-BRIEF");
  CHECK(ev[0].data["width"] == 40);
  CHECK(ev[1].name == "points");
  CHECK(ev[1].data["reset"] == true);
  CHECK(ev[1].data["upsert"].size() == 15);
  CHECK(ev[2].name == "keyframes");
  CHECK(ev[2].data["list"] == Json({7, 0.0, 0.0, 0.0}));
  std::map<std::uint64_t, std::vector<double>> page;
  apply_points(page, ev[1].data);

  // New points only.
  feed.publish_map(batch(false, 0, {{4, 3, 0, 1, 40}}, {{8, 1, 0, 0}}));
  broadcast.pump_once();
  ev = parse_events(broadcast.next_events(client, std::chrono::milliseconds(0)));
  REQUIRE(ev.size() == 2);
  CHECK(ev[0].data["reset"] == false);
  CHECK(ev[0].data["upsert"] == Json({4, 3.0, 0.0, 1.0, 40}));
  CHECK(ev[1].data["reset"] == false);
  apply_points(page, ev[0].data);

  // The whole map again: point 2 moved 5 cm, point 3 gone, 1 and 4 unchanged.
  feed.publish_map(batch(true, 0, {{1, 0, 0, 1, 10}, {2, 1.05f, 0, 1, 20}, {4, 3, 0, 1, 40}}, {{7, 0, 0, 0}, {8, 1, 0, 0}}));
  broadcast.pump_once();
  ev = parse_events(broadcast.next_events(client, std::chrono::milliseconds(0)));
  REQUIRE(ev.size() == 2);
  CHECK(ev[0].data["upsert"] == Json({2, 1.05, 0.0, 1.0, 20}));
  CHECK(ev[0].data["remove"] == Json({3}));
  CHECK(ev[1].data["reset"] == true);
  CHECK(ev[1].data["list"].size() == 8);
  apply_points(page, ev[0].data);
  CHECK(page.size() == 3);
  CHECK(page.at(2)[0] == Approx(1.05));

  // A new map: a reset.
  feed.publish_map(batch(true, 1, {{20, 5, 5, 5, 99}}));
  broadcast.pump_once();
  ev = parse_events(broadcast.next_events(client, std::chrono::milliseconds(0)));
  REQUIRE_FALSE(ev.empty());
  CHECK(ev[0].data["reset"] == true);
  CHECK(ev[0].data["map_id"] == 1);
  apply_points(page, ev[0].data);
  CHECK(page.size() == 1);
  CHECK(broadcast.map_points() == 1);

  // A client that connects now replays the log from its first entry and
  // ends with the same map.
  view::LiveBroadcast::Cursor late;
  std::map<std::uint64_t, std::vector<double>> late_page;
  for (const Event& e : parse_events(broadcast.next_events(late, std::chrono::milliseconds(0))))
    if (e.name == "points") apply_points(late_page, e.data);
  CHECK(late_page == page);

  // Nothing new: a keep-alive comment, no event.
  CHECK(broadcast.next_events(client, std::chrono::milliseconds(0)) == ": keep-alive\n\n");
}

TEST_CASE("broadcast: the frame event (JPEG, features, hot share, frames behind) and the end", "[view]") {
  slam::LiveFeed feed;
  view::LiveBroadcast broadcast(feed);
  feed.publish_frame(small_frame(1));
  broadcast.pump_once();
  view::LiveBroadcast::Cursor early;
  for (const Event& e : parse_events(broadcast.next_events(early, std::chrono::milliseconds(0))))
    CHECK(e.name != "frame");  // nobody attached: the frame was not even encoded
  broadcast.attach();  // the server does this for each open stream
  for (int i = 0; i < 5; ++i) feed.frame_done();
  feed.publish_frame(small_frame(3));  // the SLAM has finished 5 frames, this is the 3rd
  broadcast.pump_once();
  view::LiveBroadcast::Cursor client;
  std::vector<Event> ev = parse_events(broadcast.next_events(client, std::chrono::milliseconds(0)));
  REQUIRE(ev.size() == 2);
  const Json& f = ev[1].data;
  CHECK(ev[1].name == "frame");
  CHECK(f["seq"] == 3);
  CHECK(f["behind"] == 2);
  CHECK(f["state"] == "tracking");
  CHECK(f["p"] == Json({1.0, 2.0, 3.0}));
  CHECK(f["features"] == Json({5.5, 6.3, 10.0, 20.0}));  // one decimal
  CHECK(f["hot_fraction"].get<double>() == Approx(80.0 / 1280.0));
  CHECK(f["width"] == 40);
  CHECK(f["sent_ms"].get<double>() >= f["tracked_ms"].get<double>());
  const std::string jpeg = f["jpeg"].get<std::string>();
  CHECK(jpeg.rfind("/9j/", 0) == 0);  // base64 of the JPEG start-of-image marker FF D8 FF
  feed.finish(false);
  broadcast.pump_once();
  ev = parse_events(broadcast.next_events(client, std::chrono::milliseconds(0)));
  REQUIRE(ev.size() == 1);
  CHECK(ev[0].name == "end");
  CHECK(ev[0].data["completed"] == false);
}

TEST_CASE("broadcast: the log is compacted into a snapshot, memory stays bounded, late clients agree", "[view]") {
  slam::LiveFeed feed;
  view::BroadcastOptions options;
  options.max_log_points = 50;
  options.snapshot_chunk_points = 16;
  view::LiveBroadcast broadcast(feed, options);
  view::LiveBroadcast::Cursor early;
  std::map<std::uint64_t, std::vector<double>> early_page;
  feed.publish_map(batch(true, 0, {{1, 0, 0, 0, 1}}));
  broadcast.pump_once();
  for (const Event& e : parse_events(broadcast.next_events(early, std::chrono::milliseconds(0))))
    if (e.name == "points") apply_points(early_page, e.data);
  // A map that grows and a map whose points keep moving (bundle adjustment):
  // without compaction the log would keep every batch.
  std::size_t most_entries = 0;
  slam::Id next = 2;
  for (int round = 0; round < 20; ++round) {
    std::vector<slam::LivePoint> fresh;
    for (int k = 0; k < 5; ++k, ++next) fresh.push_back({next, float(next), 0, 0, 1});
    feed.publish_map(batch(false, 0, fresh));
    broadcast.pump_once();
    most_entries = std::max(most_entries, broadcast.log_entries());
  }
  for (int round = 0; round < 40; ++round) {
    std::vector<slam::LivePoint> all;
    for (slam::Id id = 1; id < next; ++id) all.push_back({id, float(id), 0.01f * float(round + 1), 0, 1});
    feed.publish_map(batch(true, 0, all));
    broadcast.pump_once();
    most_entries = std::max(most_entries, broadcast.log_entries());
  }
  CHECK(broadcast.map_points() == 101);
  CHECK(most_entries <= 24);  // 100 batches (140 entries) came; the log never held more than a few
  // The early client, behind the compaction, replays from the snapshot's reset.
  for (const Event& e : parse_events(broadcast.next_events(early, std::chrono::milliseconds(0))))
    if (e.name == "points") apply_points(early_page, e.data);
  CHECK(early_page.size() == 101);
  CHECK(early_page.at(50)[1] == Approx(0.40));
  view::LiveBroadcast::Cursor late;
  std::map<std::uint64_t, std::vector<double>> late_page;
  for (const Event& e : parse_events(broadcast.next_events(late, std::chrono::milliseconds(0))))
    if (e.name == "points") apply_points(late_page, e.data);
  CHECK(late_page == early_page);
}

TEST_CASE("run folder: allow-list, plain files only, run info", "[view]") {
  TempDir dir;
  write_run_folder(dir.path());
  std::filesystem::create_symlink("/etc/hostname", dir.path() / "eval.json");  // a link is not served
  view::RunFolder folder(dir.path(), "", true);
  const std::vector<std::string> files = folder.files();
  CHECK(files == std::vector<std::string>{"map.ply", "trajectory.tum", "slam.json"});
  CHECK(folder.read("map.ply")->size() == slam::ply_header(3).size() + 3 * 24);
  CHECK_FALSE(folder.read("notes.txt"));
  CHECK_FALSE(folder.read("eval.json"));
  CHECK_FALSE(folder.read("../map.ply"));
  const Json info = folder.run_info();
  CHECK(info["pipeline"] == "SURF-BRIEF");
  CHECK(info["completed"] == true);
  CHECK(info["width"] == 640);

  TempDir empty;
  CHECK_THROWS_WITH(view::RunFolder(empty.path(), "", true), Catch::Contains("neither map.ply nor trajectory.tum"));
  CHECK_THROWS_WITH(view::RunFolder(empty.path() / "missing", "", true), Catch::Contains("not a folder"));
  CHECK_NOTHROW(view::RunFolder(empty.path(), "", false));  // live: the outputs come at the end
  write_text(empty.path() / "gt.tum", "1.0 0 0 0 0 0 0\n");  // 7 columns
  CHECK_THROWS_AS(view::RunFolder(dir.path(), empty.path() / "gt.tum", true), DataError);
}

TEST_CASE("run folder: ground truth in the estimate's frame, by the first pose and by eval.json", "[view]") {
  TempDir dir;
  write_run_folder(dir.path());  // estimate: (0,0,0) at 1 s, (1,0,0) at 2 s, identity rotations
  // Truth = estimate moved by T: yaw 90 deg about z and +(10, 20, 0):
  // (0,0,0) -> (10,20,0), (1,0,0) -> (10,21,0); q of yaw 90 deg: (0, 0, 0.7071, 0.7071).
  write_text(dir.path() / "gt.tum",
             "1.0 10 20 0 0 0 0.70710678 0.70710678\n2.0 10 21 0 0 0 0.70710678 0.70710678\n");
  {
    view::RunFolder folder(dir.path(), dir.path() / "gt.tum", true);
    CHECK(folder.groundtruth_alignment() == "first pose");
    check_truth_equals_estimate(folder, dir.path());
  }
  // eval.json's similarity maps the estimate onto the truth: p_gt = s R p + t,
  // here s = 2, R = yaw 90 deg, t = (10, 20, 0): (1,0,0) -> 2 (0,1,0) + t = (10, 22, 0).
  write_text(dir.path() / "gt2.tum",
             "1.0 10 20 0 0 0 0.70710678 0.70710678\n2.0 10 22 0 0 0 0.70710678 0.70710678\n");
  write_text(dir.path() / "eval.json", R"({"groundtruth_file": ")" + (dir.path() / "gt2.tum").string() +
                                           R"(", "alignment": {"type": "sim3", "rotation": [[0,-1,0],[1,0,0],[0,0,1]],
                                           "translation": [10, 20, 0], "scale": 2}})");
  view::RunFolder folder(dir.path(), "", true);
  CHECK(folder.groundtruth_alignment() == "eval.json");
  CHECK(folder.groundtruth_source() == dir.path() / "gt2.tum");
  check_truth_equals_estimate(folder, dir.path());
}

TEST_CASE("server: page, info, files, and no path leaves the allow-list", "[view]") {
  TempDir dir;
  write_run_folder(dir.path());
  view::RunFolder folder(dir.path(), "", true);
  view::ViewServer server(loopback_any_port(), nullptr, &folder);
  server.start();
  const int port = server.port();
  REQUIRE(port > 0);

  const Reply page = http_get(port, "/");
  CHECK(page.status == 200);
  CHECK(page.body.find("<html") != std::string::npos);
  const Reply info = http_get(port, "/api/info");
  REQUIRE(info.status == 200);
  const Json j = Json::parse(info.body);
  CHECK(j["mode"] == "offline");
  CHECK(j["files"] == Json({"map.ply", "trajectory.tum", "slam.json"}));
  CHECK(j["image"]["width"] == 640);
  CHECK(http_get(port, "/files/map.ply").body == *folder.read("map.ply"));
  CHECK(http_get(port, "/api/events").status == 404);  // offline: no live stream

  for (const std::string target :
       {"/files/../slam.json", "/files/..%2Fslam.json", "/files/%2e%2e%2f%2e%2e%2fetc%2fpasswd", "/files/notes.txt",
        "/files/.hidden", "/files/", "/app/../../../etc/passwd", "/app/..%2F..%2Fetc%2Fpasswd",
        "/vendor/%2e%2e/index.html", "/etc/passwd", "/files//etc/passwd", "/files/map.ply/../../notes.txt"}) {
    const Reply r = http_get(port, target);
    INFO(target);
    CHECK((r.status == 404 || r.status == 400));
    CHECK(r.body.find("root:") == std::string::npos);
    CHECK(r.body.find("a file that is not an output") == std::string::npos);
  }
  // Read-only: other methods find no handler.
  const int fd = connect_local(port);
  send_all(fd, "POST /files/map.ply HTTP/1.1\r\nHost: x\r\nConnection: close\r\nContent-Length: 2\r\n\r\nhi");
  char buf[256] = {};
  CHECK(::recv(fd, buf, sizeof buf - 1, 0) > 0);
  ::close(fd);
  CHECK(std::string(buf).find(" 200 ") == std::string::npos);
  server.stop();
}

TEST_CASE("server: a token is required when set, by query, cookie or bearer", "[view]") {
  TempDir dir;
  write_run_folder(dir.path());
  view::RunFolder folder(dir.path(), "", true);
  view::ViewServer server(loopback_any_port("s3cret-token"), nullptr, &folder);
  server.start();
  const int port = server.port();
  CHECK(http_get(port, "/").status == 401);
  CHECK(http_get(port, "/api/info").status == 401);
  CHECK(http_get(port, "/files/map.ply").status == 401);
  CHECK(http_get(port, "/?token=wrong").status == 401);
  CHECK(http_get(port, "/?token=s3cret-toke").status == 401);
  const Reply ok = http_get(port, "/?token=s3cret-token");
  CHECK(ok.status == 200);
  CHECK(ok.headers.find("Set-Cookie: firebot_token=s3cret-token; HttpOnly; SameSite=Strict") != std::string::npos);
  CHECK(http_get(port, "/api/info", "Cookie: theme=dark; firebot_token=s3cret-token\r\n").status == 200);
  CHECK(http_get(port, "/api/info", "Cookie: firebot_token=nope\r\n").status == 401);
  CHECK(http_get(port, "/api/info", "Authorization: Bearer s3cret-token\r\n").status == 200);
  CHECK(server.url().find("?token=s3cret-token") != std::string::npos);
  server.stop();

  // Beyond loopback without a token the server refuses to exist; the CLI makes one up.
  view::ViewServerOptions open;
  open.host = "0.0.0.0";
  CHECK_THROWS_AS(view::ViewServer(open, nullptr, &folder), ConfigError);
  const std::string made = view::resolve_token("0.0.0.0", "");
  CHECK(made.size() == 32);
  CHECK(made.find_first_not_of("0123456789abcdef") == std::string::npos);
  CHECK(made != view::resolve_token("0.0.0.0", ""));
  CHECK(view::resolve_token("127.0.0.1", "").empty());
  CHECK(view::is_loopback("localhost"));
  CHECK(view::is_loopback("127.0.0.2"));
  CHECK_FALSE(view::is_loopback("192.168.1.5"));
}

TEST_CASE("server: a client that stops reading is dropped, the producer never waits, 100 connections", "[view]") {
  slam::LiveFeed feed;
  view::LiveBroadcast broadcast(feed);
  broadcast.start();
  view::ViewServerOptions options = loopback_any_port();
  options.write_timeout_s = 1;
  options.keep_alive_ms = 100;
  view::ViewServer server(options, &broadcast, nullptr);
  server.start();
  const int port = server.port();

  // The stuck client: asks for the stream, never reads. Its socket buffers
  // fill with frames of noise (large JPEGs), then writes time out.
  const int stuck = connect_local(port);
  int small = 4096;
  ::setsockopt(stuck, SOL_SOCKET, SO_RCVBUF, &small, sizeof small);
  send_all(stuck, "GET /api/events HTTP/1.1\r\nHost: x\r\n\r\n");
  REQUIRE(eventually([&] { return server.open_streams() == 1; }, 5));
  cv::RNG rng(7);
  for (std::uint64_t i = 1; i <= 60; ++i) {
    slam::LiveFrame f = small_frame(i);
    f.img8 = cv::Mat(512, 640, CV_8UC1);
    rng.fill(f.img8, cv::RNG::UNIFORM, 0, 256);
    f.hot.release();
    feed.frame_done();
    feed.publish_frame(std::move(f));  // returns at once: a mailbox write
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
  }
  CHECK(eventually([&] { return server.open_streams() == 0; }, 10));  // dropped after the write timeout
  ::close(stuck);

  // A reading client still gets frames.
  {
    const int fd = connect_local(port);
    send_all(fd, "GET /api/events HTTP/1.1\r\nHost: x\r\n\r\n");
    feed.publish_frame(small_frame(61));
    std::string got;
    char buf[65536];
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(5);
    while (got.find("event: frame") == std::string::npos && std::chrono::steady_clock::now() < end) {
      const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
      if (n <= 0) break;
      got.append(buf, static_cast<std::size_t>(n));
    }
    CHECK(got.find("text/event-stream") != std::string::npos);
    CHECK(got.find("event: frame") != std::string::npos);
    ::close(fd);
  }

  // 100 streams and 100 page requests opened and closed at once.
  std::vector<int> fds;
  for (int i = 0; i < 100; ++i) {
    fds.push_back(connect_local(port));
    send_all(fds.back(), i % 2 ? "GET /api/events HTTP/1.1\r\nHost: x\r\n\r\n" : "GET / HTTP/1.1\r\nHost: x\r\n\r\n");
  }
  for (int fd : fds) ::close(fd);
  for (int i = 0; i < 100; ++i) CHECK(http_get(port, "/api/info").status == 200);
  CHECK(eventually([&] { return server.open_streams() == 0; }, 15));
  server.stop();
  broadcast.stop();
}

TEST_CASE("web assets: the page and its modules are embedded", "[view]") {
  const view::EmbeddedFile* index = view::find_web_file("/");
  REQUIRE(index);
  CHECK(std::string(index->url) == "/index.html");
  CHECK(view::find_web_file("/app/main.js"));
  CHECK_FALSE(view::find_web_file("/app/missing.js"));
  CHECK(view::content_type_for("x.js") == "text/javascript; charset=utf-8");
  CHECK(view::content_type_for("map.ply") == "application/octet-stream");
}

TEST_CASE("frame JPEG: grey without hot pixels, hot pixels tinted red-orange", "[view]") {
  cv::Mat img(64, 64, CV_8UC1, cv::Scalar(100));
  cv::Mat hot = cv::Mat::zeros(64, 64, CV_8UC1);
  const cv::Mat grey = cv::imdecode(view::frame_jpeg(img, hot, 90), cv::IMREAD_UNCHANGED);
  CHECK(grey.channels() == 1);
  hot(cv::Rect(0, 0, 32, 64)).setTo(255);
  const cv::Mat colour = cv::imdecode(view::frame_jpeg(img, hot, 90), cv::IMREAD_UNCHANGED);
  REQUIRE(colour.channels() == 3);
  // Half grey 100, half (B, G, R) = (0, 90, 255): (50, 95, 178) in the hot half.
  const cv::Vec3b in_hot = colour.at<cv::Vec3b>(32, 8), outside = colour.at<cv::Vec3b>(32, 56);
  CHECK(std::abs(in_hot[0] - 50) <= 6);
  CHECK(std::abs(in_hot[1] - 95) <= 6);
  CHECK(std::abs(in_hot[2] - 178) <= 6);
  CHECK(std::abs(outside[0] - 100) <= 4);
  CHECK(std::abs(outside[2] - 100) <= 4);
}
