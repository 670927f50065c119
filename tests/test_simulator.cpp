// Tests of the garage simulator (datasets/sim/): geometry through the written
// calibration, IMU integration and noise, radiometry, FFC, determinism, and
// option errors. Everything runs on the tiny preset or a few frames.

#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <map>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "core/calibration.h"
#include "core/camera_models.h"
#include "core/error.h"
#include "core/thermal.h"
#include "datasets/asl_dataset.h"
#include "datasets/sim/sim_random.h"
#include "datasets/sim/simulator.h"
#include "tests/tests_support.h"

using namespace firebot;
using namespace firebot::sim;
namespace fs = std::filesystem;

namespace {

std::string file_bytes(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Every file under root, relative path -> bytes.
std::map<std::string, std::string> tree(const fs::path& root) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(root))
    if (e.is_regular_file()) files[fs::relative(e.path(), root).string()] = file_bytes(e.path());
  return files;
}

SimOptions tiny(int frames, std::uint64_t seed = 3) {
  return resolve_options("tiny", Json{{"frames", frames}, {"seed", static_cast<long long>(seed)}});
}

cv::Matx33d exp_so3(const cv::Vec3d& w) {
  cv::Matx33d R;
  cv::Rodrigues(w, R);
  return R;
}

// Four neighbouring pixels of a random place in a random frame of the left camera.
struct RandomQuad {
  double t_s;
  cv::Matx33d R;  // camera -> world
  cv::Vec3d C;
  cv::Vec2d rays[4];  // undistorted normalised rays
  cv::Vec3d dirs[4];  // the same in the world
};

RandomQuad random_quad(const Simulator& sim, Rng& rng) {
  RandomQuad q;
  q.t_s = sim.frame_time_s(static_cast<int>(rng.uniform(0, sim.frame_count() - 1)));
  sim.camera_pose(0, q.t_s, q.R, q.C);
  const double u = rng.uniform(0, 630), v = rng.uniform(0, 510);
  for (int k = 0; k < 4; ++k) {
    q.rays[k] = sim.undistort(0, u + k, v);
    q.dirs[k] = q.R * cv::Vec3d(q.rays[k][0], q.rays[k][1], 1.0);
  }
  return q;
}

double rotation_angle_deg(const cv::Matx33d& R) {
  const double c = std::clamp((cv::trace(R) - 1.0) / 2.0, -1.0, 1.0);
  return std::acos(c) * 180.0 / M_PI;
}

// Welch-averaged, radially averaged power spectrum of a surface's
// temperature: Hann-windowed N x N patches sampled every `step` metres from
// the given corners. Returns the largest ratio of an annulus's mean power to
// a power-law fit (a line in log-log) through the annuli from radius 2 to
// fit_to (N = 64 samples a patch): a lattice (blocks, beams, cells of value noise) puts its power
// into a few radii and shows as a peak there; fractal texture follows the
// line within the estimate's scatter. `slope` gets the fit's exponent;
// *patch_index is set to the patch being read before `field` is called.
double spectral_peak_ratio(const std::function<double(double, double)>& field,
                           const std::vector<cv::Point2d>& corners, double step, double& slope,
                           std::size_t* patch_index, int fit_to) {
  constexpr int N = 64;
  constexpr int kRadii = N / 2;
  std::vector<double> power(kRadii, 0.0);
  std::vector<int> bins(kRadii, 0);
  for (std::size_t p = 0; p < corners.size(); ++p) {
    *patch_index = p;
    const cv::Point2d& corner = corners[p];
    cv::Mat patch(N, N, CV_64F);
    double mean = 0.0;
    for (int j = 0; j < N; ++j)
      for (int i = 0; i < N; ++i) mean += patch.at<double>(j, i) = field(corner.x + i * step, corner.y + j * step);
    mean /= N * N;
    for (int j = 0; j < N; ++j)
      for (int i = 0; i < N; ++i) {
        const double w = (0.5 - 0.5 * std::cos(2 * M_PI * i / N)) * (0.5 - 0.5 * std::cos(2 * M_PI * j / N));
        patch.at<double>(j, i) = (patch.at<double>(j, i) - mean) * w;
      }
    cv::Mat spectrum;
    cv::dft(patch, spectrum, cv::DFT_COMPLEX_OUTPUT);
    for (int j = 0; j < N; ++j)
      for (int i = 0; i < N; ++i) {
        const int fx = i <= N / 2 ? i : i - N, fy = j <= N / 2 ? j : j - N;
        const int r = static_cast<int>(std::lround(std::hypot(fx, fy)));
        if (r < 1 || r >= kRadii) continue;
        const cv::Vec2d c = spectrum.at<cv::Vec2d>(j, i);
        power[static_cast<std::size_t>(r)] += c[0] * c[0] + c[1] * c[1];
        ++bins[static_cast<std::size_t>(r)];
      }
  }
  // Least squares of log power against log radius.
  const int r0 = 2, r1 = fit_to;
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  const int n = r1 - r0 + 1;
  for (int r = r0; r <= r1; ++r) {
    const double x = std::log(r), y = std::log(power[r] / bins[r]);
    sx += x;
    sy += y;
    sxx += x * x;
    sxy += x * y;
  }
  slope = (n * sxy - sx * sy) / (n * sxx - sx * sx);
  const double intercept = (sy - slope * sx) / n;
  double worst = 0.0;
  if (std::getenv("FIREBOT_DEBUG_SPECTRUM"))
    for (int r = r0; r <= r1; ++r)
      std::fprintf(stderr, "r %d power %.3g fit %.3g\n", r, power[r] / bins[r], std::exp(intercept + slope * std::log(r)));
  for (int r = r0; r <= r1; ++r)
    worst = std::max(worst, power[r] / bins[r] / std::exp(intercept + slope * std::log(r)));
  return worst;
}

}  // namespace

TEST_CASE("simulator value noise and samplers are deterministic and bounded", "[simulator]") {
  for (int i = 0; i < 1000; ++i) {
    const double v = value_noise(i * 0.37, i * 0.11, 5);
    REQUIRE(v >= -1.0);
    REQUIRE(v <= 1.0);
    REQUIRE(v == value_noise(i * 0.37, i * 0.11, 5));
  }
  // Continuous (smooth interpolation between lattice values) and not constant.
  CHECK(std::abs(value_noise(2.5, 3.25, 9) - value_noise(2.5 + 1e-7, 3.25, 9)) < 1e-5);
  CHECK(value_noise(2.0, 3.0, 9) != value_noise(3.0, 3.0, 9));
  Rng a(4), b(4);
  double sum = 0, sum2 = 0;
  for (int i = 0; i < 20000; ++i) {
    const double x = a.normal();
    REQUIRE(x == b.normal());
    sum += x;
    sum2 += x * x;
  }
  CHECK(std::abs(sum / 20000) < 0.03);
  CHECK(std::sqrt(sum2 / 20000) == Approx(1.0).epsilon(0.03));
}

TEST_CASE("simulator textures: room surfaces have no periodic peak in their spectrum", "[simulator]") {
  // The surface temperature (texture map and per-pixel detail) of the floor,
  // the ceiling and the walls, sampled on the texture maps' 2.5 cm grid,
  // away from rims. Bound 2: a Welch estimate of 16 patches scatters by
  // ~10-30 % per annulus. A replica of the former textures gave 6.4 on the
  // walls (0.4 x 0.2 m blocks with mortar seams on value noise), 9.9 for
  // their value noise alone (its 9 cm cells make a bump at that
  // wavelength) and 7.6 on the ceiling (beams every 2.5 m).
  const Scene scene(resolve_options("garage-cold", Json{{"frames", 1}}));
  struct Surface {
    const char* name;
    Material material;
    std::vector<int> faces;             // of the patches
    std::vector<cv::Point2d> corners;  // (u, v) of the patches
  };
  Surface walls{"walls", Material::Wall, {}, {}}, floor{"floor", Material::Concrete, {}, {}},
      ceiling{"ceiling", Material::Ceiling, {}, {}};
  for (int k = 0; k < 16; ++k) {
    walls.faces.push_back(2 + k % 4);  // x = 0, x = L, y = 0, y = W; u offset by 40 on x = L and y = W
    walls.corners.push_back({0.5 + 0.8 * k + 40.0 * (k % 2), 0.7});
    floor.faces.push_back(0);
    floor.corners.push_back({0.5 + 1.1 * k, 0.5 + 0.8 * k});
    ceiling.faces.push_back(1);
    ceiling.corners.push_back({0.5 + 1.1 * k, 12.5 - 0.7 * k});
  }
  for (const Surface& s : {walls, floor, ceiling}) {
    std::size_t patch = 0;
    // One field per patch: spectral_peak_ratio() reads the patches in order.
    auto field = [&](double u, double v) {
      Hit h;
      h.valid = true;
      h.face = s.faces[patch];
      h.material = s.material;
      h.u = u;
      h.v = v;
      h.edge_distance = 1.0;
      return scene.surface_temperature(h, 0.0);
    };
    double slope = 0.0;
    const double ratio = spectral_peak_ratio(field, s.corners, 0.025, slope, &patch, 16);
    INFO(s.name << ": peak ratio " << ratio << ", power-law slope " << slope);
    CHECK(ratio < 2.0);
    // Natural surfaces: radially averaged power falling about as f^-3 (a
    // Brownian surface; f^-2 along a line through it).
    CHECK(slope < -2.0);
    CHECK(slope > -4.5);
  }
}

TEST_CASE("simulator geometry: rendered surface points project through the written calibration", "[simulator]") {
  testing::TempDir dir("sim-geometry");
  const Simulator sim(tiny(2));
  sim.write(dir.path());
  const CameraModel left = read_euroc_camera(dir.path() / "mav0/cam0/sensor.yaml");
  const CameraModel right = read_euroc_camera(dir.path() / "mav0/cam1/sensor.yaml");
  const StereoCalibration stereo = stereo_from_euroc(left, right);
  const Rectification rect = build_rectification(stereo, 0.0);

  cv::Matx33d R_wc;
  cv::Vec3d C;
  sim.camera_pose(0, sim.frame_time_s(1), R_wc, C);
  int checked = 0;
  double worst_reprojection = 0, worst_disparity = 0;
  for (int y = 20; y < 256; y += 40)
    for (int x = 20; x < 320; x += 40) {
      const Hit h = sim.hit(0, 1, x, y);
      REQUIRE(h.valid);
      // The hit in the left camera frame: its z is the rendered depth.
      const cv::Vec3d X = R_wc.t() * (h.point - C);
      REQUIRE(X[2] == Approx(h.depth).epsilon(1e-9));
      // Through core/camera_models, which the simulator's own closed form must match.
      std::vector<cv::Point2d> projected = project_points(left, {{X[0], X[1], X[2]}});
      worst_reprojection = std::max(worst_reprojection, cv::norm(projected[0] - cv::Point2d(x, y)));
      // Into the right camera, and the right renderer sees the same point there.
      const cv::Vec3d Xr = stereo.R * X + stereo.T;
      projected = project_points(right, {{Xr[0], Xr[1], Xr[2]}});
      const cv::Point2d pr = projected[0];
      if (pr.x < 1 || pr.y < 1 || pr.x > 318 || pr.y > 254) continue;
      const Hit hr = sim.hit(1, 1, pr.x, pr.y);
      REQUIRE(hr.valid);
      CHECK(cv::norm(hr.point - h.point) < 1e-6 * std::max(1.0, h.depth));
      // Rectified disparity = f B / Z (Z in the rectified left frame).
      const std::vector<cv::Point2d> rl = undistort_points(
          left, {{static_cast<double>(x), static_cast<double>(y)}}, rect.R1, rect.P1);
      const std::vector<cv::Point2d> rr = undistort_points(right, {pr}, rect.R2, rect.P2);
      const double Z = (rect.R1 * X)[2];
      const double expected = rect.P1(0, 0) * rect.baseline / Z;
      worst_disparity = std::max(worst_disparity, std::abs((rl[0].x - rr[0].x) - expected));
      CHECK(std::abs(rl[0].y - rr[0].y) < 0.5);
      ++checked;
    }
  CHECK(checked > 20);
  CHECK(worst_reprojection < 0.01);
  CHECK(worst_disparity < 0.5);
  CHECK(rect.baseline == Approx(0.0813).epsilon(0.01));
}

TEST_CASE("simulator texture maps interpolate bilinearly and clamp at the border", "[simulator]") {
  // A linear field is reproduced exactly by bilinear interpolation.
  TextureMap map(2.0, -1.0, 4.0, 0.5, 0.1);
  REQUIRE(map.width() == 21);
  REQUIRE(map.height() == 16);
  auto field = [](double u, double v) { return 3.0 * u - 2.0 * v + 1.0; };
  for (int j = 0; j < map.height(); ++j)
    for (int i = 0; i < map.width(); ++i) map.at(i, j) = static_cast<float>(field(map.u_at(i), map.v_at(j)));
  double worst = 0.0;
  for (int k = 0; k < 200; ++k) {
    const double u = 2.0 + 2.0 * ((k * 37) % 200) / 199.0, v = -1.0 + 1.5 * ((k * 91) % 200) / 199.0;
    worst = std::max(worst, std::abs(map.sample(u, v) - field(u, v)));
  }
  CHECK(worst < 1e-4);
  // Outside: the nearest border value.
  CHECK(map.sample(1.0, 0.0) == Approx(field(2.0, 0.0)).margin(1e-4));
  CHECK(map.sample(3.0, 9.0) == Approx(field(3.0, 0.5)).margin(1e-4));
}

TEST_CASE("simulator culling: every object a ray hits lies inside its projected bounds", "[simulator]") {
  // render() only casts a tile's rays against the objects whose projection
  // overlaps the tile; a hit outside the bounds would be a missing object.
  const Simulator sim(resolve_options("garage-warm", Json{{"frames", 1},
                                                          {"width", 160},
                                                          {"height", 128},
                                                          {"fx", 102.0},
                                                          {"fy", 102.5},
                                                          {"cx_left", 81.5},
                                                          {"cy_left", 64.5},
                                                          {"cx_right", 78.7},
                                                          {"cy_right", 63.2}}));
  std::vector<Scene::Projection> objects;
  int hits = 0, outside = 0;
  for (double t : {2.0, 20.0, 45.0, 70.0, 95.0}) {
    cv::Matx33d R;
    cv::Vec3d C;
    sim.camera_pose(0, t, R, C);
    sim.scene().project_objects(R, C, objects);
    for (int y = 0; y < 128; ++y)
      for (int x = 0; x < 160; ++x) {
        const cv::Vec2d r = sim.undistort(0, x, y);
        const Hit h = sim.scene().cast(C, R * cv::Vec3d(r[0], r[1], 1.0));
        if (h.object == -1) continue;
        const int id = h.object >= 0 ? h.object : h.object + 1;  // cylinders: -2 - i in a hit, -1 - i in the list
        ++hits;
        bool inside = false;
        for (const Scene::Projection& p : objects)
          inside = inside || (p.id == id && r[0] >= p.bounds[0] && r[0] <= p.bounds[1] && r[1] >= p.bounds[2] &&
                              r[1] <= p.bounds[3]);
        outside += !inside;
      }
  }
  CHECK(hits > 5000);
  CHECK(outside == 0);
}

TEST_CASE("simulator geometry: a pixel on the floor has the depth of the ground plane", "[simulator]") {
  // Hand computation: a ray hitting the floor (z = 0) from height h along
  // world direction d ends at t = -h / d_z.
  const Simulator sim(tiny(1));
  cv::Matx33d R;
  cv::Vec3d C;
  sim.camera_pose(0, sim.frame_time_s(0), R, C);
  const cv::Vec2d r = sim.undistort(0, 160, 250);
  const cv::Vec3d d = R * cv::Vec3d(r[0], r[1], 1.0);
  const Hit h = sim.hit(0, 0, 160, 250);
  REQUIRE(h.material == Material::Concrete);
  CHECK(h.depth == Approx(-C[2] / d[2]).epsilon(1e-9));
  CHECK(h.point[2] == Approx(0.0).margin(1e-9));
}

TEST_CASE("simulator IMU: integrating the noiseless IMU reproduces the ground truth", "[simulator]") {
  SimOptions o = resolve_options("garage-warm", Json{{"frames", 20}});
  const Simulator sim(o);
  const double dt = 1.0 / o.imu_rate_hz;
  const cv::Vec3d g(0, 0, -9.81);
  double worst_p = 0, worst_deg = 0;
  for (double t_start : {2.0, 9.0, 23.5, 41.0, 60.0}) {
    ImuTruth s = sim.imu_truth(t_start);
    cv::Matx33d R = s.R_wi;
    cv::Vec3d p = s.position, v = s.velocity;
    const int steps = static_cast<int>(std::lround(1.0 / dt));
    // RK4 on (R, v, p) with the measurements at the ends and the middle of each step.
    for (int k = 0; k < steps; ++k) {
      const double t = t_start + k * dt;
      const ImuTruth m0 = sim.imu_truth(t), m1 = sim.imu_truth(t + 0.5 * dt), m2 = sim.imu_truth(t + dt);
      const cv::Matx33d Rm = R * exp_so3(0.25 * dt * (m0.gyro + m1.gyro));
      const cv::Matx33d R1 = R * exp_so3(dt / 6.0 * (m0.gyro + 4.0 * m1.gyro + m2.gyro));
      const cv::Vec3d a0 = R * m0.accel + g, am = Rm * m1.accel + g, a1 = R1 * m2.accel + g;
      p += v * dt + dt * dt / 6.0 * (a0 + 2.0 * am);
      v += dt / 6.0 * (a0 + 4.0 * am + a1);
      R = R1;
    }
    const ImuTruth e = sim.imu_truth(t_start + steps * dt);
    worst_p = std::max(worst_p, cv::norm(p - e.position));
    worst_deg = std::max(worst_deg, rotation_angle_deg(R.t() * e.R_wi));
  }
  CHECK(worst_p < 1e-3);
  CHECK(worst_deg < 0.05);

  // The written samples are these measurements, shifted by the time offset.
  const std::vector<ImuSample> clean = sim.imu_samples(false);
  REQUIRE(clean.size() > 5);
  const double t_stamp = static_cast<double>(clean[3].t_ns - Simulator::kStartNs) * 1e-9;
  const ImuTruth at = sim.imu_truth(t_stamp - o.imu_time_offset_s);
  CHECK(cv::norm(clean[3].gyro - at.gyro) < 1e-12);
  CHECK(cv::norm(clean[3].accel - at.accel) < 1e-12);
  // At rest (the first samples) the accelerometer measures gravity, plus a
  // little vibration.
  CHECK(std::abs(cv::norm(clean[0].accel) - 9.81) < 0.1);
}

TEST_CASE("simulator IMU: noise statistics match the configured densities", "[simulator]") {
  SimOptions o =
      resolve_options("garage-warm", Json{{"frames", 1200}, {"gyro_bias_init", 0.0}, {"accel_bias_init", 0.0}});
  const Simulator sim(o);
  const auto clean = sim.imu_samples(false), noisy = sim.imu_samples(true);
  REQUIRE(clean.size() == noisy.size());
  REQUIRE(clean.size() > 5000);
  // First differences of the error cancel the slowly wandering bias: var = 2 sigma^2.
  double sg = 0, sa = 0;
  std::size_t n = 0;
  for (std::size_t k = 1; k < clean.size(); ++k) {
    for (int a = 0; a < 3; ++a) {
      const double dg = (noisy[k].gyro[a] - clean[k].gyro[a]) - (noisy[k - 1].gyro[a] - clean[k - 1].gyro[a]);
      const double da = (noisy[k].accel[a] - clean[k].accel[a]) - (noisy[k - 1].accel[a] - clean[k - 1].accel[a]);
      sg += dg * dg;
      sa += da * da;
    }
    n += 3;
  }
  const double gyro_sigma = std::sqrt(sg / n / 2.0), accel_sigma = std::sqrt(sa / n / 2.0);
  CHECK(gyro_sigma == Approx(o.gyro_noise_density * std::sqrt(o.imu_rate_hz)).epsilon(0.10));
  CHECK(accel_sigma == Approx(o.accel_noise_density * std::sqrt(o.imu_rate_hz)).epsilon(0.10));
}

TEST_CASE("simulator radiometry: environment, fire and the hot ceiling", "[simulator]") {
  const Simulator sim(tiny(1));
  const cv::Mat img = sim.render(0, 0);
  REQUIRE(img.type() == CV_16UC1);
  int env = 0, env_in_range = 0, fire = 0, fire_hot = 0;
  for (int y = 0; y < img.rows; y += 2)
    for (int x = 0; x < img.cols; x += 2) {
      const Hit h = sim.hit(0, 0, x, y);
      const int value = img.at<std::uint16_t>(y, x);
      REQUIRE(value % 4 == 0);  // 14-bit data shifted to 16 bits
      if (h.material == Material::Fire) {
        ++fire;
        fire_hot += value > 40000;
      } else if (h.point[2] < 1.6) {  // below the smoke
        ++env;
        env_in_range += value >= 20500 && value <= 33000;
      }
    }
  REQUIRE(fire > 10);
  CHECK(fire_hot == fire);
  REQUIRE(env > 1000);
  CHECK(env_in_range >= 0.98 * env);

  // Same pose, three heat levels: the hot mask covers more of the ceiling as the heat rises.
  auto masked = [](const std::string& preset) {
    const Simulator s(resolve_options(preset, Json{{"frames", 1}, {"seed", 3}}));
    const cv::Mat raw = s.render(0, 0);
    const cv::Mat mask = hot_region_mask(raw, 40000, 5);
    return 1.0 - cv::countNonZero(mask) / static_cast<double>(mask.total());
  };
  const double cold = masked("garage-cold"), warm = masked("garage-warm"), hot = masked("garage-hot");
  CHECK(cold < warm);
  CHECK(warm < hot);
  // The masked part is the fires and the ceiling above them, a few percent
  // of the image as in the thesis's data (sec. 5.1): it grows several-fold.
  CHECK(hot - cold > 0.02);
  CHECK(hot > 3.0 * cold);
}

TEST_CASE("simulator FFC: frozen frames repeat bit for bit and the detector finds them", "[simulator]") {
  testing::TempDir dir("sim-ffc");
  const Simulator sim(tiny(80));
  sim.write(dir.path());
  const AslDataset data(dir.path());
  REQUIRE(data.pairs().size() == 80);
  REQUIRE(data.calibration().has_value());
  REQUIRE(data.imu_model().has_value());
  REQUIRE(data.camera_groundtruth().size() == 80);
  REQUIRE(!data.imu().empty());
  int events_checked = 0;
  for (int cam = 0; cam < 2; ++cam) {
    FrozenFrameDetector detector;
    std::vector<bool> found;
    for (std::size_t i = 0; i < data.pairs().size(); ++i) {
      const StereoFrame pair = data.load_pair(i);
      found.push_back(detector.update(cam == 0 ? pair.left.raw16 : pair.right.raw16));
    }
    for (int i = 0; i < sim.frame_count(); ++i) CHECK(found[static_cast<std::size_t>(i)] == sim.frozen(cam, i));
    for (const FfcEvent& e : sim.ffc_events()) {
      if (e.camera != cam || e.first_frame < 0) continue;
      // The freeze lasts its duration: frames = duration * fps within one frame.
      CHECK(std::abs(e.frame_count - e.duration_s * 20.0) <= 1.0);
      CHECK(e.duration_s >= 0.5);
      CHECK(e.duration_s <= 0.7);
      const StereoFrame before = data.load_pair(static_cast<std::size_t>(e.first_frame - 1));
      for (int k = 0; k < e.frame_count; ++k) {
        const StereoFrame p = data.load_pair(static_cast<std::size_t>(e.first_frame + k));
        const cv::Mat& a = cam == 0 ? before.left.raw16 : before.right.raw16;
        const cv::Mat& b = cam == 0 ? p.left.raw16 : p.right.raw16;
        CHECK(cv::countNonZero(a != b) == 0);
      }
      ++events_checked;
    }
  }
  CHECK(events_checked >= 2);
  // scene.json records the heat level, the objects and the FFC events.
  const Json scene = read_json_file((dir.path() / "scene.json").string());
  CHECK(scene["heat_level"] == "warm");
  CHECK(scene["objects"].size() > 20);
  CHECK(scene["ffc_events"].size() == sim.ffc_events().size());
}

TEST_CASE("simulator determinism: same seed identical, other seed different", "[simulator]") {
  testing::TempDir a("sim-det-a"), b("sim-det-b"), c("sim-det-c");
  SimOptions one = tiny(6, 11);
  one.threads = 1;
  SimOptions two = tiny(6, 11);
  two.threads = 2;
  Simulator(one).write(a.path());
  Simulator(two).write(b.path());
  Simulator(tiny(6, 12)).write(c.path());
  const auto ta = tree(a.path()), tb = tree(b.path()), tc = tree(c.path());
  REQUIRE(ta.size() == tb.size());
  CHECK(ta == tb);
  CHECK(ta.at("mav0/cam0/data.csv") != tc.at("mav0/cam0/data.csv"));  // the jitter differs
  std::size_t differing = 0;
  for (const auto& [name, bytes] : ta)
    if (tc.count(name) == 0 || tc.at(name) != bytes) ++differing;
  CHECK(differing > ta.size() / 2);
}

TEST_CASE("simulator loop closures of the garage drive", "[simulator]") {
  for (const char* preset : {"garage-warm", "garage-hot"}) {
    const Simulator other(resolve_options(preset, Json::object()));
    CHECK(other.frame_count() >= 1200);
    CHECK(other.frame_count() <= 2500);
    CHECK(!other.loop_closures().empty());
  }
  const Simulator sim(resolve_options("garage-cold", Json::object()));
  CHECK(sim.frame_count() >= 1200);
  CHECK(sim.frame_count() <= 2500);
  const auto loops = sim.loop_closures();
  REQUIRE(!loops.empty());
  for (auto [i, j] : loops) {
    REQUIRE(i < j);
    CHECK(sim.frame_time_s(j) - sim.frame_time_s(i) >= 30.0);
    const CameraState a = sim.trajectory().state(sim.frame_time_s(i)), b = sim.trajectory().state(sim.frame_time_s(j));
    CHECK(cv::norm(a.position - b.position) <= 0.5);
  }
  // Each preset drives its own path, clear of every object (0.3 m from the
  // camera to any footprint: the robot is about half a metre wide) that
  // reaches below 1 m; the robot passes under the fittings on the ceiling
  // and the walls (trays, lights, vents, signs).
  std::vector<Trajectory> drives;
  for (const char* preset : {"garage-cold", "garage-warm", "garage-hot"}) {
    const Simulator s(resolve_options(preset, Json{{"frames", 10}}));
    drives.push_back(s.trajectory());
    for (double t = 0; t < s.trajectory().duration(); t += 0.1) {
      const cv::Vec3d p = s.trajectory().state(t).position;
      for (const Box& b : s.scene().boxes()) {
        if (b.center[2] - b.half[2] > 1.0) continue;
        const cv::Vec2d d(p[0] - b.center[0], p[1] - b.center[1]);
        const double along = std::abs(b.cos_yaw * d[0] + b.sin_yaw * d[1]) - b.half[0];
        const double across = std::abs(-b.sin_yaw * d[0] + b.cos_yaw * d[1]) - b.half[1];
        INFO(preset << " at t = " << t << " s near " << b.name);
        CHECK(std::hypot(std::max(along, 0.0), std::max(across, 0.0)) > 0.3);
      }
      for (const Cylinder& c : s.scene().cylinders()) {
        INFO(preset << " at t = " << t << " s near " << c.name);
        CHECK(std::hypot(p[0] - c.cx, p[1] - c.cy) - c.radius > 0.3);
      }
    }
  }
  for (std::size_t a = 0; a < drives.size(); ++a)
    for (std::size_t b = a + 1; b < drives.size(); ++b) {
      double apart = 0;
      for (double t = 0; t < std::min(drives[a].duration(), drives[b].duration()); t += 1.0)
        apart = std::max(apart, cv::norm(drives[a].state(t).position - drives[b].state(t).position));
      CHECK(apart > 3.0);
    }
  // Speed of a ground vehicle.
  double max_speed = 0;
  for (double t = 0; t < sim.trajectory().duration(); t += 0.1)
    max_speed = std::max(max_speed, cv::norm(sim.trajectory().state(t).velocity));
  CHECK(max_speed <= 0.85);
  CHECK(max_speed >= 0.2);
}

TEST_CASE("simulator bad options give clear errors", "[simulator]") {
  CHECK_THROWS_WITH(resolve_options("garage-lukewarm", Json::object()),
                    Catch::Contains("unknown preset") && Catch::Contains("garage-hot"));
  CHECK_THROWS_AS(resolve_options("tiny", Json{{"fps", -5.0}}), ConfigError);
  CHECK_THROWS_WITH(resolve_options("tiny", Json{{"imu_rate_hz", -100.0}}), Catch::Contains("imu_rate_hz"));
  CHECK_THROWS_WITH(resolve_options("tiny", Json{{"hfov_deg", 190.0}}), Catch::Contains("impossible field of view"));
  CHECK_THROWS_WITH(resolve_options("tiny", Json{{"fx", 10.0}, {"fy", 10.0}}), Catch::Contains("field of view"));
  CHECK_THROWS_WITH(resolve_options("tiny", Json{{"colour", "red"}}),
                    Catch::Contains("colour") && Catch::Contains("heat_level"));
  CHECK_THROWS_AS(resolve_options("tiny", Json{{"distortion_left", {0.1, 0.2}}}), ConfigError);
  CHECK_THROWS_AS(resolve_options("tiny", Json{{"heat_level", "boiling"}}), ConfigError);
  CHECK_NOTHROW(resolve_options("garage-hot", Json{{"hfov_deg", 80.0}}));
  // 95 deg as a pinhole FOV needs more than this lens's distortion can give.
  CHECK_THROWS_WITH(resolve_options("garage-hot", Json{{"hfov_deg", 95.0}}),
                    Catch::Contains("impossible field of view"));
}

TEST_CASE("simulator packets: four-ray room shading equals the per-pixel reference", "[simulator]") {
  // Scene level: rays from a camera in the garage towards everything.
  const Simulator sim(resolve_options("garage-hot", Json{{"frames", 0}}));
  const Scene& scene = sim.scene();
  Rng rng(17);
  int room_packets = 0, checked_objects = 0;
  for (int trial = 0; trial < 4000; ++trial) {
    const RandomQuad quad = random_quad(sim, rng);
    const double t_s = quad.t_s;
    const cv::Vec3d& C = quad.C;
    const cv::Vec3d* dirs = quad.dirs;
    RayPacket packet;
    for (int k = 0; k < 4; ++k) {
      packet.x[k] = static_cast<float>(dirs[k][0]);
      packet.y[k] = static_cast<float>(dirs[k][1]);
      packet.z[k] = static_cast<float>(dirs[k][2]);
      packet.length[k] = static_cast<float>(cv::norm(dirs[k]));
    }
    simd::F4 t;
    int face = -1;
    const bool on_one_face = scene.room_packet_exit(cv::Vec3f(C), packet, t, face);
    const std::vector<int> none;
    Hit room[4];
    for (int k = 0; k < 4; ++k) room[k] = scene.cast(C, dirs[k], none);
    if (on_one_face) {
      ++room_packets;
      const simd::F4 T = scene.room_packet_temperature(cv::Vec3f(C), packet, t, face, t_s);
      for (int k = 0; k < 4; ++k) {
        REQUIRE(room[k].face == face);
        CHECK(std::abs(t[k] - room[k].depth) <= 1e-5 * room[k].depth);
        // Float against double: well below the 0.04 degC temporal noise,
        // except where a pixel lies right on the soft edge of a seam or rim.
        const double reference = scene.apparent_temperature(C, dirs[k], room[k], t_s);
        CHECK(std::abs(T[k] - reference) < 0.02);
      }
    } else {
      CHECK((room[0].face != room[1].face || room[0].face != room[2].face || room[0].face != room[3].face));
    }
    // Conservative object test: a ray that hits an object in front of the
    // room is always reported.
    const simd::F4 t_room{static_cast<float>(room[0].depth), static_cast<float>(room[1].depth),
                          static_cast<float>(room[2].depth), static_cast<float>(room[3].depth)};
    const int objects = static_cast<int>(scene.boxes().size() + scene.cylinders().size());
    for (int id = 0; id < objects; ++id) {
      const int candidate =
          id < static_cast<int>(scene.boxes().size()) ? id : -1 - (id - static_cast<int>(scene.boxes().size()));
      bool hit = false;
      for (int k = 0; k < 4; ++k) hit = hit || scene.cast(C, dirs[k], {candidate}).object != -1;
      if (hit) {
        ++checked_objects;
        CHECK(scene.packet_may_hit(candidate, cv::Vec3f(C), packet, t_room));
      }
    }
  }
  CHECK(room_packets > 2000);  // most of the image is floor, walls and ceiling
  CHECK(checked_objects > 300);

  // The renderer's entry point, objects included: where it shades a packet,
  // every lane agrees with the per-pixel reference; boxes and pillars are
  // shaded too, flames never.
  std::vector<int> everything;
  for (int i = 0; i < static_cast<int>(scene.boxes().size()); ++i) everything.push_back(i);
  for (int i = 0; i < static_cast<int>(scene.cylinders().size()); ++i) everything.push_back(-1 - i);
  int shaded = 0, on_boxes = 0, on_cylinders = 0, refused_on_flames = 0;
  for (int trial = 0; trial < 4000; ++trial) {
    const RandomQuad quad = random_quad(sim, rng);
    const double t_s = quad.t_s;
    const cv::Vec3d& C = quad.C;
    const cv::Vec3d* dirs = quad.dirs;
    float x[4], y[4], length[4], T[4];
    Hit reference[4];
    for (int k = 0; k < 4; ++k) {
      const cv::Vec2d& r = quad.rays[k];
      x[k] = static_cast<float>(r[0]);
      y[k] = static_cast<float>(r[1]);
      length[k] = static_cast<float>(std::sqrt(r[0] * r[0] + r[1] * r[1] + 1.0));
      reference[k] = scene.cast(C, dirs[k]);
    }
    if (!scene.packet_temperatures4(cv::Matx33f(quad.R), cv::Vec3f(C), x, y, length, everything, t_s, T)) {
      refused_on_flames += reference[0].material == Material::Fire;
      continue;
    }
    ++shaded;
    on_boxes += reference[0].object >= 0;
    on_cylinders += reference[0].object < -1;
    for (int k = 0; k < 4; ++k) {
      CHECK(reference[k].object == reference[0].object);
      CHECK(reference[k].material != Material::Fire);
      CHECK(std::abs(T[k] - scene.apparent_temperature(C, dirs[k], reference[k], t_s)) < 0.02);
    }
  }
  CHECK(shaded > 3000);
  CHECK(on_boxes > 200);
  CHECK(on_cylinders > 20);      // pillars
  CHECK(refused_on_flames > 2);  // flames stay per pixel (a few in view)

  // Image level: the whole renderer, both ways, on each heat level.
  for (const std::string preset : {"garage-cold", "garage-warm", "garage-hot"}) {
    const Simulator s(resolve_options(preset, Json{{"frames", 0}, {"seed", 5}}));
    for (int k = 0; k < 3; ++k) {
      const int frame = (2 * k + 1) * s.frame_count() / 6;
      const cv::Mat fast = s.render(0, frame), reference = s.render(0, frame, Simulator::Shading::PerPixel);
      cv::Mat diff;
      cv::absdiff(fast, reference, diff);
      const int different = cv::countNonZero(diff);
      const int far_off = cv::countNonZero(diff > 8);  // more than two 14-bit steps
      INFO(preset << " frame " << frame << ": " << different << " pixels differ, " << far_off << " by more than 8");
      CHECK(different < 0.01 * diff.total());
      CHECK(far_off < 0.001 * diff.total());
      // Packets of 8 (AVX2, where this machine has it) and of 4 give the same bits.
      const cv::Mat four = s.render(0, frame, Simulator::Shading::Packets4);
      CHECK(cv::countNonZero(four != fast) == 0);
    }
  }
}

namespace {
// RMS row difference [px] between the two rectified images of points on a
// plane 3 m ahead across the whole field of view, rendered through the true
// lenses and rectified with `written` (eq. 19 of the thesis, on a dense
// grid instead of a board's circles).
double rectified_row_rms(const StereoCalibration& truth, const StereoCalibration& written) {
  const Rectification rect = build_rectification(written, 0.0);
  std::vector<cv::Point3d> points;
  for (double y = -0.6; y <= 0.6; y += 0.05)
    for (double x = -0.75; x <= 0.75; x += 0.05) points.emplace_back(3.0 * x, 3.0 * y, 3.0);
  std::vector<cv::Point3d> in_right;
  for (const cv::Point3d& X : points) {
    const cv::Vec3d Xr = truth.R * cv::Vec3d(X.x, X.y, X.z) + truth.T;
    in_right.emplace_back(Xr[0], Xr[1], Xr[2]);
  }
  const std::vector<cv::Point2d> left = project_points(truth.left, points);
  const std::vector<cv::Point2d> right = project_points(truth.right, in_right);
  const std::vector<cv::Point2d> rl = undistort_points(written.left, left, rect.R1, rect.P1);
  const std::vector<cv::Point2d> rr = undistort_points(written.right, right, rect.R2, rect.P2);
  double sum = 0.0;
  int n = 0;
  const cv::Rect image(0, 0, truth.left.resolution.width, truth.left.resolution.height);
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!image.contains(cv::Point(left[i])) || !image.contains(cv::Point(right[i]))) continue;
    sum += (rl[i].y - rr[i].y) * (rl[i].y - rr[i].y);
    ++n;
  }
  REQUIRE(n > 300);
  return std::sqrt(sum / n);
}
}  // namespace

TEST_CASE("simulator unsynchronised cameras: the right image is taken (u_left - u_right) * period after the left", "[simulator]") {
  const SimOptions synced = tiny(40, 5);
  SimOptions latest = synced;
  latest.stereo_pairing_period_ms = 50.0;
  const Simulator a(synced), b(latest);
  double smallest = 1.0, largest = -1.0, sum = 0.0;
  int f = 0;  // the pair of the longest delay
  for (int k = 0; k < 40; ++k) {
    const int f_k = k;
    CHECK(a.capture_time_s(1, f_k) == a.frame_time_s(f_k));
    CHECK(b.capture_time_s(0, f_k) == b.frame_time_s(f_k));
    const double delay = b.capture_time_s(1, f_k) - b.frame_time_s(f_k);
    if (std::abs(delay) > std::abs(b.capture_time_s(1, f) - b.frame_time_s(f))) f = f_k;
    smallest = std::min(smallest, delay);
    largest = std::max(largest, delay);
    sum += delay;
  }
  // The difference of two uniform ages in [0, 50 ms): within +-50 ms, both signs, centred.
  CHECK(smallest > -0.05);
  CHECK(largest < 0.05);
  CHECK(smallest < -0.01);
  CHECK(largest > 0.01);
  CHECK(std::abs(sum / 40) < 0.015);
  // The left images are the same bytes; a right one shows the scene from
  // where the camera was at its own instant.
  CHECK(cv::norm(a.render(0, f), b.render(0, f), cv::NORM_INF) == 0);
  cv::Matx33d R;
  cv::Vec3d C_synced, C_late;
  a.camera_pose(1, a.capture_time_s(1, f), R, C_synced);
  b.camera_pose(1, b.capture_time_s(1, f), R, C_late);
  INFO("right camera moved " << cv::norm(C_late - C_synced) << " m");
  REQUIRE(cv::norm(C_late - C_synced) > 1e-5);
  CHECK(cv::norm(a.render(1, f), b.render(1, f), cv::NORM_INF) > 0);
  Simulator again(latest);
  CHECK(cv::norm(b.render(1, f), again.render(1, f), cv::NORM_INF) == 0);
}

TEST_CASE("simulator calibration error: only sensor.yaml carries it, the truth is kept, and rectified rows then differ", "[simulator]") {
  testing::TempDir exact_dir("sim-calib-exact"), error_dir("sim-calib-error");
  const SimOptions exact = tiny(2, 11);
  SimOptions with_error = exact;
  with_error.calibration_error_left = {-0.008, 0.0, 0.0, 0.0, 0.0};
  with_error.calibration_error_right = {0.024, -0.008, 0.0, 0.0, 0.0};
  const Simulator sim(exact);
  sim.write(exact_dir.path());
  Simulator(with_error).write(error_dir.path());

  // The images, the IMU and the ground truth are the same bytes: only what
  // the rig's calibration says differs.
  const auto a = tree(exact_dir.path()), b = tree(error_dir.path());
  for (const auto& [name, bytes] : a) {
    INFO(name);
    REQUIRE(b.count(name) == 1);
    const bool may_differ = name == "mav0/cam0/sensor.yaml" || name == "mav0/cam1/sensor.yaml" || name == "scene.json";
    if (!may_differ) CHECK(b.at(name) == bytes);
  }
  CHECK(a.count("truth/cam1_sensor.yaml") == 0);
  const CameraModel written_right = read_euroc_camera(error_dir.path() / "mav0/cam1/sensor.yaml");
  const CameraModel true_right = read_euroc_camera(error_dir.path() / "truth/cam1_sensor.yaml");
  CHECK(written_right.distortion[0] == Approx(sim.calibration().right.distortion[0] + 0.024));
  CHECK(written_right.distortion[1] == Approx(sim.calibration().right.distortion[1] - 0.008));
  CHECK(true_right.distortion[0] == Approx(sim.calibration().right.distortion[0]));
  CHECK(read_euroc_camera(error_dir.path() / "mav0/cam0/sensor.yaml").distortion[0] ==
        Approx(sim.calibration().left.distortion[0] - 0.008));

  // Eq. 19 over the whole field of view: exact calibration, rows agree; with
  // the error, they differ by about a pixel (measured 1.26 px; the thesis:
  // 1.09 px on its boards, which sit mostly near the centre).
  const double exact_rms = rectified_row_rms(sim.calibration(), sim.calibration());
  const double error_rms = rectified_row_rms(sim.calibration(), written_calibration(sim.calibration(), with_error));
  INFO("row difference RMS: exact " << exact_rms << " px, with the error " << error_rms << " px");
  CHECK(exact_rms < 0.01);
  CHECK(error_rms > 0.9);
  CHECK(error_rms < 2.0);

  // A written lens that folds over inside the image is no calibration anyone could have.
  CHECK_THROWS_WITH(resolve_options("tiny", Json{{"calibration_error_right", {-0.5, 0, 0, 0, 0}}}),
                    Catch::Contains("calibration_error_right") && Catch::Contains("folds"));
  CHECK_THROWS_WITH(resolve_options("tiny", Json{{"calibration_error_left", {0.1, 0}}}),
                    Catch::Contains("calibration_error_left") && Catch::Contains("5 numbers"));
}
