#pragma once
// The operator view's web server (web/API.md): the embedded page, /api/info,
// the live events of a running SLAM (LiveBroadcast) and the files of a run
// folder, over HTTP with Debian's cpp-httplib.
//
// Why cpp-httplib and Server-Sent Events, not WebSocket: the view only ever
// pushes from the robot to the page, which SSE does over plain HTTP
// (EventSource reconnects by itself, passes proxies, needs no handshake
// code); cpp-httplib is one header and a small library in Debian, while
// websocketpp would bring Boost.Asio for a channel we never use backwards.
//
// Safety: it binds to loopback unless told otherwise; bound elsewhere, every
// request needs the token (query, cookie or bearer header). It answers GET
// only, from a fixed table of embedded assets and an allow-list of the run
// folder's plain files by bare name, so no request reaches any other path.
// Each live client is a cursor into the broadcast's shared log, written with
// a send timeout: a client that stops reading is dropped after
// `write_timeout_s`, and the SLAM never waits for any client.

#include <atomic>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "core/params.h"

namespace firebot::view {

class LiveBroadcast;
class RunFolder;

struct ViewServerOptions {
  std::string host = "127.0.0.1";
  int port = 8080;            // 0: any free port
  std::string token;          // required when host is not loopback (see resolve_token)
  std::size_t max_streams = 32;  // live event streams at once; more get 503
  int write_timeout_s = 5;
  int keep_alive_ms = 1000;   // an SSE comment this often when nothing happens
};

// True for 127.0.0.0/8, ::1 and "localhost".
bool is_loopback(const std::string& host);
// The token to require: the given one; for a non-loopback host without one a
// new random one (32 hex digits); empty on loopback without one.
std::string resolve_token(const std::string& host, const std::string& given);

class ViewServer {
 public:
  // `live` for `firebot slam --serve`, `folder` for `firebot view` (and, in
  // live mode, the output folder whose files appear once written). Either
  // may be null; both outlive the server.
  ViewServer(ViewServerOptions options, LiveBroadcast* live, RunFolder* folder);
  ~ViewServer();
  ViewServer(const ViewServer&) = delete;
  ViewServer& operator=(const ViewServer&) = delete;

  // Binds (ConfigError naming the address when it cannot) and serves in a
  // thread of its own.
  void start();
  void stop();
  int port() const;
  // http://host:port/ (with ?token=… when one is required).
  std::string url() const;
  std::size_t open_streams() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace firebot::view
