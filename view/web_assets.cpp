#include "view/web_assets.h"

namespace firebot::view {

const EmbeddedFile* find_web_file(std::string_view url) {
  if (url == "/") url = "/index.html";
  for (const EmbeddedFile& file : embedded_web_files())
    if (url == file.url) return &file;
  return nullptr;
}

namespace {
bool ends_with(std::string_view s, std::string_view suffix) {
  return s.size() >= suffix.size() && s.substr(s.size() - suffix.size()) == suffix;
}
}  // namespace

std::string content_type_for(std::string_view name) {
  if (ends_with(name, ".html")) return "text/html; charset=utf-8";
  if (ends_with(name, ".js") || ends_with(name, ".mjs")) return "text/javascript; charset=utf-8";
  if (ends_with(name, ".css")) return "text/css; charset=utf-8";
  if (ends_with(name, ".json")) return "application/json";
  if (ends_with(name, ".svg")) return "image/svg+xml";
  if (ends_with(name, ".png")) return "image/png";
  if (ends_with(name, ".tum") || ends_with(name, ".txt")) return "text/plain; charset=utf-8";
  return "application/octet-stream";  // map.ply and anything else: bytes
}

bool web_vendor_embedded() {
  for (const EmbeddedFile& file : embedded_web_files())
    if (std::string_view(file.url).rfind("/vendor/three", 0) == 0) return true;
  return false;
}

}  // namespace firebot::view
