#pragma once
// What `firebot slam --serve` and `firebot view` share: the --bind/--token
// options, and a ViewServer started and announced on stderr.

#include <memory>
#include <string>

#include <CLI/CLI.hpp>

#include "view/view_server.h"

namespace firebot::cli {

struct ViewArgs {
  std::string bind = "127.0.0.1:8080";
  std::string token;
};

// Adds --bind and --token to `cmd`.
void add_view_options(CLI::App& cmd, ViewArgs& args);

// "HOST:PORT", "[::1]:PORT" or ":PORT" (loopback); ConfigError naming the text.
view::ViewServerOptions parse_bind(const std::string& text);

// Starts the server (a token is made up when binding beyond loopback without
// one) and prints where to open the page.
std::unique_ptr<view::ViewServer> start_view_server(const ViewArgs& args, view::LiveBroadcast* live,
                                                    view::RunFolder* folder, const char* command);

// Serves until a stop signal (seconds < 0) or for `seconds`; returns the
// signal, 0 when the time ran out.
int serve_until_stopped(double seconds);

}  // namespace firebot::cli
