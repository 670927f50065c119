// Tests of the simulator's microbolometer effects (datasets/sim/sim_sensor.h
// and the detector pass of simulator.cpp): the time constant's smear, the
// non-uniformity drift and its reset at FFCs, the right camera's gain, dead
// pixels, each on a constructed case or by switching the one effect off.

#include <catch2/catch.hpp>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "datasets/sim/sim_sensor.h"
#include "datasets/sim/simulator.h"

using namespace firebot;
using namespace firebot::sim;

namespace {

SimOptions tiny_with(Json overrides) {
  overrides["seed"] = 5;
  return resolve_options("tiny", overrides);
}

// Mean x of the horizontal gradient's magnitude in a row (where an edge is).
double edge_centroid(const cv::Mat& img, int row) {
  double sum = 0, weighted = 0;
  for (int x = 1; x < img.cols; ++x) {
    const double g = std::abs(img.at<float>(row, x) - img.at<float>(row, x - 1));
    sum += g;
    weighted += g * (x - 0.5);
  }
  return weighted / sum;
}

cv::Mat as_float(const cv::Mat& img16) {
  cv::Mat f;
  img16.convertTo(f, CV_32F);
  return f;
}

}  // namespace

TEST_CASE("sim sensor: exponential taps by hand", "[sim_sensor]") {
  // Two taps over 5 time constants (tau = 1): the intervals [0, m] and
  // [m, 5] of equal probability, m = -ln(1 - (1 - e^-5) / 2) = 0.686432,
  // each tap at the kernel's mean over its interval:
  // 1 + (a e^-a - b e^-b) / (e^-a - e^-b) = 0.304255 and 1.627908.
  const MotionTaps taps = exponential_taps(2, 5.0);
  REQUIRE(taps.fraction.size() == 2);
  CHECK(taps.fraction[0] * 5.0 == Approx(0.304255).epsilon(1e-5));
  CHECK(taps.fraction[1] * 5.0 == Approx(1.627908).epsilon(1e-5));
  CHECK(taps.weight[0] == Approx(0.5));
  CHECK(taps.weight[1] == Approx(0.5));
  // Any number of taps: their mean is the kernel's mean lag, 0.966 tau when cut at 5.
  for (int count : {2, 3, 8}) {
    const MotionTaps some = exponential_taps(count, 5.0);
    double mean = 0;
    for (float f : some.fraction) mean += 5.0 * f / count;
    CHECK(mean == Approx(1.0 - 5.0 * std::exp(-5.0) / (1.0 - std::exp(-5.0))).epsilon(1e-5));
  }
}

TEST_CASE("sim sensor: a moving edge smears by speed x time constant", "[sim_sensor]") {
  // A vertical step edge at x = 60 and a uniform motion: what each pixel saw
  // over the last 5 time constants is 20 px to the right now, i.e. the image
  // moves at v = 4 px per time constant. The first-order response lags by
  // one time constant on average (0.966 of it with the kernel cut at 5):
  // the edge's centroid moves by v * tau = 4 px, towards where it came from.
  cv::Mat img(32, 128, CV_32F, cv::Scalar(100.0f));
  img.colRange(60, 128).setTo(300.0f);
  cv::Mat grid(32 / 8 + 1, 128 / 8 + 1, CV_32FC2, cv::Scalar(20.0f, 0.0f));
  const SmearSettings settings = smear_settings(8, 8, 5.0, 0.3f, 1.0f);
  cv::Mat out(img.size(), CV_32F, cv::Scalar(0)), padded;
  pad_for_smear(img, padded);
  smear_rows(padded, grid, settings, out, 0, 16);
  smear_rows(padded, grid, settings, out, 16, 32);
  const double shift = edge_centroid(img, 16) - edge_centroid(out, 16);
  CHECK(shift == Approx(4.0 * 0.966).epsilon(0.1));
  // Flat regions stay flat, the levels are kept on both sides.
  CHECK(out.at<float>(16, 5) == Approx(100.0f));
  CHECK(out.at<float>(16, 120) == Approx(300.0f));
  // A field below the resolved motion leaves the image as it was.
  cv::Mat still(grid.size(), CV_32FC2, cv::Scalar(0.1f, 0.1f));
  smear_rows(padded, still, settings, out, 0, 16);
  CHECK(cv::countNonZero(out.rowRange(0, 16) != img.rowRange(0, 16)) == 0);
}

TEST_CASE("sim sensor: the garage drive's turns smear the image as the rotation says", "[sim_sensor]") {
  // The frame of the cold drive (first 40 s) where the robot turns fastest
  // about the camera's vertical axis: the image moves horizontally at
  // fx * omega_y, and the smear shifts it by that times the time constant.
  Json overrides{{"frames", 800}, {"temporal_noise_counts", 0.0}, {"vibration_deg", 0.0}};
  const Simulator smeared(resolve_options("garage-cold", overrides));
  overrides["thermal_time_constant_ms"] = 0.0;
  const Simulator sharp(resolve_options("garage-cold", overrides));
  int turn = 0;
  double fastest = 0;
  for (int i = 0; i < 800; ++i) {
    const double w = std::abs(smeared.trajectory().state(smeared.frame_time_s(i)).omega_c[1]);
    if (w > fastest) {
      fastest = w;
      turn = i;
    }
  }
  REQUIRE(fastest > 0.15);  // rad/s: the drive has real turns
  const double expected_px = smeared.options().fx * fastest * smeared.options().thermal_time_constant_ms * 1e-3;
  const cv::Mat a = as_float(sharp.render(0, turn)), b = as_float(smeared.render(0, turn));
  // The upper half (walls, ceiling: far, so rotation dominates the motion).
  // To first order the smeared image is the sharp one moved by the mean
  // displacement m: b - a = m . grad a, solved by least squares (the mean,
  // not the peak of the one-sided kernel, is what the time constant sets).
  const cv::Rect upper(40, 40, a.cols - 80, a.rows / 2 - 40);
  cv::Mat sa, sb, gx, gy;
  cv::GaussianBlur(a, sa, cv::Size(0, 0), 1.0);
  cv::GaussianBlur(b, sb, cv::Size(0, 0), 1.0);
  cv::Sobel(sa, gx, CV_32F, 1, 0, 3, 1.0 / 8.0);
  cv::Sobel(sa, gy, CV_32F, 0, 1, 3, 1.0 / 8.0);
  const cv::Mat diff = sb(upper) - sa(upper);
  const cv::Mat X = gx(upper), Y = gy(upper);
  const double xx = X.dot(X), xy = X.dot(Y), yy = Y.dot(Y), xd = X.dot(diff), yd = Y.dot(diff);
  const double det = xx * yy - xy * xy;
  const double mx = (yy * xd - xy * yd) / det, my = (xx * yd - xy * xd) / det;
  INFO("turn frame " << turn << ", omega_y " << fastest << " rad/s, expected " << expected_px << " px, got " << mx
                     << ", " << my);
  CHECK(std::abs(std::abs(mx) - expected_px) < 0.25 * expected_px);
  CHECK(std::abs(my) < 0.25 * expected_px);
}

TEST_CASE("sim sensor: the non-uniformity drifts between FFCs and resets at each", "[sim_sensor]") {
  // A fast drift (100 counts per second), noise and FFC jumps off: the
  // difference between the drifting and the drift-free detector is the drift.
  Json overrides{{"frames", 80}, {"temporal_noise_counts", 0.0}, {"ffc_offset_jump_counts", 0.0},
                 {"nuc_pixel_drift_counts_per_min", 6000.0}, {"nuc_column_drift_counts_per_min", 0.0}};
  const Simulator drifting(tiny_with(overrides));
  overrides["nuc_pixel_drift_counts_per_min"] = 0.0;
  const Simulator steady(tiny_with(overrides));
  auto drift_std = [&](int frame) {
    cv::Mat diff = as_float(drifting.render(0, frame)) - as_float(steady.render(0, frame));
    cv::Scalar mean, std;
    cv::meanStdDev(diff, mean, std);
    return std[0];
  };
  int checked = 0;
  for (const FfcEvent& e : drifting.ffc_events()) {
    if (e.camera != 0 || e.first_frame < 2 || e.first_frame + e.frame_count >= 79) continue;
    const int before = e.first_frame - 1, after = e.first_frame + e.frame_count;
    double since = drifting.frame_time_s(before);  // time since the previous FFC ended
    for (const FfcEvent& p : drifting.ffc_events())
      if (p.camera == 0 && p.t_start_s + p.duration_s <= drifting.frame_time_s(before))
        since = drifting.frame_time_s(before) - (p.t_start_s + p.duration_s);
    const double after_since = drifting.frame_time_s(after) - (e.t_start_s + e.duration_s);
    INFO("FFC at " << e.t_start_s << " s: drift " << since << " s before, " << after_since << " s after");
    CHECK(drift_std(before) == Approx(100.0 * since).epsilon(0.1));
    CHECK(drift_std(after) < 100.0 * after_since + 3.0);  // + the 14-bit rounding
    CHECK(drift_std(after) < 0.3 * drift_std(before));
    ++checked;
  }
  CHECK(checked >= 1);
}

TEST_CASE("sim sensor: the right camera differs by the configured gain", "[sim_sensor]") {
  Json overrides{{"frames", 4}, {"right_gain", 1.0}, {"right_offset_counts", 0.0}, {"vignetting_counts", 0.0},
                 {"right_vignetting_counts", 0.0}, {"fpn_row_counts", 0.0}, {"fpn_col_counts", 0.0}};
  const Simulator same(tiny_with(overrides));
  overrides["right_gain"] = 1.1;
  overrides["right_offset_counts"] = 200.0;
  const Simulator other(tiny_with(overrides));
  const cv::Mat a = as_float(same.render(1, 2)), b = as_float(other.render(1, 2));
  // b - a = 0.1 (signal - 15 degC level) + 200: fit the line over all pixels
  // but the dead ones (the same constant in both).
  const double reference = same.options().counts_at_15c;
  double sxx = 0, sxy = 0, sx = 0, sy = 0, n = 0;
  for (int y = 0; y < a.rows; ++y)
    for (int x = 0; x < a.cols; ++x) {
      const double s = a.at<float>(y, x) - reference, d = b.at<float>(y, x) - a.at<float>(y, x);
      if (d == 0) continue;
      sxx += s * s, sxy += s * d, sx += s, sy += d, n += 1;
    }
  const double slope = (n * sxy - sx * sy) / (n * sxx - sx * sx), intercept = (sy - slope * sx) / n;
  CHECK(slope == Approx(0.1).margin(0.01));
  CHECK(intercept == Approx(200.0).margin(15.0));
  // The left camera is not touched.
  CHECK(cv::countNonZero(same.render(0, 2) != other.render(0, 2)) == 0);
}

TEST_CASE("sim sensor: correlated noise has the configured std and a Gaussian autocorrelation", "[sim_sensor]") {
  // Without the white noise, the difference of a frame with and without the
  // option is the correlated field (plus the 14-bit rounding, 1.15 counts
  // std). Gaussian-filtered white noise of filter sigma s correlates as
  // exp(-d^2 / (4 s^2)): at s = 1.5 px, 0.895 at 1 px and 0.169 at 4 px.
  Json overrides{{"frames", 3}, {"temporal_noise_counts", 0.0}};
  const Simulator plain(tiny_with(overrides));
  overrides["correlated_noise_counts"] = 40.0;
  overrides["correlated_noise_px"] = 1.5;
  const Simulator noisy(tiny_with(overrides));
  const cv::Mat d = as_float(noisy.render(0, 1)) - as_float(plain.render(0, 1));
  cv::Scalar mean, std;
  cv::meanStdDev(d, mean, std);
  CHECK(std::abs(mean[0]) < 2.0);
  CHECK(std[0] == Approx(40.0).epsilon(0.1));
  auto correlation_at = [&d, &mean](int lag) {
    double sxy = 0, sxx = 0;
    for (int y = 0; y < d.rows; ++y)
      for (int x = 0; x + lag < d.cols; ++x) {
        const double a = d.at<float>(y, x) - mean[0], b = d.at<float>(y, x + lag) - mean[0];
        sxy += a * b;
        sxx += a * a;
      }
    return sxy / sxx;
  };
  CHECK(correlation_at(1) == Approx(0.895).margin(0.03));
  CHECK(correlation_at(4) == Approx(0.169).margin(0.05));
  // New noise every frame, the other camera its own.
  const cv::Mat next = as_float(noisy.render(0, 2)) - as_float(plain.render(0, 2));
  const cv::Mat right = as_float(noisy.render(1, 1)) - as_float(plain.render(1, 1));
  CHECK(cv::norm(next - d) > 0.5 * cv::norm(d));
  CHECK(cv::norm(right - d) > 0.5 * cv::norm(d));
}

TEST_CASE("sim sensor: dead pixels stay dead in every frame", "[sim_sensor]") {
  const Simulator sim(tiny_with(Json{{"frames", 20}, {"dead_pixels", 12}}));
  for (int cam = 0; cam < 2; ++cam) {
    REQUIRE(sim.dead_pixels(cam).size() == 12);
    const cv::Mat first = sim.render(cam, 0), later = sim.render(cam, 15);
    for (const Simulator::DeadPixel& d : sim.dead_pixels(cam)) {
      CHECK(first.ptr<std::uint16_t>()[d.index] == d.value);
      CHECK(later.ptr<std::uint16_t>()[d.index] == d.value);
    }
  }
  CHECK(sim.dead_pixels(0)[0].index != sim.dead_pixels(1)[0].index);
  CHECK_THROWS_WITH(tiny_with(Json{{"dead_pixels", 5000}}), Catch::Contains("dead_pixels"));
}

TEST_CASE("sim sensor: every effect on, any thread count gives the same bytes", "[sim_sensor]") {
  // Smear (a turning frame of the cold drive), drifts, gains, dead pixels all at their defaults.
  Json overrides{{"frames", 800}, {"threads", 1}, {"correlated_noise_counts", 20.0}};
  const Simulator one(resolve_options("garage-cold", overrides));
  overrides["threads"] = 2;
  const Simulator two(resolve_options("garage-cold", overrides));
  REQUIRE(one.options().thermal_time_constant_ms > 0);
  REQUIRE(one.options().nuc_pixel_drift_counts_per_min > 0);
  REQUIRE(one.options().dead_pixels > 0);
  REQUIRE(one.options().right_gain != 1.0);
  for (int frame : {0, 709})
    for (int cam = 0; cam < 2; ++cam) CHECK(cv::countNonZero(one.render(cam, frame) != two.render(cam, frame)) == 0);
}
