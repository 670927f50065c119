#include "core/yaml_structure.h"

#include <cstdio>
#include <string_view>
#include <vector>

#include "core/error.h"

namespace firebot {
namespace {

// Deeper nesting than any calibration file has; OpenCV's parser recurses once
// per level, so a file of a million "[" must not reach it.
constexpr std::size_t kMaxDepth = 64;

bool is_space(char c) { return c == ' ' || c == '\t'; }

std::string_view trim_left(std::string_view s) {
  while (!s.empty() && is_space(s.front())) s.remove_prefix(1);
  return s;
}

bool is_comment_or_empty(std::string_view s) {
  s = trim_left(s);
  return s.empty() || s.front() == '#';
}

// The checker of one text: lines are fed in order; `fail` names the line.
class YamlStructureCheck {
 public:
  explicit YamlStructureCheck(const std::filesystem::path& path) : path_(path) {}

  void line(std::size_t number, std::string_view text) {
    number_ = number;
    refuse_control_characters(text);
    if (!flows_.empty()) {  // a flow list or map continued from a line above
      flow(text, 0);
      return;
    }
    std::size_t indent = 0;
    while (indent < text.size() && text[indent] == ' ') ++indent;
    std::string_view body = text.substr(indent);
    if (is_comment_or_empty(body)) return;  // blank lines may hold tabs
    if (body.front() == '\t') fail("a tab in the indentation (YAML indents with spaces)");
    if (body.front() == '%') return directive(body);
    if (document_marker(body)) return;
    // OpenCV 4.6 hangs on a "-" after "..." (found by fuzz_calib_euroc).
    if (ended_) fail("text after the end of the document ('...'); a new document starts with '---'");
    seen_content_ = true;
    place_indentation(indent);
    node(body, indent);
  }

  void end() {
    if (!flows_.empty()) {
      number_ = flow_opened_at_;
      fail(std::string("'") + flows_.front() + "' is not closed");
    }
  }

 private:
  [[noreturn]] void fail(const std::string& problem) const {
    throw DataError(path_, number_, "malformed YAML: " + problem);
  }

  void refuse_control_characters(std::string_view text) const {
    for (const char c : text) {
      const auto byte = static_cast<unsigned char>(c);
      if ((byte < 0x20 && c != '\t') || byte == 0x7f) {
        char code[8];
        std::snprintf(code, sizeof code, "0x%02x", byte);
        fail(std::string("control character ") + code + " (a binary or damaged file?)");
      }
    }
  }

  void directive(std::string_view body) const {
    if (seen_content_) fail("a '%' directive after the document started");
    if (body.rfind("%YAML", 0) != 0 && body.rfind("%TAG", 0) != 0) fail("unknown directive (expected %YAML or %TAG)");
  }

  // "---" starts a document, "..." ends one; either stands alone on its line.
  bool document_marker(std::string_view body) {
    if (body.rfind("---", 0) != 0 && body.rfind("...", 0) != 0) return false;
    // "---x" would be a plain text in YAML, but OpenCV 4.6 takes it for
    // "---" and then hangs on a later value that starts with "-".
    const std::string_view rest = body.substr(3);
    if (!is_comment_or_empty(rest) || (!rest.empty() && !is_space(rest.front())))
      fail(body[0] == '-' ? "'---' must stand alone on its line" : "'...' must stand alone on its line");
    indents_.clear();
    opens_block_ = false;
    seen_content_ = false;
    ended_ = body[0] == '.';
    return true;
  }

  // Block structure: a line may go deeper only below a line that opens a
  // block ("key:", "- "), and may come back only to an indentation of an
  // enclosing block.
  void place_indentation(std::size_t indent) {
    if (indents_.empty()) {
      indents_.push_back(indent);
    } else if (indent > indents_.back()) {
      if (!opens_block_) fail("indented deeper than the line above, which opens no block ('key:' or '- ')");
      push_level(indent);
    } else {
      while (!indents_.empty() && indents_.back() > indent) indents_.pop_back();
      if (indents_.empty() || indents_.back() != indent)
        fail("its indentation (" + std::to_string(indent) + " spaces) matches no enclosing block");
    }
    opens_block_ = false;
  }

  void refuse_depth(std::size_t depth) const {
    if (depth >= kMaxDepth) fail("nested deeper than " + std::to_string(kMaxDepth) + " levels");
  }

  void push_level(std::size_t indent) {
    refuse_depth(indents_.size());
    indents_.push_back(indent);
  }

  // One block node: list markers, then "key: value", a flow, a quoted or
  // plain text. `column` is where `body` starts in the line.
  void node(std::string_view body, std::size_t column) {
    bool item = false;
    while (body == "-" || body.rfind("- ", 0) == 0) {
      item = true;
      const std::string_view after = trim_left(body.substr(1));
      column += body.size() - after.size();
      body = after;
      if (is_comment_or_empty(body)) {
        opens_block_ = true;
        return;
      }
      // "- key: value" opens a map whose next keys align with "key".
      push_level(column);
    }
    const std::size_t colon = key_separator(body);
    if (colon == std::string_view::npos) {
      if (!item && !starts_flow(body)) fail("expected 'key: value' or '- item'");
      return value(body);
    }
    if (trim_left(body.substr(0, colon)).empty()) fail("a key is missing before ':'");
    const std::string_view rest = trim_left(body.substr(colon + 1));
    if (rest == "-" || rest.rfind("- ", 0) == 0) fail("a list item cannot follow 'key:' on the same line");
    value(rest);
  }

  static bool starts_flow(std::string_view s) { return !s.empty() && (s.front() == '[' || s.front() == '{'); }

  // Where the key of "key: value" (or "key:value", which OpenCV also reads)
  // ends; npos when the line holds no key.
  std::size_t key_separator(std::string_view body) const {
    if (body.empty()) return std::string_view::npos;
    if (body.front() == '"' || body.front() == '\'') {
      const std::size_t close = quote_end(body, 0);
      const std::string_view after = trim_left(body.substr(close));
      if (!after.empty() && after.front() == ':') return body.size() - after.size();
      return std::string_view::npos;
    }
    if (starts_flow(body)) return std::string_view::npos;
    for (std::size_t i = 0; i < body.size(); ++i) {
      if (body[i] == '#' && i > 0 && is_space(body[i - 1])) return std::string_view::npos;
      if (body[i] == ':') return i;
    }
    return std::string_view::npos;
  }

  // A value after "key:" or "- ": empty (a block follows), a tag, a flow,
  // a quoted or a plain text.
  void value(std::string_view rest) {
    if (is_comment_or_empty(rest)) {
      opens_block_ = true;
      return;
    }
    if (rest.front() == '!') {  // a tag such as "!!opencv-matrix"
      std::size_t end = 0;
      while (end < rest.size() && !is_space(rest[end])) ++end;
      rest = trim_left(rest.substr(end));
      if (is_comment_or_empty(rest)) {
        opens_block_ = true;
        return;
      }
    }
    switch (rest.front()) {
      case '[':
      case '{':
        flow_opened_at_ = number_;
        return flow(rest, 0);
      case '"':
      case '\'':
        if (!is_comment_or_empty(rest.substr(quote_end(rest, 0)))) fail("text after a quoted value");
        return;
      case '|':
      case '>':
        fail("block texts ('|', '>') are not read here");
      case '&':
      case '*':
        fail("anchors and aliases ('&', '*') are not read here");
      case ']':
      case '}':
        fail(std::string("'") + rest.front() + "' without its '" + (rest.front() == ']' ? '[' : '{') + "'");
      default:
        return;  // a plain text or number
    }
  }

  // The end (one past the closing quote) of the quoted text starting at `open`.
  std::size_t quote_end(std::string_view s, std::size_t open) const {
    const char quote = s[open];
    for (std::size_t i = open + 1; i < s.size(); ++i) {
      if (quote == '"' && s[i] == '\\') {
        ++i;
      } else if (s[i] == quote) {
        if (quote == '\'' && i + 1 < s.size() && s[i + 1] == '\'') {
          ++i;  // '' is a quote inside single quotes
        } else {
          return i + 1;
        }
      }
    }
    fail("a quoted text is not closed on its line");
  }

  // Scans flow brackets from `i`; returns where the outermost flow closed
  // (npos when it goes on to the next line).
  std::size_t scan_flow(std::string_view s, std::size_t i) {
    for (; i < s.size(); ++i) {
      const char c = s[i];
      if (c == '"' || c == '\'') {
        i = quote_end(s, i) - 1;
      } else if (c == '#' && (i == 0 || is_space(s[i - 1]))) {
        return std::string_view::npos;  // a comment to the end of the line
      } else if (c == '[' || c == '{') {
        refuse_depth(flows_.size());
        flows_.push_back(c);
      } else if (c == ']' || c == '}') {
        const char open = c == ']' ? '[' : '{';
        if (flows_.empty()) fail(std::string("'") + c + "' without its '" + open + "'");
        if (flows_.back() != open) fail(std::string("'") + c + "' closes a '" + flows_.back() + "'");
        flows_.pop_back();
        if (flows_.empty()) return i + 1;
      }
    }
    return std::string_view::npos;
  }

  // Scans a flow from `from` of `s`; only a comment may follow where it closes.
  void flow(std::string_view s, std::size_t from) {
    const std::size_t end = scan_flow(s, from);
    if (end != std::string_view::npos && !is_comment_or_empty(s.substr(end)))
      fail("text after the closing '" + std::string(1, s[end - 1]) + "'");
  }

  const std::filesystem::path& path_;
  std::size_t number_ = 0;
  std::vector<std::size_t> indents_;
  std::vector<char> flows_;
  std::size_t flow_opened_at_ = 0;
  bool opens_block_ = false;
  bool seen_content_ = false;
  bool ended_ = false;  // after "...", until "---"
};

}  // namespace

void check_yaml_structure(const std::string& text, const std::filesystem::path& path) {
  YamlStructureCheck check(path);
  std::size_t number = 1;
  std::size_t start = 0;
  while (start <= text.size()) {
    std::size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    std::string_view line(text.data() + start, end - start);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    check.line(number, line);
    start = end + 1;
    ++number;
  }
  check.end();
}

}  // namespace firebot
