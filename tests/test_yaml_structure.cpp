// core/yaml_structure.h: the YAML calibration files are written in passes;
// what OpenCV 4.6's parser hangs on is refused, naming the line.
#include <catch2/catch.hpp>
#include <filesystem>
#include <string>

#include "core/calibration.h"
#include "core/calibration_formats.h"
#include "core/error.h"
#include "core/yaml_structure.h"
#include "tests/tests_support.h"

using namespace firebot;
using firebot::testing::TempDir;
using firebot::testing::write_text;
namespace fs = std::filesystem;

namespace {

// The line that check_yaml_structure names, or 0 when the text passes.
std::size_t refused_line(const std::string& text) {
  try {
    check_yaml_structure(text, "probe.yaml");
  } catch (const DataError& e) {
    // "probe.yaml:LINE: malformed YAML: ..."
    const std::string message = e.what();
    REQUIRE(message.rfind("probe.yaml:", 0) == 0);
    return std::stoul(message.substr(11));
  }
  return 0;
}

std::string refusal(const std::string& text) {
  try {
    check_yaml_structure(text, "probe.yaml");
  } catch (const DataError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("yaml structure: the calibration formats' files pass", "[yaml]") {
  // EuRoC sensor.yaml, with a multi-line flow list and a flow map
  CHECK(refused_line("%YAML:1.0\n"
                     "sensor_type: camera\n"
                     "comment: \"left: a colon inside quotes\"  # and a comment\n"
                     "T_BS:\n"
                     "  cols: 4\n"
                     "  rows: 4\n"
                     "  data: [1.0, 0.0, 0.0, 0.0,\n"
                     "         0.0, 1.0, 0.0, 0.0,\n"
                     "     0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]\n"
                     "resolution: [160, 128]\n"
                     "other: {rows: 4, cols: 4, data: [1]}\n"
                     "rate_hz:30\n") == 0);
  // Kalibr camchain: PyYAML's block lists at the key's indentation, and indented
  CHECK(refused_line("cam0:\n"
                     "  camera_model: pinhole\n"
                     "  rostopic: /cam0/image_raw\n"
                     "  T_cam_imu:\n"
                     "  - [1, 0, 0, 0]\n"
                     "  - [0, 1, 0, 0]\n"
                     "cam1:\n"
                     "  T_cn_cnm1:\n"
                     "    - [1, 0, 0, -0.1]\n"
                     "    - [0, 1, 0, 0]\n"
                     "  intrinsics: [100, 100, 80, 64]\n") == 0);
  // OpenCV FileStorage: "---", tags, a quoted key, CRLF line ends, 'it''s'
  CHECK(refused_line("%YAML:1.0\r\n"
                     "---\r\n"
                     "K1: !!opencv-matrix\r\n"
                     "   rows: 3\r\n"
                     "   dt: d\r\n"
                     "   data: [ 4.5e+02, 0., 3.2e+02,\r\n"
                     "       1. ]\r\n"
                     "\"quoted key\": 'it''s'\r\n") == 0);
  // a list of maps, items nested, empty values, a comment-only line
  CHECK(refused_line("cameras:\n"
                     "  - name: left\n"
                     "    size: [640, 512]\n"
                     "  # the right one\n"
                     "  - name: right\n"
                     "    extra:\n"
                     "      - - 1\n"
                     "        - 2\n"
                     "empty:\n"
                     "\t\n"
                     "\t# a comment after a tab\n"
                     "last: 1\n") == 0);
}

TEST_CASE("yaml structure: OpenCV's own YAML output passes", "[yaml]") {
  cv::FileStorage out(".yaml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
  out << "K" << cv::Mat(cv::Matx33d(460.5, 0, 320.25, 0, 461, 240, 0, 0, 1));
  out << "D" << cv::Mat(cv::Mat::zeros(1, 14, CV_64F));
  out << "name"
      << "thermal: left";
  out << "sizes" << std::vector<int>{640, 512, 320, 256, 160, 128, 80, 64, 40, 32, 20, 16, 10, 8};
  const std::string text = out.releaseAndGetString();
  CHECK(refused_line(text) == 0);
}

TEST_CASE("yaml structure: the inputs that hang OpenCV 4.6 are refused at their line", "[yaml]") {
  // Minimised from tests/fuzz/corpus/calib_*/regress-opencv-hang*: after a
  // key at indentation 1, a line at 0 that no block has, with a plain text.
  CHECK(refused_line(" _:S\nd  -\n]") == 2);
  CHECK_THAT(refusal(" _:S\nd  -\n]"), Catch::Contains("probe.yaml") && Catch::Contains("matches no enclosing block"));
  // "---" glued to a key: OpenCV then hangs on a value that starts with "-"
  CHECK(refused_line("%YAML:1.\n---t:8\n1: -\n") == 2);
  CHECK(refused_line("---image_width: 128\nK1: -x\n") == 1);
  CHECK(refused_line("---\nimage_width: 128\nK1: -x\n") == 0);
  // a "-" after the document's end "..." (fuzz_calib_euroc, minimised)
  CHECK(refused_line("t:a\n...\n-") == 3);
  CHECK(refused_line("t: a\n...\n---\nb: 1\n") == 0);
  // "key: -": a list item on the key's line
  CHECK_THAT(refusal("a: 1\nb: - 2\n"), Catch::Contains("list item cannot follow"));
}

TEST_CASE("yaml structure: each malformed form is refused at its line", "[yaml]") {
  CHECK(refused_line("a: 1\nplain words\n") == 2);           // no key, no item
  CHECK(refused_line("a: 1\n   b: 2\n") == 2);               // deeper below a value
  CHECK(refused_line("a:\n    b: 1\n  c: 2\n") == 3);        // back to an unknown level
  CHECK(refused_line("a:\n\tb: 1\n") == 2);                  // a tab in the indentation
  CHECK(refused_line("a: 1\nb: [1, 2,\n  3\nc: 4\n") == 2);  // "[" never closed
  CHECK_THAT(refusal("a: 1\nb: [1, 2,\n  3\nc: 4\n"), Catch::Contains("'[' is not closed"));
  CHECK(refused_line("a: [1, 2}\n") == 1);                      // "}" closes a "["
  CHECK(refused_line("a: 1]\nb: ]\n") == 2);                    // "]" alone
  CHECK(refused_line("a: [1] x\n") == 1);                       // text after a flow
  CHECK(refused_line("a: \"open\n") == 1);                      // quote not closed
  CHECK(refused_line("a: 1\nb: 2\x01\n") == 2);                 // control character
  CHECK(refused_line(std::string("a: 1\n\0b: 2\n", 11)) == 2);  // NUL
  CHECK(refused_line("a: |\n  text\n") == 1);                   // block text
  CHECK(refused_line("a: &x 1\nb: *x\n") == 1);                 // anchor
  CHECK(refused_line("a: 1\n: 2\n") == 2);                      // empty key
  CHECK(refused_line("a: 1\n%YAML:1.0\n") == 2);                // directive after content
  CHECK(refused_line("--- a: 1\n") == 1);                       // "---" with content
  CHECK(refused_line("a: " + std::string(100, '[')) == 1);      // nesting limit
}

TEST_CASE("yaml structure: the readers refuse the hanging inputs instead of hanging", "[yaml]") {
  TempDir dir("yaml-structure");
  const fs::path sensor = dir.path() / "sensor.yaml";
  write_text(sensor, "  camera_T_:moS0, 80, 64]\n od  - [1, 0, 0, -0.1]\n  - [0, 0, 0, 1]");
  CHECK_THROWS_WITH(read_euroc_camera(sensor),
                    Catch::Contains(sensor.string() + ":2") && Catch::Contains("malformed YAML"));
  // OpenCV's parse error quotes the text, here "(1892...): ", which once made
  // the line-number lookup throw std::out_of_range (fuzz_calib_euroc)
  write_text(sensor, "%YAMLm(n\"k(\xcbk(189200000000000000000000000000000000000): n\"");
  CHECK_THROWS_AS(read_euroc_camera(sensor), DataError);
  const fs::path stereo = dir.path() / "stereo.yaml";
  write_text(stereo, "%YAML:1.5\n---image_width: 128\nK1: -!o data: [1., 0.]\n");
  CHECK_THROWS_WITH(read_opencv_stereo(stereo),
                    Catch::Contains(stereo.string() + ":2") && Catch::Contains("'---' must stand alone"));
}
