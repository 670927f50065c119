#pragma once
// The operator view's page, compiled into the binary (cmake/embed_files.cmake
// turns web/index.html, web/src/* and three.js from web/node_modules into
// byte arrays), so `firebot view` and `firebot slam --serve` need neither
// the network nor a data folder.

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

namespace firebot::view {

struct EmbeddedFile {
  const char* url;  // "/index.html", "/app/main.js", "/vendor/three.module.js"
  const unsigned char* data;
  std::size_t size;
};

// Every embedded file (generated source).
const std::vector<EmbeddedFile>& embedded_web_files();

// The file served at `url` ("/" is "/index.html"), or null.
const EmbeddedFile* find_web_file(std::string_view url);

// The Content-Type for a file name, by its extension.
std::string content_type_for(std::string_view name);

// True when the build found three.js (web/node_modules, `npm ci` in web/):
// without it the page cannot draw the map.
bool web_vendor_embedded();

}  // namespace firebot::view
