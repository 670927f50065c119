// Tests of calib/: the thesis's calibration quality numbers (eqs. 16-19) on
// hand-made cases, circle-grid detection on rendered heated boards, and the
// stereo calibration end to end on a short simulated board recording.

#include <catch2/catch.hpp>

#include <cmath>
#include <opencv2/calib3d.hpp>

#include "calib/circle_grid.h"
#include "calib/stereo_calibration.h"
#include "calib/stereo_quality.h"
#include "core/error.h"
#include "datasets/sim/sim_calibration_board.h"
#include "tests/tests_support.h"

using namespace firebot;
using namespace firebot::calib;

namespace {

// f = 100 px, c = (50, 50), no distortion, the right camera 0.1 m to the
// right of the left one (OpenCV: x_r = x_l + T, T = (-0.1, 0, 0)).
StereoCalibration hand_pair() {
  StereoCalibration s;
  for (CameraModel* c : {&s.left, &s.right}) {
    c->resolution = cv::Size(100, 100);
    c->K = cv::Matx33d(100, 0, 50, 0, 100, 50, 0, 0, 1);
    c->distortion = {0, 0, 0, 0, 0};
  }
  s.T = cv::Vec3d(-0.1, 0, 0);
  return s;
}

sim::SimOptions board_cameras() { return sim::resolve_options("garage-warm", {{"seed", 3}}); }

}  // namespace

TEST_CASE("eqs. 17-18: E = R [R^T T]x equals [T]x R and F maps pixels to their epipolar lines", "[calib]") {
  StereoCalibration s = hand_pair();
  cv::Rodrigues(cv::Vec3d(0.02, -0.03, 0.01), s.R);
  s.T = cv::Vec3d(-0.08, 0.002, 0.004);
  const cv::Matx33d E = essential_matrix(s);
  const cv::Matx33d Tx(0, -s.T[2], s.T[1], s.T[2], 0, -s.T[0], -s.T[1], s.T[0], 0);
  CHECK(cv::norm(E - Tx * s.R) < 1e-15);
  // A point 2 m in front of the left camera projects onto its epipolar line.
  const cv::Vec3d X(0.3, -0.2, 2.0);
  const cv::Vec3d Xr = s.R * X + s.T;
  const cv::Vec3d pl = s.left.K * (X / X[2]), pr = s.right.K * (Xr / Xr[2]);
  CHECK(std::abs(pr.dot(fundamental_matrix(s) * pl)) < 1e-12);
}

TEST_CASE("eq. 16 on a hand-computed pair: residual 0.002, 2 px from the epipolar line", "[calib]") {
  // Left (60, 50): ray (0.1, 0, 1); E ray = [T]x (0.1, 0, 1) = (0, 0.1, 0).
  // Right (40, 52): ray (-0.1, 0.02, 1), so p'^T F p = 0.02 * 0.1 = 0.002;
  // the epipolar line K^-T (0, 0.1, 0) = (0, 0.001, -0.05) is the row v = 50,
  // 2 px from (40, 52). A second pair on its line adds 0: RMS = 0.002 / sqrt 2.
  const StereoCalibration s = hand_pair();
  StereoPoints o;
  o.left = {{60, 50}, {70, 30}};
  o.right = {{40, 52}, {55, 30}};
  const EpipolarError e = epipolar_error(s, {o});
  CHECK(e.points == 2);
  CHECK(e.rms_eq16 == Approx(0.002 / std::sqrt(2.0)).epsilon(1e-9));
  CHECK(e.rms_line_distance_px == Approx(2.0 / std::sqrt(2.0)).epsilon(1e-9));
  o.right.pop_back();
  CHECK_THROWS_AS(epipolar_error(s, {o}), ConfigError);
}

TEST_CASE("eq. 19 on a hand-computed pair: the row difference after rectification", "[calib]") {
  // An already rectified pair: rectification only rescales rows by the new
  // focal length about the new principal point, so dy = 2 px becomes
  // 2 * P1(1,1) / 100 and dy = 0 stays 0.
  const StereoCalibration s = hand_pair();
  const Rectification rect = build_rectification(s, 0.0);
  StereoPoints o;
  o.left = {{60, 50}, {70, 30}};
  o.right = {{40, 52}, {55, 30}};
  const RowError e = rectified_row_error(s, rect, {o}, 2, 2);
  const double dy = 2.0 * rect.P1(1, 1) / 100.0;
  CHECK(e.points == 2);
  CHECK(e.rms_px == Approx(dy / std::sqrt(2.0)).epsilon(1e-6));
  // (60, 50) falls in cell (1, 1), (70, 30) in cell (1, 0).
  CHECK(e.cell_points == std::vector<std::size_t>{0, 1, 0, 1});
  CHECK(e.cell_rms_px[3] == Approx(dy).epsilon(1e-6));
  CHECK(e.cell_rms_px[1] == Approx(0.0).margin(1e-9));
  CHECK(std::isnan(e.cell_rms_px[0]));
}

TEST_CASE("circle grid: every centre of a rendered heated board within 0.2 px, both polarities", "[calib]") {
  for (bool warm : {true, false}) {
    sim::BoardOptions options;
    options.frames = 8;
    options.warm_circles = warm;
    options.seed = 11;
    const sim::BoardSimulator board(options, board_cameras());
    int checked = 0;
    double worst = 0.0;
    for (int frame = 0; frame < options.frames; ++frame) {
      for (int camera = 0; camera < 2; ++camera) {
        const auto truth = board.true_centres(camera, frame);
        if (truth.empty()) continue;
        const CircleGridDetection d = detect_circle_grid(board.render(camera, frame));
        if (!d.found) continue;
        CHECK(d.warm_circles == warm);
        REQUIRE(d.centres.size() == 44);
        for (std::size_t i = 0; i < truth.size(); ++i) worst = std::max(worst, cv::norm(d.centres[i] - truth[i]));
        ++checked;
      }
    }
    INFO("polarity warm = " << warm << ", worst centre error " << worst << " px over " << checked << " images");
    CHECK(checked >= 10);
    CHECK(worst < 0.2);
  }
}

TEST_CASE("select_spread: the middle view first, then the farthest from those chosen", "[calib]") {
  const std::vector<BoardView> views = {{0.5, 0.5, 0.3, 0.1}, {0.1, 0.1, 0.3, 0.1}, {0.52, 0.5, 0.3, 0.1},
                                        {0.9, 0.9, 0.3, 0.1}, {0.5, 0.5, 0.3, 0.6}};
  const auto chosen = select_spread(views, 3);
  REQUIRE(chosen.size() == 3);
  // The middle (mean 0.504, 0.5, 0.3, 0.2) is nearest view 0; from it view 3
  // is 0.8 away, view 1 0.8, view 4 0.5: the first of the farthest wins.
  CHECK(chosen[0] == 0);
  CHECK(chosen[1] == 1);
  CHECK(chosen[2] == 3);
  CHECK(select_spread(views, 10).size() == 5);
  CHECK(select_spread({}, 3).empty());
}

TEST_CASE("board_view: centre, size and skew of a square, fronto-parallel grid", "[calib]") {
  // A 2 x 3 pattern as a 100 x 200 px rectangle in a 400 x 400 image.
  const std::vector<cv::Point2d> centres = {{100, 100}, {200, 100}, {100, 200}, {200, 200}, {100, 300}, {200, 300}};
  const BoardView v = board_view(centres, cv::Size(2, 3), cv::Size(400, 400));
  CHECK(v.x == Approx(150.0 / 400));
  CHECK(v.y == Approx(0.5));
  CHECK(v.size == Approx(std::sqrt(100.0 * 200.0 / (400 * 400))));
  CHECK(v.skew == Approx(0.0).margin(1e-12));
}

TEST_CASE("stereo calibration of a short simulated board recording recovers the true pair", "[calib]") {
  sim::BoardOptions options;
  options.frames = 40;
  options.seed = 5;
  const sim::BoardSimulator board(options, board_cameras());
  StereoCalibrationOptions o;
  o.max_frames = 24;
  o.table4 = false;
  std::vector<TimestampNs> stamps(static_cast<std::size_t>(options.frames), 0);
  const auto observations = detect_boards(
      static_cast<std::size_t>(options.frames),
      [&](std::size_t i) { return std::make_pair(board.render(0, static_cast<int>(i)), board.render(1, static_cast<int>(i))); },
      stamps, o);
  const StereoCalibrationResult r = calibrate_stereo(observations, board.calibration().left.resolution, o);
  const CalibrationDifference d = compare_calibrations(r.result.calibration, board.calibration());
  INFO("fx " << d.fx_percent[0] << " % cy " << d.cy_percent[0] << " % baseline " << d.baseline_percent
             << " % rotation " << d.rotation_deg << " deg; dy " << r.result.held_out_rows.rms_px << " px");
  for (int c = 0; c < 2; ++c) {
    CHECK(std::abs(d.fx_percent[c]) < 0.5);
    CHECK(std::abs(d.fy_percent[c]) < 0.5);
    CHECK(std::abs(d.cx_percent[c]) < 0.5);
    CHECK(std::abs(d.cy_percent[c]) < 0.5);
  }
  CHECK(std::abs(d.baseline_percent) < 1.0);
  CHECK(d.rotation_deg < 0.1);
  CHECK(r.result.held_out_rows.rms_px < 0.1);
  CHECK(r.selected.size() == 24);
  CHECK(!r.held_out.empty());
}

TEST_CASE("stereo calibration refuses too few views and unknown lens models", "[calib]") {
  std::vector<BoardObservation> none(10);
  CHECK_THROWS_WITH(calibrate_stereo(none, cv::Size(640, 512), {}),
                    Catch::Contains("0 of 10 pairs show the whole grid in both cameras"));
  StereoCalibrationOptions o;
  o.distortion = "k7";
  CHECK_THROWS_WITH(calibrate_stereo(none, cv::Size(640, 512), o), Catch::Contains("unknown --distortion 'k7'"));
}

TEST_CASE("circle grid: found in 8-bit frames too, and not in a board-free image", "[calib]") {
  sim::BoardOptions options;
  options.frames = 3;
  options.seed = 2;
  const sim::BoardSimulator board(options, board_cameras());
  int found = 0;
  for (int frame = 0; frame < options.frames; ++frame) {
    const auto truth = board.true_centres(0, frame);
    if (truth.empty()) continue;
    // An 8-bit recording: the 16-bit frame stretched as a camera's own AGC would.
    cv::Mat raw = board.render(0, frame), image8;
    double lo = 0, hi = 0;
    cv::minMaxLoc(raw, &lo, &hi);
    raw.convertTo(image8, CV_8U, 255.0 / (hi - lo), -lo * 255.0 / (hi - lo));
    const CircleGridDetection d = detect_circle_grid(image8);
    if (!d.found) continue;
    ++found;
    double worst = 0;
    for (std::size_t i = 0; i < truth.size(); ++i) worst = std::max(worst, cv::norm(d.centres[i] - truth[i]));
    CHECK(worst < 0.3);  // 8 bits quantise the blurred edges a little more
  }
  CHECK(found >= 2);
  CHECK_FALSE(detect_circle_grid(cv::Mat(512, 640, CV_16UC1, cv::Scalar(22000))).found);
  CHECK_THROWS_AS(detect_circle_grid(cv::Mat(10, 10, CV_32FC1, cv::Scalar(0))), ConfigError);
}
