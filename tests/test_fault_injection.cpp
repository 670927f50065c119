// Fault injection (core/fault_injection.h): the FIREBOT_FAULTS grammar and
// what each fault does to the pairs the dataset reader hands out. The
// commands' behaviour under each fault is tests/fault_injection_test.sh.

#include <catch2/catch.hpp>
#include <csignal>

#include "core/error.h"
#include "core/fault_injection.h"
#include "datasets/asl_dataset.h"
#include "datasets/tiny_sequence.h"
#include "features/pipeline.h"
#include "tests/tests_support.h"

using namespace firebot;
using firebot::testing::TempDir;

namespace {

// Sets the active faults for one test and restores the previous ones.
class ActiveFaults {
 public:
  explicit ActiveFaults(const std::string& text) : previous_(faults::set_active(faults::parse(text))) {}
  ~ActiveFaults() { faults::set_active(previous_); }

 private:
  std::vector<faults::Fault> previous_;
};

bool same_pixels(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::countNonZero(a != b) == 0;
}

std::atomic<int> g_raised{0};
extern "C" void remember_signal(int signal) { g_raised.store(signal); }

}  // namespace

TEST_CASE("FIREBOT_FAULTS: KIND@PAIR items separated by commas", "[faults]") {
  const auto f = faults::parse(" frozen@12, flat@0,drop@3 ,throw@40,sigint@7,sigterm@9 ");
  REQUIRE(f.size() == 6);
  CHECK(f[0].kind == faults::Kind::Frozen);
  CHECK(f[0].pair == 12);
  CHECK(f[1].kind == faults::Kind::Flat);
  CHECK(f[1].pair == 0);
  CHECK(f[2].kind == faults::Kind::Drop);
  CHECK(f[3].kind == faults::Kind::Throw);
  CHECK(f[4].kind == faults::Kind::Sigint);
  CHECK(f[5].kind == faults::Kind::Sigterm);
  CHECK(f[5].pair == 9);
  CHECK(faults::parse("").empty());
  CHECK(faults::parse(" , ").empty());
}

TEST_CASE("FIREBOT_FAULTS: a malformed item names the variable, the item and the kinds", "[faults]") {
  CHECK_THROWS_WITH(faults::parse("frozen12"), Catch::Contains("FIREBOT_FAULTS") && Catch::Contains("\"frozen12\"") &&
                                                   Catch::Contains("KIND@PAIR"));
  CHECK_THROWS_WITH(faults::parse("freeze@3"), Catch::Contains("unknown fault \"freeze\"") &&
                                                   Catch::Contains("frozen, flat, drop, throw, sigint, sigterm"));
  CHECK_THROWS_AS(faults::parse("drop@-1"), ConfigError);
  CHECK_THROWS_AS(faults::parse("drop@"), ConfigError);
  CHECK_THROWS_AS(faults::parse("drop@1x"), ConfigError);
  CHECK_THROWS_AS(faults::parse("drop@99999999999999999999"), ConfigError);
}

TEST_CASE("injected faults change only the pairs they name", "[faults]") {
  TempDir dir("firebot-faults");
  TinySequenceOptions options;
  options.frozen_pair = -1;
  write_tiny_sequence(dir.path(), options);
  const AslDataset dataset(dir.path());
  const StereoFrame clean3 = dataset.load_pair(3), clean4 = dataset.load_pair(4), clean6 = dataset.load_pair(6);

  ActiveFaults active("frozen@4,flat@6,drop@8");
  SECTION("frozen: the images of the pair before, with the pair's own timestamps") {
    const StereoFrame frozen = dataset.load_pair(4);
    CHECK(same_pixels(frozen.left.raw16, clean3.left.raw16));
    CHECK(same_pixels(frozen.right.raw16, clean3.right.raw16));
    CHECK(frozen.t_ns == clean4.t_ns);
    CHECK(frozen.left.t_ns == clean4.left.t_ns);
    CHECK(same_pixels(dataset.load_pair(3).left.raw16, clean3.left.raw16));
  }
  SECTION("flat: one value per image, the image's mean") {
    const StereoFrame flat = dataset.load_pair(6);
    double lo = 0, hi = 0;
    cv::minMaxLoc(flat.left.raw16, &lo, &hi);
    CHECK(lo == hi);
    CHECK(lo == Approx(cv::mean(clean6.left.raw16)[0]).margin(1.0));
    cv::minMaxLoc(flat.right.raw16, &lo, &hi);
    CHECK(lo == hi);
  }
  SECTION("drop: the pair is in no selection") {
    const auto all = dataset.select({});
    CHECK(all.size() == dataset.pairs().size() - 1);
    CHECK(std::find(all.begin(), all.end(), 8) == all.end());
    CHECK(std::find(all.begin(), all.end(), 9) != all.end());
  }
}

TEST_CASE("an injected plugin exception is thrown by the pipeline on that pair only", "[faults]") {
  TempDir dir("firebot-faults");
  write_tiny_sequence(dir.path());
  const AslDataset dataset(dir.path());
  const Pipeline pipeline(Json{{"name", "FAST-BRIEF"},
                               {"extractor", {{"type", "fast"}}},
                               {"descriptor", {{"type", "brief"}}},
                               {"matcher", {{"type", "bruteforce"}}}},
                          "test");
  ActiveFaults active("throw@2");
  // The tiny sequence is 16-bit: FAST reads the 8-bit view, which the frame
  // preparation would fill; any image does here.
  auto with_8bit_view = [](StereoFrame frame) {
    frame.left.img8 = cv::Mat(frame.left.raw16.size(), CV_8UC1, cv::Scalar(128));
    return frame;
  };
  const StereoFrame ok = with_8bit_view(dataset.load_pair(1));
  CHECK_NOTHROW(pipeline.features(ok.left));
  const StereoFrame bad = with_8bit_view(dataset.load_pair(2));
  CHECK_THROWS_WITH(pipeline.features(bad.left), Catch::Contains("injected fault") && Catch::Contains("fast"));
  CHECK_NOTHROW(pipeline.features(ok.left));
}

TEST_CASE("injected signals are raised when their pair is loaded", "[faults]") {
  TempDir dir("firebot-faults");
  write_tiny_sequence(dir.path());
  const AslDataset dataset(dir.path());
  struct sigaction action {}, old_int {}, old_term {};
  action.sa_handler = remember_signal;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, &old_int);
  sigaction(SIGTERM, &action, &old_term);
  g_raised = 0;
  {
    ActiveFaults active("sigint@1,sigterm@3");
    dataset.load_pair(0);
    CHECK(g_raised == 0);
    dataset.load_pair(1);
    CHECK(g_raised == SIGINT);
    dataset.load_pair(3);
    CHECK(g_raised == SIGTERM);
  }
  sigaction(SIGINT, &old_int, nullptr);
  sigaction(SIGTERM, &old_term, nullptr);
}
