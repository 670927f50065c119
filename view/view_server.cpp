#include "view/view_server.h"

#include <httplib.h>

#include <algorithm>
#include <random>
#include <regex>

#include "core/background_thread.h"
#include "core/error.h"
#include "core/run_environment.h"
#include "view/live_broadcast.h"
#include "view/run_folder.h"
#include "view/web_assets.h"

namespace firebot::view {

bool is_loopback(const std::string& host) {
  return host == "localhost" || host == "::1" || host.rfind("127.", 0) == 0;
}

std::string resolve_token(const std::string& host, const std::string& given) {
  if (!given.empty() || is_loopback(host)) return given;
  std::random_device device;  // the kernel's randomness: the token guards the robot's view
  static constexpr char hex[] = "0123456789abcdef";
  std::string token;
  for (int i = 0; i < 32; ++i) token += hex[device() & 15u];
  return token;
}

namespace {

constexpr const char* kCookie = "firebot_token";

// Equal strings compare in time independent of where they differ.
bool same_secret(const std::string& a, const std::string& b) {
  if (a.size() != b.size()) return false;
  unsigned char diff = 0;
  for (std::size_t i = 0; i < a.size(); ++i) diff |= static_cast<unsigned char>(a[i] ^ b[i]);
  return diff == 0;
}

std::string cookie_value(const httplib::Request& req, const std::string& name) {
  const std::string cookies = req.get_header_value("Cookie");
  std::size_t pos = 0;
  while (pos < cookies.size()) {
    std::size_t end = cookies.find(';', pos);
    if (end == std::string::npos) end = cookies.size();
    std::string pair = cookies.substr(pos, end - pos);
    const std::size_t start = pair.find_first_not_of(' ');
    pair = start == std::string::npos ? "" : pair.substr(start);
    if (pair.rfind(name + "=", 0) == 0) return pair.substr(name.size() + 1);
    pos = end + 1;
  }
  return {};
}

// Bytes through a content provider of known length, not set_content():
// cpp-httplib 0.11 brotli-compresses set_content() bodies of text types
// whenever the browser offers it, which took 2.3-2.9 s for three.js here
// against 10-16 ms uncompressed; on loopback or a robot's Wi-Fi the bytes
// are cheaper than the CPU.
void send_bytes(httplib::Response& res, std::shared_ptr<const std::string> owned, const char* data, std::size_t size,
                const std::string& type) {
  res.set_content_provider(
      size, type,
      [owned, data, size](std::size_t offset, std::size_t length, httplib::DataSink& sink) {
        const std::size_t n = std::min(length, size - offset);
        return sink.write(data + offset, n);
      });
  res.set_header("Cache-Control", "no-cache");
}

void send_text(httplib::Response& res, std::string text, const std::string& type) {
  auto owned = std::make_shared<const std::string>(std::move(text));
  send_bytes(res, owned, owned->data(), owned->size(), type);
}

void plain_error(httplib::Response& res, int status, const std::string& text) {
  res.status = status;
  res.set_content(text + "\n", "text/plain; charset=utf-8");
}

}  // namespace

struct ViewServer::Impl {
  ViewServerOptions options;
  LiveBroadcast* live;
  RunFolder* folder;
  httplib::Server server;
  std::thread thread;
  int port = 0;
  std::atomic<std::size_t> streams{0};
  const std::string version = build_environment().value("version", "");  // once: it asks git and the CPU

  Impl(ViewServerOptions o, LiveBroadcast* l, RunFolder* f) : options(std::move(o)), live(l), folder(f) {}

  bool authorised(const httplib::Request& req, httplib::Response& res) const {
    if (options.token.empty()) return true;
    if (req.has_param("token") && same_secret(req.get_param_value("token"), options.token)) {
      // The page's own later requests (modules, fetch, EventSource) carry this.
      res.set_header("Set-Cookie", std::string(kCookie) + "=" + options.token + "; HttpOnly; SameSite=Strict; Path=/");
      return true;
    }
    if (same_secret(cookie_value(req, kCookie), options.token)) return true;
    const std::string auth = req.get_header_value("Authorization");
    return auth.rfind("Bearer ", 0) == 0 && same_secret(auth.substr(7), options.token);
  }

  Json info() const {
    Json j = {{"mode", live ? "live" : "offline"},
              {"version", version},
              {"files", folder ? Json(folder->files()) : Json::array()}};
    Json run = folder ? folder->run_info() : Json::object();
    if (live) {
      const Json l = live->info();
      for (const char* key : {"dataset", "pipeline", "config", "completed"}) run[key] = l[key];
      run["width"] = l["width"];
      run["height"] = l["height"];
    }
    j["image"] = {{"width", run.value("width", 0)}, {"height", run.value("height", 0)}};
    run.erase("width");
    run.erase("height");
    j["run"] = run;
    return j;
  }

  void serve_asset(const httplib::Request& req, httplib::Response& res) const {
    const EmbeddedFile* file = find_web_file(req.path);
    if (!file) return plain_error(res, 404, "not found: " + req.path);
    send_bytes(res, nullptr, reinterpret_cast<const char*>(file->data), file->size, content_type_for(file->url));
  }

  void serve_file(const httplib::Request& req, httplib::Response& res) const {
    const std::string name = req.matches[1];
    const std::optional<std::string> bytes = folder ? folder->read(name) : std::nullopt;
    if (!bytes) return plain_error(res, 404, "not found: " + name);
    send_text(res, std::move(*bytes), content_type_for(name));
  }

  void serve_events(httplib::Response& res) {
    if (!live) return plain_error(res, 404, "no live run (this is `firebot view`)");
    if (streams.fetch_add(1) >= options.max_streams) {
      streams.fetch_sub(1);
      return plain_error(res, 503, "too many live streams (" + std::to_string(options.max_streams) + ")");
    }
    res.set_header("Cache-Control", "no-cache");
    res.set_header("X-Accel-Buffering", "no");
    // The content provider runs on this request's thread: named once per stream.
    name_this_thread("view-stream");
    live->attach();
    auto cursor = std::make_shared<LiveBroadcast::Cursor>();
    const auto wait = std::chrono::milliseconds(options.keep_alive_ms);
    res.set_chunked_content_provider(
        "text/event-stream",
        [this, cursor, wait](std::size_t, httplib::DataSink& sink) {
          if (live->stopped()) {
            sink.done();
            return true;
          }
          const std::string events = live->next_events(*cursor, wait);
          // false: the client went away or did not read within the write
          // timeout; httplib then closes the connection.
          return sink.write(events.data(), events.size());
        },
        [this](bool) {
          live->detach();
          streams.fetch_sub(1);
        });
  }

  void routes() {
    server.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
      if (authorised(req, res)) return httplib::Server::HandlerResponse::Unhandled;
      plain_error(res, 401, "a token is required: open the URL `firebot` printed (…/?token=…)");
      return httplib::Server::HandlerResponse::Handled;
    });
    server.Get("/", [this](const httplib::Request& req, httplib::Response& res) { serve_asset(req, res); });
    server.Get("/index.html", [this](const httplib::Request& req, httplib::Response& res) { serve_asset(req, res); });
    server.Get(R"(/(app|vendor)/[A-Za-z0-9_][A-Za-z0-9_.-]*)",
               [this](const httplib::Request& req, httplib::Response& res) { serve_asset(req, res); });
    server.Get("/api/info", [this](const httplib::Request&, httplib::Response& res) {
      send_text(res, info().dump(), "application/json");
    });
    server.Get("/api/events", [this](const httplib::Request&, httplib::Response& res) { serve_events(res); });
    // A bare name: no '/', no leading dot, so no request can leave the folder.
    server.Get(R"(/files/([A-Za-z0-9_][A-Za-z0-9_.-]*))",
               [this](const httplib::Request& req, httplib::Response& res) { serve_file(req, res); });
    server.set_error_handler([](const httplib::Request& req, httplib::Response& res) {
      if (res.body.empty()) plain_error(res, res.status, "not found: " + req.path);
    });
    server.set_exception_handler([](const httplib::Request&, httplib::Response& res, std::exception_ptr error) {
      std::string what = "internal error";
      try {
        if (error) std::rethrow_exception(error);
      } catch (const std::exception& e) {
        what = e.what();
      } catch (...) {
      }
      plain_error(res, 500, what);
    });
  }
};

ViewServer::ViewServer(ViewServerOptions options, LiveBroadcast* live, RunFolder* folder)
    : impl_(std::make_unique<Impl>(std::move(options), live, folder)) {
  if (!is_loopback(impl_->options.host) && impl_->options.token.empty())
    throw ConfigError("view: binding to " + impl_->options.host + " needs a token (resolve_token makes one)");
  if (impl_->options.port < 0 || impl_->options.port > 65535)
    throw ConfigError("view: port " + std::to_string(impl_->options.port) + " is not in 0..65535");
  const std::size_t threads = impl_->options.max_streams + 8;  // every stream holds a thread
  impl_->server.new_task_queue = [threads] { return new httplib::ThreadPool(threads); };
  impl_->server.set_write_timeout(impl_->options.write_timeout_s, 0);
  impl_->server.set_read_timeout(5, 0);
  impl_->server.set_payload_max_length(64 * 1024);  // GET only: nothing large ever comes in
  impl_->server.set_tcp_nodelay(true);  // small events go out at once, not after Nagle's delay
  // The accept loop wakes every idle interval (10 ms by default: 100
  // wake-ups a second on a robot's 2 cores, beside the SLAM); once a second
  // is enough, stop() wakes it anyway.
  impl_->server.set_idle_interval(1, 0);
  impl_->routes();
}

ViewServer::~ViewServer() { stop(); }

void ViewServer::start() {
  Impl& d = *impl_;
  const std::string where = d.options.host + ":" + std::to_string(d.options.port);
  if (d.options.port == 0) {
    d.port = d.server.bind_to_any_port(d.options.host);
    if (d.port <= 0) throw ConfigError("view: cannot bind to " + d.options.host + " (any port)");
  } else {
    if (!d.server.bind_to_port(d.options.host, d.options.port))
      throw ConfigError("view: cannot bind to " + where + " (in use, or not an address of this machine)");
    d.port = d.options.port;
  }
  d.thread = std::thread([&d] {
    // The server's thread pool is made by listen: its threads inherit the
    // idle priority, so no request ever takes a core the SLAM wants.
    become_background_thread("view-accept");
    d.server.listen_after_bind();
  });
}

void ViewServer::stop() {
  if (!impl_) return;
  if (impl_->thread.joinable()) {
    impl_->server.stop();
    impl_->thread.join();
  }
}

int ViewServer::port() const { return impl_->port; }

std::string ViewServer::url() const {
  std::string host = impl_->options.host;
  if (host == "0.0.0.0") host = host_name();
  if (host.find(':') != std::string::npos) host = "[" + host + "]";
  std::string u = "http://" + host + ":" + std::to_string(impl_->port) + "/";
  if (!impl_->options.token.empty()) u += "?token=" + impl_->options.token;
  return u;
}

std::size_t ViewServer::open_streams() const { return impl_->streams.load(); }

}  // namespace firebot::view
