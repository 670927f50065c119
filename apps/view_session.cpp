#include "apps/view_session.h"

#include <chrono>
#include <iostream>
#include <thread>

#include "apps/stop_signals.h"
#include "core/error.h"
#include "view/web_assets.h"

namespace firebot::cli {

void add_view_options(CLI::App& cmd, ViewArgs& args) {
  cmd.add_option("--bind", args.bind,
                 "HOST:PORT to serve the operator view on (port 0: any free one). Beyond loopback a token is "
                 "required (--token, or one is made up and printed)")
      ->capture_default_str();
  cmd.add_option("--token", args.token, "Secret that every request must carry (?token=, cookie or Bearer header)");
}

view::ViewServerOptions parse_bind(const std::string& text) {
  view::ViewServerOptions o;
  const std::size_t colon = text.rfind(':');
  if (colon == std::string::npos) throw ConfigError("--bind '" + text + "': expected HOST:PORT, e.g. 127.0.0.1:8080");
  std::string host = text.substr(0, colon);
  const std::string port = text.substr(colon + 1);
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']') host = host.substr(1, host.size() - 2);
  if (host.empty()) host = "127.0.0.1";
  std::size_t used = 0;
  int value = -1;
  try {
    value = std::stoi(port, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (port.empty() || used != port.size() || value < 0 || value > 65535)
    throw ConfigError("--bind '" + text + "': the port must be a number in 0..65535");
  o.host = host;
  o.port = value;
  return o;
}

std::unique_ptr<view::ViewServer> start_view_server(const ViewArgs& args, view::LiveBroadcast* live,
                                                    view::RunFolder* folder, const char* command) {
  view::ViewServerOptions options = parse_bind(args.bind);
  const bool made_up = args.token.empty() && !view::is_loopback(options.host);
  options.token = view::resolve_token(options.host, args.token);
  auto server = std::make_unique<view::ViewServer>(options, live, folder);
  server->start();
  if (!view::web_vendor_embedded())
    std::cerr << command << ": warning: built without three.js (run `npm ci` in web/ and rebuild): the page "
              << "cannot draw the 3D map\n";
  std::cerr << command << ": operator view at " << server->url() << (made_up ? "  (token made up for this run)" : "")
            << "\n";
  return server;
}

int serve_until_stopped(double seconds) {
  StopSignals signals;
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds < 0 ? 1e9 : seconds);
  while (!stop_signal().load() && std::chrono::steady_clock::now() < end)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  return stop_signal().load();
}

}  // namespace firebot::cli
