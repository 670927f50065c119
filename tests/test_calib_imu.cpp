// calib imu: Allan deviation (closed forms), the N/K fits, the defect check,
// the six-position equations (hand-computed and on the simulator), the
// simulator recordings' determinism, and bad inputs.

#include <catch2/catch.hpp>
#include <cmath>
#include <fstream>
#include <sstream>

#include "calib/allan.h"
#include "calib/imu_calibration.h"
#include "calib/imu_calibration_document.h"
#include "calib/imu_log.h"
#include "calib/six_position.h"
#include "core/error.h"
#include "datasets/sim/sim_imu_calibration.h"
#include "datasets/sim/sim_random.h"
#include "reports/allan_plot.h"
#include "tests/tests_support.h"

using namespace firebot;
using namespace firebot::calib;
using Catch::Matchers::Contains;

namespace {

std::vector<double> white_noise(std::size_t n, double density, double rate, std::uint64_t seed) {
  sim::Rng rng(seed);
  std::vector<double> y(n);
  for (double& v : y) v = density * std::sqrt(rate) * rng.normal();
  return y;
}

std::vector<double> random_walk(std::size_t n, double k, double rate, std::uint64_t seed) {
  sim::Rng rng(seed);
  std::vector<double> y(n);
  double b = 0.0;
  for (double& v : y) {
    v = b;
    b += k * std::sqrt(1.0 / rate) * rng.normal();
  }
  return y;
}

// σ at the curve point nearest to tau.
double adev_at(const AllanCurve& c, double tau) {
  std::size_t best = 0;
  for (std::size_t i = 0; i < c.tau.size(); ++i)
    if (std::abs(std::log(c.tau[i] / tau)) < std::abs(std::log(c.tau[best] / tau))) best = i;
  return c.adev[best];
}

std::string read_bytes(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

sim::ImuCalibSimOptions short_static(double duration_s, double rate_hz) {
  return sim::resolve_imu_calibration_options("calib-imu-static",
                                              Json{{"duration_s", duration_s}, {"rate_hz", rate_hz}});
}

std::array<ChannelNoise, 6> channel_noise(const std::vector<ImuSample>& samples, double rate) {
  std::array<ChannelNoise, 6> out;
  for (std::size_t c = 0; c < 6; ++c) {
    std::vector<double> y;
    for (const ImuSample& s : samples) y.push_back(c < 3 ? s.gyro[static_cast<int>(c)] : s.accel[static_cast<int>(c) - 3]);
    out[c].name = channel_names()[c];
    out[c].curve = allan_deviation(y, rate);
    out[c].fit = fit_noise(out[c].curve);
  }
  return out;
}

}  // namespace

TEST_CASE("Allan deviation of white noise follows N / sqrt(tau)", "[calib_imu]") {
  const double N = 1e-3, rate = 100.0;
  const AllanCurve c = allan_deviation(white_noise(200000, N, rate, 7), rate);
  for (double tau : {0.01, 0.1, 1.0, 2.0}) {
    INFO("tau " << tau);
    CHECK(adev_at(c, tau) == Approx(N / std::sqrt(tau)).epsilon(0.04));
  }
}

TEST_CASE("Allan deviation of a random walk follows K sqrt(tau / 3)", "[calib_imu]") {
  const double K = 1e-4, rate = 100.0;
  const AllanCurve c = allan_deviation(random_walk(200000, K, rate, 11), rate);
  for (double tau : {0.05, 0.2, 1.0}) {
    INFO("tau " << tau);
    CHECK(adev_at(c, tau) == Approx(K * std::sqrt(tau / 3.0)).epsilon(0.05));
  }
}

TEST_CASE("the -1/2 and +1/2 fits recover N and K and report their ranges", "[calib_imu]") {
  const double N = 1e-3, K = 1e-4, rate = 50.0;
  std::vector<double> y = white_noise(720000, N, rate, 3);
  const std::vector<double> walk = random_walk(y.size(), K, rate, 4);
  for (std::size_t i = 0; i < y.size(); ++i) y[i] += walk[i];
  const NoiseFit f = fit_noise(allan_deviation(y, rate));
  REQUIRE(f.white.found);
  REQUIRE(f.random_walk.found);
  CHECK(f.white.value == Approx(N).epsilon(0.03));
  CHECK(f.random_walk.value == Approx(K).epsilon(0.15));
  CHECK(f.white.tau_from < 1.0);
  CHECK(f.white.tau_to < f.random_walk.tau_from);
  CHECK(f.random_walk.tau_to > 100.0);
}

TEST_CASE("a log too short for the +1/2 slope gives no K, an upper bound and a note", "[calib_imu]") {
  const double N = 1e-3, K = 1e-6, rate = 100.0;  // the random walk would show after days
  std::vector<double> y = white_noise(60000, N, rate, 5);
  const std::vector<double> walk = random_walk(y.size(), K, rate, 6);
  for (std::size_t i = 0; i < y.size(); ++i) y[i] += walk[i];
  const NoiseFit f = fit_noise(allan_deviation(y, rate));
  CHECK(f.white.found);
  CHECK_FALSE(f.random_walk.found);
  CHECK(f.random_walk_bound > K);
  CHECK_THAT(f.note, Contains("too short"));
}

TEST_CASE("the defect check flags a defective axis of a simulated log and nothing without", "[calib_imu]") {
  sim::ImuCalibSimOptions o = short_static(2000.0, 50.0);
  CHECK(find_defects(channel_noise(sim::static_log_samples(o), 50.0), std::nullopt).empty());
  o.defect_axis = 2;  // accelerometer z, as the thesis's Mti-620
  const auto defects = find_defects(channel_noise(sim::static_log_samples(o), 50.0), std::nullopt);
  REQUIRE(defects.size() == 1);
  CHECK(defects[0].channel == 5);
  CHECK_THAT(defects[0].reason, Contains("accel_z") && Contains("noise density"));
}

TEST_CASE("the defect check compares with a datasheet", "[calib_imu]") {
  const sim::ImuCalibSimOptions o = short_static(500.0, 50.0);
  const auto channels = channel_noise(sim::static_log_samples(o), 50.0);
  const std::array<SensorSpec, 2> honest = {SensorSpec{1.07e-4, 0}, SensorSpec{4.38e-4, 0}};
  CHECK(find_defects(channels, honest).empty());
  const std::array<SensorSpec, 2> optimistic = {SensorSpec{1.07e-5, 0}, SensorSpec{4.38e-4, 0}};
  const auto defects = find_defects(channels, optimistic);
  REQUIRE(defects.size() == 3);  // every gyro axis is 10x its datasheet
  CHECK_THAT(defects[0].reason, Contains("datasheet"));
}

TEST_CASE("eqs. 22, 24, 26 on a hand-computed case", "[calib_imu]") {
  SensorPositions s;
  for (auto& se : s.se) se = {0.01, 0.01, 0.01};
  // Axis x up reads (10.3, 0.3, -0.1), down (-9.9, 0.1, 0.1), with g = 10:
  // b_x = (10.3 - 9.9) / 2 = 0.2; S_x = (10.3 + 9.9 - 20) / 20 = 0.01;
  // M(x, y) = (0.3 - 0.1) / 20 = 0.01; M(x, z) = (-0.1 - 0.1) / 20 = -0.01.
  s.mean[0] = {10.3, 0.3, -0.1};
  s.mean[1] = {-9.9, 0.1, 0.1};
  // y up (0, 9.5, 0), down (0, -10.5, 0): b_y = -0.5, S_y = (9.5 + 10.5 - 20) / 20 = 0.
  s.mean[2] = {0.0, 9.5, 0.0};
  s.mean[3] = {0.0, -10.5, 0.0};
  // z up (0.4, 0, 9.0), down (0, 0, -10.6): b_z = -0.8, S_z = -0.02, M(z, x) = 0.02.
  s.mean[4] = {0.4, 0.0, 9.0};
  s.mean[5] = {0.0, 0.0, -10.6};
  const ThesisSixPosition t = thesis_six_position(s, 10.0);
  CHECK(t.bias[0] == Approx(0.2));
  CHECK(t.bias[1] == Approx(-0.5));
  CHECK(t.bias[2] == Approx(-0.8));
  CHECK(t.scale[0] == Approx(0.01));
  CHECK(t.scale[1] == Approx(0.0).margin(1e-12));
  CHECK(t.scale[2] == Approx(-0.02));
  CHECK(t.misalignment(0, 1) == Approx(0.01));
  CHECK(t.misalignment(0, 2) == Approx(-0.01));
  CHECK(t.misalignment(2, 0) == Approx(0.02));
  CHECK(t.misalignment(1, 1) == 0.0);
  // Standard errors: sqrt(2) 0.01 / 2 and sqrt(2) 0.01 / 20.
  CHECK(t.bias_se[0] == Approx(0.01 * std::sqrt(2.0) / 2.0));
  CHECK(t.scale_se[0] == Approx(0.01 * std::sqrt(2.0) / 20.0));
}

TEST_CASE("least squares recovers T and b exactly from consistent readings, and eq. 26's M is eq. 20's transpose",
          "[calib_imu]") {
  const cv::Matx33d T(1.01, 0.002, -0.003, 0.004, 0.995, 0.001, -0.002, 0.005, 1.003);
  const cv::Vec3d b(0.05, -0.02, 0.03);
  const double g = 9.81;
  SensorPositions s;
  for (int k = 0; k < 6; ++k) {
    cv::Vec3d u;
    u[k / 2] = k % 2 == 0 ? 1.0 : -1.0;
    s.mean[static_cast<std::size_t>(k)] = T * (g * u) + b;
    s.se[static_cast<std::size_t>(k)] = {1e-4, 1e-4, 1e-4};
  }
  const LeastSquaresSixPosition ls = least_squares_six_position(s, g);
  const ThesisSixPosition th = thesis_six_position(s, g);
  for (int r = 0; r < 3; ++r) {
    CHECK(ls.bias[r] == Approx(b[r]).margin(1e-12));
    CHECK(th.bias[r] == Approx(b[r]).margin(1e-12));
    CHECK(th.scale[r] == Approx(T(r, r) - 1.0).margin(1e-12));
    for (int c = 0; c < 3; ++c) {
      CHECK(ls.T(r, c) == Approx(T(r, c)).margin(1e-12));
      if (r != c) CHECK(th.misalignment(c, r) == Approx(T(r, c)).margin(1e-12));
    }
  }
  CHECK(ls.residual_rms < 1e-12);
}

TEST_CASE("six-position on the simulator: scale within 1 %, bias within 5 % of truth", "[calib_imu]") {
  testing::TempDir dir("calib-imu-six");
  const Json overrides = {{"duration_s", 60.0},
                          {"rate_hz", 100.0},
                          {"accel_scale", {5e-3, -8e-3, 1.2e-2}},
                          {"accel_bias", {0.05, -0.04, 0.03}},
                          {"gyro_bias", {2e-3, -1.5e-3, 3e-3}}};
  const sim::ImuCalibSimOptions o = sim::resolve_imu_calibration_options("calib-six-position", overrides);
  sim::write_imu_calibration(o, dir.path());
  const Json truth = sim::imu_calibration_truth(o);
  std::vector<std::string> warnings;
  const double vertical = o.earth_rate_radps * std::sin(o.latitude_deg * M_PI / 180.0);
  const SixPositionResult r = six_position_from_folder(dir.path(), {}, o.gravity_mps2, vertical, warnings);
  CHECK(warnings.empty());
  const auto& pos = truth["positions"];
  const auto& names = sim::six_position_names();
  for (int i = 0; i < 3; ++i) {
    INFO("axis " << i);
    const double S = o.accel_scale[static_cast<std::size_t>(i)];
    CHECK(std::abs(r.thesis_accel.scale[i] - S) <= 0.01 * std::abs(S));
    CHECK(std::abs(r.least_squares_accel.T(i, i) - 1.0 - S) <= 0.01 * std::abs(S));
    // The bias the pair of eq. 22 / 23 saw: the mean over its two positions.
    auto pair_mean = [&](const char* key) {
      return 0.5 * (pos[names[2 * static_cast<std::size_t>(i)]][key][i].get<double>() +
                    pos[names[2 * static_cast<std::size_t>(i) + 1]][key][i].get<double>());
    };
    CHECK(r.thesis_accel.bias[i] == Approx(pair_mean("accel_bias_mean")).epsilon(0.05));
    CHECK(r.thesis_gyro.bias[i] == Approx(pair_mean("gyro_bias_mean")).epsilon(0.05));
    CHECK(r.least_squares_accel.bias[i] == Approx(truth["accel_bias_mean"][i].get<double>()).epsilon(0.05));
  }
  // 60 s per position: the Earth-rate gyro scale is hopeless and said so.
  CHECK_FALSE(r.gyro_scale_determinable);
}

TEST_CASE("the simulator's IMU recordings are deterministic", "[calib_imu]") {
  testing::TempDir a("calib-imu-a"), b("calib-imu-b"), c("calib-imu-c");
  const Json small = {{"duration_s", 20.0}, {"rate_hz", 100.0}, {"defect_axis", 1}};
  const auto o = sim::resolve_imu_calibration_options("calib-imu-static", small);
  sim::write_imu_calibration(o, a.path());
  sim::write_imu_calibration(o, b.path());
  Json other = small;
  other["seed"] = 2;
  sim::write_imu_calibration(sim::resolve_imu_calibration_options("calib-imu-static", other), c.path());
  const auto csv = [](const testing::TempDir& d) { return read_bytes(d.path() / "mav0" / "imu0" / "data.csv"); };
  CHECK(csv(a) == csv(b));
  CHECK(read_bytes(a.path() / "truth.json") == read_bytes(b.path() / "truth.json"));
  CHECK(csv(a) != csv(c));
  CHECK(read_imu_log(a.path()).size() == 2001);

  const auto six = sim::resolve_imu_calibration_options("calib-six-position", Json{{"duration_s", 5.0}});
  sim::write_imu_calibration(six, a.path() / "six1");
  sim::write_imu_calibration(six, b.path() / "six2");
  for (const auto& name : sim::six_position_names())
    CHECK(read_bytes(a.path() / "six1" / name / "mav0" / "imu0" / "data.csv") ==
          read_bytes(b.path() / "six2" / name / "mav0" / "imu0" / "data.csv"));
}

TEST_CASE("simulator options are checked", "[calib_imu]") {
  CHECK_THROWS_WITH(sim::resolve_imu_calibration_options("calib-imu-static", Json{{"duraton_s", 1.0}}),
                    Contains("duration_s"));
  CHECK_THROWS_AS(sim::resolve_imu_calibration_options("calib-imu-static", Json{{"rate_hz", -5.0}}), ConfigError);
  // Six-position keys are not static-log keys.
  CHECK_THROWS_AS(sim::resolve_imu_calibration_options("calib-imu-static", Json{{"latitude_deg", 10.0}}), ConfigError);
}

TEST_CASE("calib imu refuses bad inputs with the file and the problem", "[calib_imu]") {
  testing::TempDir dir("calib-imu-bad");
  // Too short: 50 s.
  sim::write_imu_calibration(short_static(50.0, 100.0), dir.path() / "short");
  ImuCalibrationOptions o;
  o.static_log = dir.path() / "short";
  CHECK_THROWS_WITH(calibrate_imu(o), Contains("data.csv") && Contains("50.0 s long") && Contains("at least 100 s"));
  // No IMU in the folder.
  std::filesystem::create_directories(dir.path() / "empty");
  o.static_log = dir.path() / "empty";
  CHECK_THROWS_WITH(calibrate_imu(o), Contains("no IMU"));
  // Missing file.
  o.static_log = dir.path() / "nonexistent.csv";
  CHECK_THROWS_AS(calibrate_imu(o), DataError);
  // Non-monotonic stamps.
  testing::write_text(dir.path() / "back.csv", "#t\n1000,0,0,0,0,0,9.8\n3000,0,0,0,0,0,9.8\n2000,0,0,0,0,0,9.8\n");
  CHECK_THROWS_WITH(read_imu_log(dir.path() / "back.csv"), Contains("back.csv:4") && Contains("not after"));
  // Malformed line.
  testing::write_text(dir.path() / "bad.csv", "1000,0,0,0,0,0,9.8\n2000,0,zero,0,0,0,9.8\n");
  CHECK_THROWS_WITH(read_imu_log(dir.path() / "bad.csv"), Contains("bad.csv:2") && Contains("7 numbers"));
  // NaN lines are skipped with a warning naming the file and line.
  testing::write_text(dir.path() / "nan.csv", "1000,0,0,0,0,0,9.8\n2000,0,nan,0,0,0,9.8\n3000,0,0,0,0,0,9.8\n");
  const ImuLog log = read_imu_log(dir.path() / "nan.csv");
  CHECK(log.size() == 2);
  REQUIRE(log.warnings.size() == 1);
  CHECK_THAT(log.warnings[0], Contains("nan.csv:2") && Contains("NaN"));
}

TEST_CASE("a six-position folder missing a position is refused, naming it", "[calib_imu]") {
  testing::TempDir dir("calib-imu-six-missing");
  sim::write_imu_calibration(sim::resolve_imu_calibration_options("calib-six-position", Json{{"duration_s", 5.0}}),
                             dir.path());
  std::filesystem::remove_all(dir.path() / "y_down");
  std::vector<std::string> warnings;
  CHECK_THROWS_WITH(six_position_from_folder(dir.path(), {}, 9.81, 5.7e-5, warnings),
                    Contains("y_down") && Contains("no position"));
}

TEST_CASE("a tilted box: eq. 22's bias stays, the least-squares bias moves, and the output says so", "[calib_imu]") {
  testing::TempDir dir("calib-imu-tilt");
  const Json overrides = {{"duration_s", 60.0},
                          {"rate_hz", 100.0},
                          {"placement_error_deg", 0.5},
                          {"accel_bias", {0.05, -0.04, 0.03}}};
  const sim::ImuCalibSimOptions o = sim::resolve_imu_calibration_options("calib-six-position", overrides);
  sim::write_imu_calibration(o, dir.path());
  const Json truth = sim::imu_calibration_truth(o);
  std::vector<std::string> warnings;
  const SixPositionResult r = six_position_from_folder(dir.path(), {}, o.gravity_mps2, 5.7e-5, warnings);
  double worst_ls = 0.0;
  for (int i = 0; i < 3; ++i) {
    const double b = truth["accel_bias_mean"][i].get<double>();
    CHECK(r.thesis_accel.bias[i] == Approx(b).epsilon(0.05));
    worst_ls = std::max(worst_ls, std::abs(r.least_squares_accel.bias[i] - b) / std::abs(b));
  }
  CHECK(worst_ls > 0.05);  // why eq. 22 is the reported bias
  bool said = false;
  for (const auto& n : r.notes) said = said || n.find("tilt of ~") != std::string::npos;
  CHECK(said);
}

TEST_CASE("calibrate_imu end to end: JSON, Markdown and the Allan plot hold what was computed", "[calib_imu]") {
  testing::TempDir dir("calib-imu-doc");
  sim::write_imu_calibration(short_static(600.0, 50.0), dir.path() / "static");
  sim::write_imu_calibration(
      sim::resolve_imu_calibration_options("calib-six-position", Json{{"duration_s", 10.0}, {"rate_hz", 50.0}}),
      dir.path() / "six");
  ImuCalibrationOptions o;
  o.static_log = dir.path() / "static";
  o.six_position_dir = dir.path() / "six";
  const ImuCalibrationResult r = calibrate_imu(o);
  CHECK(r.samples == 30001);
  CHECK(r.rate_hz == Approx(50.0));
  CHECK(r.model.gyroscope_noise_density == Approx(1.07e-4).epsilon(0.05));
  CHECK(r.model.accelerometer_noise_density == Approx(4.38e-4).epsilon(0.05));
  const Json j = to_json(r);
  REQUIRE(j["axes"].size() == 6);
  CHECK(j["axes"][3]["noise_density"]["value"].get<double>() == r.channels[3].fit.white.value);
  CHECK(j["six_position"]["result"]["accel_bias"][0].get<double>() == r.six_position->thesis_accel.bias[0]);
  const std::string md = to_markdown(r);
  CHECK_THAT(md, Contains("accel_z") && Contains("Six-position") && Contains("not determinable"));
  const std::string svg = report::allan_plot_svg(r);
  CHECK(svg.rfind("<svg", 0) == 0);
  CHECK(svg.find("</svg>") != std::string::npos);
  std::size_t curves = 0;
  for (std::size_t at = svg.find("<polyline"); at != std::string::npos; at = svg.find("<polyline", at + 1)) ++curves;
  CHECK(curves >= 12);  // six curves and their -1/2 lines
}
