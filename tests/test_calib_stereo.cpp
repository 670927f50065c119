// Tests of calib/: the thesis's calibration quality numbers (eqs. 16-19) on
// hand-made cases, circle-grid detection on rendered heated boards, and the
// stereo calibration end to end on a short simulated board recording.

#include <catch2/catch.hpp>

#include <cmath>
#include <opencv2/calib3d.hpp>

#include "calib/circle_grid.h"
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
