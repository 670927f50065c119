#include "datasets/sim/simulator.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <exception>
#include <fstream>
#include <future>
#include <limits>
#include <thread>

#include <opencv2/imgproc.hpp>

#include "core/cpu_features.h"
#include "core/error.h"
#include "datasets/png_writer.h"
#include "datasets/sim/sim_random.h"
#include "datasets/sim/sim_sensor.h"

namespace firebot::sim {
namespace fs = std::filesystem;
namespace {

constexpr double kGravity = 9.81;
constexpr int kCullTile = 16;  // pixels per side of a culling tile
// The time constant's smear: the motion is computed every kMotionGrid
// pixels (it varies smoothly but for depth edges), over kMotionSpans time
// constants (the kernel's tail beyond holds exp(-5) = 0.7 % of its weight),
// in taps about kPxPerTap apart (2 to kMotionTaps); tiles that move
// less than kStillPx over the span are left sharp.
constexpr int kMotionGrid = 8;
constexpr double kMotionSpans = 5.0;
constexpr int kMotionTaps = 8;  // at most, about one per kPxPerTap of motion where the taps lie
constexpr float kStillPx = 0.3f, kPxPerTap = 1.0f;

cv::Matx33d orthonormalise(const cv::Matx33d& M) {
  cv::Mat w, u, vt;
  cv::SVD::compute(cv::Mat(M), w, u, vt);
  cv::Mat R = u * vt;
  if (cv::determinant(R) < 0) R = -R;
  return cv::Matx33d(R);
}

cv::Vec3d cross(const cv::Vec3d& a, const cv::Vec3d& b) { return a.cross(b); }

CameraModel camera_model(const SimOptions& o, double fx, double fy, double cx, double cy,
                         const std::array<double, 5>& d) {
  CameraModel c;
  c.resolution = cv::Size(o.width, o.height);
  c.K = cv::Matx33d(fx, 0, cx, 0, fy, cy, 0, 0, 1);
  c.distortion = {d[0], d[1], d[2], d[3], d[4]};
  c.rate_hz = o.fps;
  return c;
}

std::vector<FfcEvent> ffc_schedule(const SimOptions& o, double end_s) {
  std::vector<FfcEvent> events;
  if (!o.ffc_enabled) return events;
  for (int cam = 0; cam < 2; ++cam) {
    Rng rng(o.seed * 31 + 0xffc0 + static_cast<std::uint64_t>(cam));
    double t = rng.uniform(o.ffc_interval_min_s, o.ffc_interval_max_s) * 0.6;  // the first one comes sooner
    while (t < end_s) {
      FfcEvent e;
      e.camera = cam;
      e.t_start_s = t;
      e.duration_s = rng.uniform(o.ffc_freeze_min_s, o.ffc_freeze_max_s);
      e.offset_jump_counts = o.ffc_offset_jump_counts * rng.normal();
      events.push_back(e);
      t += e.duration_s + rng.uniform(o.ffc_interval_min_s, o.ffc_interval_max_s);
    }
  }
  return events;
}

// Distorts an undistorted normalised point (OpenCV radial-tangential model).
// The simulated cameras are radial-tangential with 5 coefficients by
// construction (simulated_calibration from SimOptions), so the renderer's
// per-pixel hot path keeps this closed form instead of going through
// core/camera_models.h; the test "simulator geometry: rendered surface
// points project through the written calibration" (project_points of
// core/camera_models) holds the two together.
cv::Vec2d distort(const std::vector<double>& d, double x, double y) {
  const double r2 = x * x + y * y;
  const double radial = 1 + d[0] * r2 + d[1] * r2 * r2 + d[4] * r2 * r2 * r2;
  return {x * radial + 2 * d[2] * x * y + d[3] * (r2 + 2 * x * x),
          y * radial + d[2] * (r2 + 2 * y * y) + 2 * d[3] * x * y};
}

}  // namespace

StereoCalibration simulated_calibration(const SimOptions& o) {
  StereoCalibration s;
  s.left = camera_model(o, o.fx, o.fy, o.cx_left, o.cy_left, o.distortion_left);
  s.right = camera_model(o, o.fx, o.fy, o.cx_right, o.cy_right, o.distortion_right);
  // Eqs. 49-50: a rotation close to identity, 81 mm along -x, 4 mm in depth.
  s.R = orthonormalise(cv::Matx33d(0.9999, 0.0052, 0.0102, -0.0053, 0.9999, 0.0111, -0.0101, -0.0112, 0.9999));
  s.T = cv::Vec3d(-8.122e-2, 3.094e-6, 3.895e-3) * (o.baseline_m / 8.122e-2);
  validate(s, "simulated stereo pair");
  return s;
}

StereoCalibration written_calibration(const StereoCalibration& rendered, const SimOptions& o) {
  StereoCalibration written = rendered;
  const auto add = [](CameraModel& c, const std::array<double, 5>& error) {
    for (std::size_t i = 0; i < 5; ++i) c.distortion[i] += error[i];
  };
  add(written.left, o.calibration_error_left);
  add(written.right, o.calibration_error_right);
  validate(written, "simulated stereo pair as written (calibration_error_*)");
  return written;
}

Simulator::Simulator(SimOptions options)
    : options_(std::move(options)),
      scene_(options_),
      trajectory_(make_drive(options_)),
      calibration_(simulated_calibration(options_)) {
  const SimOptions& o = options_;
  // Eqs. 52-53: IMU axes in the camera frame and the IMU origin in the camera frame.
  R_ci_ = orthonormalise(cv::Matx33d(-0.1080, 0.9858, 0.1284, -0.9941, -0.1054, -0.02631, -0.01241, -0.1305, 0.9914));
  t_ci_ = cv::Vec3d(0.0477, -0.0068, -0.01524);
  // EuRoC's convention: the body is the IMU, each camera's T_BS its pose in
  // it (AslWriter derives cam1's from cam0's and R, T). Only the files see it:
  // rendering uses R, T and the trajectory of the left camera.
  calibration_.left.T_BS = T_imu_cam0();
  cv::Matx44d T_right_left = cv::Matx44d::eye();  // x_right = R x_left + T
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) T_right_left(r, c) = calibration_.R(r, c);
    T_right_left(r, 3) = calibration_.T[r];
  }
  calibration_.right.T_BS = calibration_.left.T_BS * T_right_left.inv();
  frames_ = o.frames > 0 ? o.frames : static_cast<int>(std::floor((trajectory_.duration() - 0.01) * o.fps));
  if (frames_ < 1) throw ConfigError("simulate: the drive is too short for one frame");
  ffc_ = ffc_schedule(o, frame_time_s(frames_ - 1) + 1.0);
  for (FfcEvent& e : ffc_) {
    for (int i = 0; i < frames_; ++i)
      if (frozen(e.camera, i) && frame_time_s(i) >= e.t_start_s && frame_time_s(i) < e.t_start_s + e.duration_s) {
        if (e.first_frame < 0) e.first_frame = i;
        ++e.frame_count;
      }
  }
  // Undistorted rays of every pixel, and the vignetting (cos^4-like falloff).
  const int tiles_x = (o.width + kCullTile - 1) / kCullTile, tiles_y = (o.height + kCullTile - 1) / kCullTile;
  parallel_for(2, o.threads, [&](int cam) {
    {
      const CameraModel& c = cam == 0 ? calibration_.left : calibration_.right;
      rays_[cam].resize(static_cast<std::size_t>(o.width) * o.height * 2);
      vignetting_[cam].resize(static_cast<std::size_t>(o.width) * o.height);
      for (auto* v : {&float_rays_[cam].x, &float_rays_[cam].y, &float_rays_[cam].length})
        v->resize(static_cast<std::size_t>(o.width) * o.height);
      const double corner =
          std::hypot(std::max(c.K(0, 2), o.width - c.K(0, 2)), std::max(c.K(1, 2), o.height - c.K(1, 2)));
      // Per culling tile: the bounds of its rays on the normalised image plane.
      tile_bounds_[cam].assign(static_cast<std::size_t>(tiles_x * tiles_y),
                               cv::Vec4f(std::numeric_limits<float>::max(), std::numeric_limits<float>::lowest(),
                                         std::numeric_limits<float>::max(), std::numeric_limits<float>::lowest()));
      for (int y = 0; y < o.height; ++y)
        for (int x = 0; x < o.width; ++x) {
          const std::size_t i = static_cast<std::size_t>(y) * o.width + x;
          const cv::Vec2d r = undistort(cam, x, y);
          rays_[cam][2 * i] = r[0];
          rays_[cam][2 * i + 1] = r[1];
          float_rays_[cam].x[i] = static_cast<float>(r[0]);
          float_rays_[cam].y[i] = static_cast<float>(r[1]);
          float_rays_[cam].length[i] = static_cast<float>(std::sqrt(r[0] * r[0] + r[1] * r[1] + 1.0));
          const double rr = std::hypot(x - c.K(0, 2), y - c.K(1, 2)) / corner;
          vignetting_[cam][i] = static_cast<float>((cam == 0 ? o.vignetting_counts : o.right_vignetting_counts) * rr * rr);
          cv::Vec4f& b = tile_bounds_[cam][static_cast<std::size_t>((y / kCullTile) * tiles_x + x / kCullTile)];
          // Rounded outwards so that float bounds still contain every ray.
          b[0] = std::min(b[0], std::nextafter(static_cast<float>(r[0]), std::numeric_limits<float>::lowest()));
          b[1] = std::max(b[1], std::nextafter(static_cast<float>(r[0]), std::numeric_limits<float>::max()));
          b[2] = std::min(b[2], std::nextafter(static_cast<float>(r[1]), std::numeric_limits<float>::lowest()));
          b[3] = std::max(b[3], std::nextafter(static_cast<float>(r[1]), std::numeric_limits<float>::max()));
        }
    }
  });
  // The optics' point spread function: a normalised Gaussian of sigma
  // optics_blur_px (per camera), applied separably (2 sigma, at most 7 px
  // each side: beyond, the weights are below 2 % of the centre's).
  for (int cam = 0; cam < 2; ++cam) {
    const double sigma = cam == 0 ? o.optics_blur_px : o.right_optics_blur_px;
    const int radius = sigma > 0 ? std::min(7, static_cast<int>(std::ceil(2.0 * sigma))) : 0;
    std::vector<float>& psf = psf_[cam];
    psf.assign(static_cast<std::size_t>(2 * radius + 1), 1.0f);
    if (radius == 0) continue;
    double sum = 0.0;
    std::vector<double> w(psf.size());
    for (int k = -radius; k <= radius; ++k)
      sum += w[static_cast<std::size_t>(k + radius)] = std::exp(-0.5 * k * k / (sigma * sigma));
    for (std::size_t k = 0; k < w.size(); ++k) psf[k] = static_cast<float>(w[k] / sum);
  }
  if (o.nuc_pixel_drift_counts_per_min > 0) {
    drift_pattern_.resize(2 * static_cast<std::size_t>(o.width) * o.height);
    const std::uint64_t key = hash_key(o.seed, 0xd71f7);
    for (std::size_t i = 0; i < drift_pattern_.size(); ++i) drift_pattern_[i] = fast_normal_from_hash(mix64(key + i));
  }
  // Dead and stuck pixels: distinct places, constant counts of 10-40 degC.
  for (int cam = 0; cam < 2; ++cam) {
    const std::size_t pixels = static_cast<std::size_t>(o.width) * o.height;
    for (std::uint64_t k = 0; dead_[cam].size() < static_cast<std::size_t>(o.dead_pixels); ++k) {
      const std::uint64_t h = hash_key(o.seed, 0xdead, static_cast<std::uint64_t>(cam), k);
      const auto index = static_cast<std::size_t>(h % pixels);
      if (std::any_of(dead_[cam].begin(), dead_[cam].end(), [&](const DeadPixel& d) { return d.index == index; }))
        continue;
      const double celsius = 10.0 + 30.0 * unit_from_hash(mix64(h));
      const double counts = std::clamp(o.counts_at_15c + o.counts_per_c * (celsius - 15.0), 0.0, 65532.0);
      dead_[cam].push_back({index, static_cast<std::uint16_t>(4 * static_cast<int>(counts / 4))});
    }
  }
}

ImuModel Simulator::imu_model() const {
  ImuModel m;
  m.gyroscope_noise_density = options_.gyro_noise_density;
  m.gyroscope_random_walk = options_.gyro_random_walk;
  m.accelerometer_noise_density = options_.accel_noise_density;
  m.accelerometer_random_walk = options_.accel_random_walk;
  m.rate_hz = options_.imu_rate_hz;
  // T_BS stays the identity: the IMU is the body.
  return m;
}

cv::Matx44d Simulator::T_imu_cam0() const {
  // p_c = R_ci p_i + t_ci, so p_i = R_ci^T p_c - R_ci^T t_ci.
  const cv::Matx33d R_ic = R_ci_.t();
  const cv::Vec3d t_ic = -(R_ic * t_ci_);
  cv::Matx44d T = cv::Matx44d::eye();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) T(r, c) = R_ic(r, c);
    T(r, 3) = t_ic[r];
  }
  return T;
}

double Simulator::frame_time_s(int frame) const {
  const double jitter =
      (2.0 * unit_from_hash(hash_key(options_.seed, 0x717, static_cast<std::uint64_t>(frame))) - 1.0) *
      options_.timestamp_jitter_ms * 1e-3;
  return 0.05 + frame / options_.fps + jitter;  // 50 ms in, so jitter never goes below zero
}

double Simulator::capture_time_s(int camera, int frame) const {
  const double t = frame_time_s(frame);
  if (camera == 0 || options_.stereo_pairing_period_ms <= 0.0) return t;
  const auto key = static_cast<std::uint64_t>(frame);
  const double u_left = unit_from_hash(hash_key(options_.seed, 0x5a1, key));
  const double u_right = unit_from_hash(hash_key(options_.seed, 0x5a2, key));
  return t + (u_left - u_right) * options_.stereo_pairing_period_ms * 1e-3;
}

TimestampNs Simulator::frame_stamp_ns(int frame) const {
  return kStartNs + static_cast<TimestampNs>(std::llround(frame_time_s(frame) * 1e9));
}

void Simulator::camera_pose(int camera, double t_s, cv::Matx33d& R_wc, cv::Vec3d& centre) const {
  const CameraState s = trajectory_.state(t_s);
  R_wc = s.R_wc;
  centre = s.position;
  if (camera == 1) {
    // x_right = R x_left + T: the right centre is -R^T T in the left frame.
    const cv::Matx33d Rt = calibration_.R.t();
    centre = s.position + s.R_wc * (-(Rt * calibration_.T));
    R_wc = s.R_wc * Rt;
  }
}

cv::Vec2d Simulator::undistort(int camera, double u, double v) const {
  const CameraModel& c = camera == 0 ? calibration_.left : calibration_.right;
  const double xd = (u - c.K(0, 2)) / c.K(0, 0), yd = (v - c.K(1, 2)) / c.K(1, 1);
  double x = xd, y = yd;
  const auto& d = c.distortion;
  // Newton's method on distort(x, y) = (xd, yd) from the distorted point:
  // a few steps per pixel (the fixed-point iteration it replaced took
  // dozens, and most of the set-up time).
  for (int it = 0; it < 50; ++it) {
    const double r2 = x * x + y * y;
    const double radial = 1 + d[0] * r2 + d[1] * r2 * r2 + d[4] * r2 * r2 * r2;
    const double dradial = d[0] + 2 * d[1] * r2 + 3 * d[4] * r2 * r2;  // d radial / d r2
    const double ex = x * radial + 2 * d[2] * x * y + d[3] * (r2 + 2 * x * x) - xd;
    const double ey = y * radial + d[2] * (r2 + 2 * y * y) + 2 * d[3] * x * y - yd;
    const double jxx = radial + 2 * x * x * dradial + 2 * d[2] * y + 6 * d[3] * x;
    const double jxy = 2 * x * y * dradial + 2 * d[2] * x + 2 * d[3] * y;
    const double jyx = 2 * x * y * dradial + 2 * d[2] * x + 2 * d[3] * y;
    const double jyy = radial + 2 * y * y * dradial + 6 * d[2] * y + 2 * d[3] * x;
    const double det = jxx * jyy - jxy * jyx;
    if (!(std::abs(det) > 1e-12)) break;  // the model folds over here: caught below
    const double dx = (jyy * ex - jxy * ey) / det, dy = (jxx * ey - jyx * ex) / det;
    x -= dx;
    y -= dy;
    if (std::abs(dx) + std::abs(dy) < 1e-15) break;
  }
  const cv::Vec2d back = distort(d, x, y);
  if (!(std::abs(back[0] - xd) < 1e-9 && std::abs(back[1] - yd) < 1e-9))
    throw ConfigError("simulate: the distortion of camera " + std::to_string(camera) +
                      " cannot be inverted at pixel (" + std::to_string(u) + ", " + std::to_string(v) +
                      "): impossible field of view");
  return {x, y};
}

Hit Simulator::hit(int camera, int frame, double u, double v) const {
  cv::Matx33d R;
  cv::Vec3d C;
  camera_pose(camera, capture_time_s(camera, frame), R, C);
  const cv::Vec2d r = undistort(camera, u, v);
  return scene_.cast(C, R * cv::Vec3d(r[0], r[1], 1.0));
}

bool Simulator::frozen(int camera, int frame) const {
  const double t = frame_time_s(frame);
  for (const FfcEvent& e : ffc_)
    if (e.camera == camera && t >= e.t_start_s && t < e.t_start_s + e.duration_s) return frame > 0;
  return false;
}

Simulator::SensorState Simulator::sensor_state(int camera, int frame) const {
  const SimOptions& o = options_;
  const double t = frame_time_s(frame);
  // Offsets after the FFCs so far; fixed-pattern noise is redrawn at each FFC
  // and then drifts slowly.
  SensorState s;
  double epoch_start = 0.0;
  std::uint64_t epoch = 0;
  for (const FfcEvent& e : ffc_)
    if (e.camera == camera && e.t_start_s + e.duration_s <= t) {
      s.offset += e.offset_jump_counts;
      epoch_start = e.t_start_s + e.duration_s;
      ++epoch;
    }
  const double drift = std::sin(2 * M_PI * (t - epoch_start) / o.fpn_drift_period_s);
  const std::uint64_t key = hash_key(o.seed, static_cast<std::uint64_t>(camera), epoch, 0xf9a);
  // The non-uniformity's drift since the last FFC (linear in time, reset by it).
  const double minutes = (t - epoch_start) / 60.0;
  const double column_drift = o.nuc_column_drift_counts_per_min * minutes;
  s.pixel_drift = static_cast<float>(o.nuc_pixel_drift_counts_per_min * minutes);
  s.drift_shift = static_cast<std::size_t>(hash_key(key, 6) % (drift_pattern_.size() / 2 + 1));
  s.column.resize(static_cast<std::size_t>(o.width));
  for (int x = 0; x < o.width; ++x) {
    const double a = normal_from_hash(hash_key(key, 1, static_cast<std::uint64_t>(x)));
    const double b = normal_from_hash(hash_key(key, 2, static_cast<std::uint64_t>(x)));
    double c = o.fpn_col_counts * (0.8 * a + 0.6 * b * drift);
    if (column_drift > 0) c += column_drift * normal_from_hash(hash_key(key, 5, static_cast<std::uint64_t>(x)));
    s.column[static_cast<std::size_t>(x)] = static_cast<float>(c);
  }
  if (camera == 1) {
    s.gain = static_cast<float>(o.right_gain);
    s.offset += o.right_offset_counts;
  }
  s.row.resize(static_cast<std::size_t>(o.height));
  for (int y = 0; y < o.height; ++y)
    s.row[static_cast<std::size_t>(y)] = static_cast<float>(
        o.fpn_row_counts * (0.8 * normal_from_hash(hash_key(key, 3, static_cast<std::uint64_t>(y))) +
                            0.6 * drift * normal_from_hash(hash_key(key, 4, static_cast<std::uint64_t>(y)))));
  s.noise_key = hash_key(o.seed, static_cast<std::uint64_t>(frame), static_cast<std::uint64_t>(camera), 0x7e);
  return s;
}

void Simulator::tile_candidates(int camera, const std::vector<Scene::Projection>& objects, int tile_index,
                                std::vector<int>& candidates) const {
  // Only objects whose projection overlaps the rays of this tile can be hit.
  const cv::Vec4f& tile = tile_bounds_[camera][static_cast<std::size_t>(tile_index)];
  candidates.clear();
  for (const Scene::Projection& p : objects) {
    const cv::Vec4f& b = p.bounds;
    if (b[0] <= tile[1] && tile[0] <= b[1] && b[2] <= tile[3] && tile[2] <= b[3] &&
        std::find(candidates.begin(), candidates.end(), p.id) == candidates.end())
      candidates.push_back(p.id);
  }
}

Simulator::FrameView Simulator::frame_view(int camera, int frame) const {
  FrameView v;
  v.camera = camera;
  v.t_s = capture_time_s(camera, frame);
  camera_pose(camera, v.t_s, v.R, v.C);
  v.R_f = cv::Matx33f(v.R);
  v.C_f = cv::Vec3f(v.C);
  scene_.project_objects(v.R, v.C, v.objects);
  return v;
}

void Simulator::render_scene_band(const FrameView& view, Shading shading, cv::Mat& counts, int band) const {
  const SimOptions& o = options_;
  const int camera = view.camera;
  const double t = view.t_s;
  const cv::Matx33d& R = view.R;
  const cv::Vec3d& C = view.C;
  const std::vector<double>& rays = rays_[camera];
  std::vector<int> candidates;
  const int tiles_x = (o.width + kCullTile - 1) / kCullTile;
  const int y0 = band * kCullTile, y1 = std::min(o.height, y0 + kCullTile);
  for (int tx = 0; tx < tiles_x; ++tx) {
    const int x0 = tx * kCullTile, x1 = std::min(o.width, x0 + kCullTile);
    tile_candidates(camera, view.objects, band * tiles_x + tx, candidates);
    for (int y = y0; y < y1; ++y) {
      auto* dst = counts.ptr<float>(y);
      auto per_pixel = [&](int x) {
        const std::size_t i = static_cast<std::size_t>(y) * o.width + x;
        const cv::Vec3d dir = R * cv::Vec3d(rays[2 * i], rays[2 * i + 1], 1.0);
        const Hit h = scene_.cast(C, dir, candidates);
        const double T = h.valid ? scene_.apparent_temperature(C, dir, h, t) : 15.0;
        dst[x] = static_cast<float>(o.counts_at_15c + o.counts_per_c * (T - 15.0));
      };
      // Packets of 8 (AVX2) where the CPU has it, else of 4; an 8-packet
      // that is not on one face is tried as two 4-packets, so that every
      // pixel gets the same bits either way.
      auto packet = [&](int x, int lanes) {
        return render_packet(view, lanes, candidates, static_cast<std::size_t>(y) * o.width + x, dst + x);
      };
      auto quad = [&](int x) {
        if (!packet(x, 4))
          for (int k = 0; k < 4; ++k) per_pixel(x + k);
      };
      int x = x0;
      if (shading == Shading::Packets && cpu_has_avx2())
        for (; x + 8 <= x1; x += 8)
          if (!packet(x, 8)) {
            quad(x);
            quad(x + 4);
          }
      if (shading != Shading::PerPixel)
        for (; x + 4 <= x1; x += 4) quad(x);
      for (; x < x1; ++x) per_pixel(x);
    }
  }
}

cv::Mat Simulator::motion_field(const FrameView& view) const {
  const SimOptions& o = options_;
  const double span_s = kMotionSpans * o.thermal_time_constant_ms * 1e-3;
  const int cols = (o.width - 1 + kMotionGrid - 1) / kMotionGrid + 1, rows = (o.height - 1 + kMotionGrid - 1) / kMotionGrid + 1;
  cv::Mat grid(rows, cols, CV_32FC2);
  cv::Matx33d R_then;
  cv::Vec3d C_then;
  camera_pose(view.camera, view.t_s - span_s, R_then, C_then);
  const CameraModel& cam = view.camera == 0 ? calibration_.left : calibration_.right;
  const int tiles_x = (o.width + kCullTile - 1) / kCullTile;
  parallel_for(rows, o.threads, [&](int gy) {
    std::vector<int> candidates;
    for (int gx = 0; gx < cols; ++gx) {
      const int x = std::min(gx * kMotionGrid, o.width - 1), y = std::min(gy * kMotionGrid, o.height - 1);
      const std::size_t i = static_cast<std::size_t>(y) * o.width + x;
      const cv::Vec3d ray(rays_[view.camera][2 * i], rays_[view.camera][2 * i + 1], 1.0);
      tile_candidates(view.camera, view.objects, (y / kCullTile) * tiles_x + x / kCullTile, candidates);
      const Hit h = scene_.cast(view.C, view.R * ray, candidates);
      // Where nothing is hit, the point is far: only the rotation moves it.
      const cv::Vec3d X = h.valid ? h.point : view.C + 1e3 * (view.R * ray);
      const cv::Vec3d p = R_then.t() * (X - C_then);
      cv::Vec2f d(0.0f, 0.0f);
      if (p[2] > 0.05) {
        const cv::Vec2d q = distort(cam.distortion, p[0] / p[2], p[1] / p[2]);
        const double u = cam.K(0, 0) * q[0] + cam.K(0, 2), v = cam.K(1, 1) * q[1] + cam.K(1, 2);
        // What the pixel saw span_s ago is where the point seen at (u, v)
        // then is now: to first order at (x, y) + ((x, y) - (u, v)).
        d = cv::Vec2f(static_cast<float>(x - u), static_cast<float>(y - v));
      }
      grid.at<cv::Vec2f>(gy, gx) = d;
    }
  });
  return grid;
}

bool Simulator::render_packet(const FrameView& view, int lanes, const std::vector<int>& candidates, std::size_t pixel,
                              float* out) const {
  const FloatRays& rays = float_rays_[view.camera];
  const float *x = &rays.x[pixel], *y = &rays.y[pixel], *length = &rays.length[pixel];
  float T[8];
  const bool done = lanes == 8 ? scene_.packet_temperatures8(view.R_f, view.C_f, x, y, length, candidates, view.t_s, T)
                               : scene_.packet_temperatures4(view.R_f, view.C_f, x, y, length, candidates, view.t_s, T);
  if (!done) return false;
  const auto at_15c = static_cast<float>(options_.counts_at_15c), per_c = static_cast<float>(options_.counts_per_c);
  for (int k = 0; k < lanes; ++k) out[k] = at_15c + per_c * (T[k] - 15.0f);
  return true;
}

void Simulator::blur_band(int camera, const cv::Mat& in, cv::Mat& out, int band) const {
  const std::vector<float>& psf = psf_[camera];
  const int radius = static_cast<int>(psf.size() / 2);
  const int w = in.cols;
  for (int y = band * kCullTile; y < std::min(in.rows, (band + 1) * kCullTile); ++y) {
    const float* src = in.ptr<float>(y);
    float* dst = out.ptr<float>(y);
    auto blurred_at = [&](int x) {  // border pixels repeat the edge
      float sum = 0.0f;
      for (int k = -radius; k <= radius; ++k)
        sum += psf[static_cast<std::size_t>(k + radius)] * src[std::clamp(x + k, 0, w - 1)];
      return sum;
    };
    const int inner_end = std::max(radius, w - radius);
    for (int x = 0; x < std::min(radius, w); ++x) dst[x] = blurred_at(x);
    // The interior without clamping, tap by tap across the row: the same
    // order of additions per pixel (so the same bits), and loops over x
    // that the compiler vectorises.
    for (int x = radius; x < inner_end; ++x) dst[x] = 0.0f;
    for (int k = 0; k <= 2 * radius; ++k) {
      const float weight = psf[static_cast<std::size_t>(k)];
      const float* shifted = src + k - radius;
      for (int x = radius; x < inner_end; ++x) dst[x] += weight * shifted[x];
    }
    for (int x = std::max(radius, inner_end); x < w; ++x) dst[x] = blurred_at(x);
  }
}

void Simulator::correlated_noise(int camera, int frame, cv::Mat& noise) const {
  const SimOptions& o = options_;
  if (o.correlated_noise_counts <= 0.0) {
    noise.release();
    return;
  }
  const std::uint64_t key =
      hash_key(o.seed, static_cast<std::uint64_t>(frame), static_cast<std::uint64_t>(camera), 0x7f);
  thread_local cv::Mat white_buffer;
  cv::Mat& white_noise = white_buffer;
  white_noise.create(o.height, o.width, CV_32FC1);
  auto* white = white_noise.ptr<float>();
  const std::size_t n = static_cast<std::size_t>(o.width) * static_cast<std::size_t>(o.height);
  for (std::size_t i = 0; i < n; ++i) white[i] = fast_normal_from_hash(mix64(key + i));
  // Filtered white noise of unit variance has variance sum(g_i g_j)^2 =
  // (sum g^2)^2 for the separable kernel g, so that scale restores the std.
  const double sigma = o.correlated_noise_px;
  const int radius = static_cast<int>(std::ceil(3.0 * sigma));
  const cv::Mat g = cv::getGaussianKernel(2 * radius + 1, sigma, CV_32F);
  const double energy = g.dot(g);
  cv::sepFilter2D(white_noise, noise, CV_32F, g, g, cv::Point(-1, -1), 0.0, cv::BORDER_REFLECT_101);
  noise *= o.correlated_noise_counts / energy;
}

void Simulator::sensor_band(int camera, const SensorState& s, const cv::Mat& counts, const cv::Mat& correlated,
                            cv::Mat& out, int band) const {
  const SimOptions& o = options_;
  const std::vector<float>& psf = psf_[camera];
  const int radius = static_cast<int>(psf.size() / 2);
  const float* correlated_counts = correlated.empty() ? nullptr : correlated.ptr<float>();
  std::vector<float> line(static_cast<std::size_t>(o.width));
  for (int y = band * kCullTile; y < std::min(o.height, (band + 1) * kCullTile); ++y) {
    // The vertical half of the optics' blur, then the detector.
    const float* src[16];
    for (int k = -radius; k <= radius; ++k) src[k + radius] = counts.ptr<float>(std::clamp(y + k, 0, o.height - 1));
    auto* dst = out.ptr<std::uint16_t>(y);
    const float row = s.row[static_cast<std::size_t>(y)] + static_cast<float>(s.offset);
    const float noise = static_cast<float>(o.temporal_noise_counts);
    // Tap by tap across the row (vectorised; per pixel the same order of additions).
    std::fill(line.begin(), line.end(), 0.0f);
    for (int k = 0; k <= 2 * radius; ++k) {
      const float weight = psf[static_cast<std::size_t>(k)];
      const float* tap = src[k];
      for (int x = 0; x < o.width; ++x) line[static_cast<std::size_t>(x)] += weight * tap[x];
    }
    const auto reference = static_cast<float>(o.counts_at_15c);
    for (int x = 0; x < o.width; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * o.width + x;
      float value = line[static_cast<std::size_t>(x)];
      if (s.gain != 1.0f) value = reference + s.gain * (value - reference);
      value += row + s.column[static_cast<std::size_t>(x)] - vignetting_[camera][i];
      if (s.pixel_drift > 0.0f) value += s.pixel_drift * drift_pattern_[s.drift_shift + i];
      value += noise * fast_normal_from_hash(mix64(s.noise_key + i));  // SplitMix64 of a counter
      if (correlated_counts) value += correlated_counts[i];
      // 14-bit data shifted to 16 bits (sec. 4.1).
      const auto c14 = static_cast<int>(std::clamp(value * 0.25f + 0.5f, 0.0f, 16383.5f));  // rounded, >= 0
      dst[x] = static_cast<std::uint16_t>(c14 * 4);
    }
  }
  const std::size_t first = static_cast<std::size_t>(band) * kCullTile * o.width;
  const std::size_t end = std::min(static_cast<std::size_t>(o.height), static_cast<std::size_t>(band + 1) * kCullTile) *
                          static_cast<std::size_t>(o.width);
  for (const DeadPixel& d : dead_[camera])
    if (d.index >= first && d.index < end) out.ptr<std::uint16_t>()[d.index] = d.value;
}

cv::Mat Simulator::render(int camera, int frame, Shading shading) const {
  const SimOptions& o = options_;
  const int bands = (o.height + kCullTile - 1) / kCullTile;
  // Scene radiance in counts, the time constant's smear along the motion,
  // the optics' blur (rows here, columns in the sensor pass), then the
  // detector: passes over bands of rows.
  // The float images are kept per calling thread: allocating them anew
  // cost page faults on every image.
  // (References: a lambda on a worker thread naming a thread_local would get that thread's.)
  thread_local cv::Mat counts_buffer, blurred_buffer, smeared_buffer;
  cv::Mat &counts = counts_buffer, &blurred = blurred_buffer, &smeared = smeared_buffer;
  counts.create(o.height, o.width, CV_32FC1);
  blurred.create(o.height, o.width, CV_32FC1);
  const FrameView view = frame_view(camera, frame);
  const bool smear = o.thermal_time_constant_ms > 0.0;
  parallel_for(bands, o.threads, [&](int band) {
    render_scene_band(view, shading, counts, band);
    if (!smear) blur_band(camera, counts, blurred, band);
  });
  if (smear) {
    static const SmearSettings settings = smear_settings(kMotionGrid, kMotionTaps, kMotionSpans, kStillPx, kPxPerTap);
    const cv::Mat field = motion_field(view);
    thread_local cv::Mat padded_buffer;
    cv::Mat& padded = padded_buffer;
    pad_for_smear(counts, padded);
    smeared.create(o.height, o.width, CV_32FC1);
    parallel_for(bands, o.threads, [&](int band) {
      smear_rows(padded, field, settings, smeared, band * kCullTile, std::min(o.height, (band + 1) * kCullTile));
      blur_band(camera, smeared, blurred, band);
    });
  }
  const SensorState sensor = sensor_state(camera, frame);
  thread_local cv::Mat correlated_buffer;
  cv::Mat& correlated = correlated_buffer;
  correlated_noise(camera, frame, correlated);
  cv::Mat out(o.height, o.width, CV_16UC1);
  parallel_for(bands, o.threads, [&](int band) { sensor_band(camera, sensor, blurred, correlated, out, band); });
  return out;
}

StereoFrame Simulator::render_pair(int frame) const {
  StereoFrame pair;
  pair.t_ns = frame_stamp_ns(frame);
  pair.index = static_cast<std::size_t>(frame);
  for (int c = 0; c < 2; ++c) {
    Frame& f = c == 0 ? pair.left : pair.right;
    f.t_ns = pair.t_ns;
    f.raw16 = render(c, frame);
    f.source_bit_depth = 16;
  }
  return pair;
}

cv::Mat Simulator::render_depth(int camera, int frame) const {
  const SimOptions& o = options_;
  cv::Mat depth(o.height, o.width, CV_32FC1, cv::Scalar(0));
  const FrameView view = frame_view(camera, frame);
  // Tiles culled as in render().
  const int bands = (o.height + kCullTile - 1) / kCullTile, tiles_x = (o.width + kCullTile - 1) / kCullTile;
  parallel_for(bands, o.threads, [&](int band) {
    std::vector<int> candidates;
    for (int tx = 0; tx < tiles_x; ++tx) {
      tile_candidates(camera, view.objects, band * tiles_x + tx, candidates);
      for (int y = band * kCullTile; y < std::min(o.height, (band + 1) * kCullTile); ++y)
        for (int x = tx * kCullTile; x < std::min(o.width, (tx + 1) * kCullTile); ++x) {
          const std::size_t i = static_cast<std::size_t>(y) * o.width + x;
          const Hit h =
              scene_.cast(view.C, view.R * cv::Vec3d(rays_[camera][2 * i], rays_[camera][2 * i + 1], 1.0), candidates);
          if (h.valid) depth.at<float>(y, x) = static_cast<float>(h.depth);
        }
    }
  });
  return depth;
}

ImuTruth Simulator::imu_truth(double t_true_s) const {
  const CameraState s = trajectory_.state(t_true_s);
  ImuTruth m;
  m.R_wi = s.R_wc * R_ci_;
  const cv::Vec3d w = s.omega_c;
  m.position = s.position + s.R_wc * t_ci_;
  m.velocity = s.velocity + s.R_wc * cross(w, t_ci_);
  const cv::Vec3d a = s.acceleration + s.R_wc * (cross(s.omega_dot_c, t_ci_) + cross(w, cross(w, t_ci_)));
  m.gyro = R_ci_.t() * w;
  m.accel = m.R_wi.t() * (a - cv::Vec3d(0, 0, -kGravity));
  return m;
}

std::vector<ImuSample> Simulator::imu_samples(bool noisy, std::vector<ImuBias>* biases) const {
  const SimOptions& o = options_;
  const double dt = 1.0 / o.imu_rate_hz;
  const double t0 = frame_time_s(0), t1 = frame_time_s(frames_ - 1);
  Rng rng(o.seed * 7 + 0x1b0);
  cv::Vec3d bg, ba;
  for (int k = 0; k < 3; ++k) {
    bg[k] = o.gyro_bias_init * rng.normal();
    ba[k] = o.accel_bias_init * rng.normal();
  }
  const double sg = o.gyro_noise_density * std::sqrt(o.imu_rate_hz),
               sa = o.accel_noise_density * std::sqrt(o.imu_rate_hz);
  const double wg = o.gyro_random_walk * std::sqrt(dt), wa = o.accel_random_walk * std::sqrt(dt);
  std::vector<ImuSample> samples;
  const auto first = static_cast<long long>(std::ceil(t0 * o.imu_rate_hz));
  const auto last = static_cast<long long>(std::floor(t1 * o.imu_rate_hz));
  for (long long k = first; k <= last; ++k) {
    const double t = static_cast<double>(k) * dt;
    const ImuTruth truth = imu_truth(t - o.imu_time_offset_s);
    ImuSample s;
    s.t_ns = kStartNs + static_cast<TimestampNs>(std::llround(t * 1e9));
    s.gyro = truth.gyro;
    s.accel = truth.accel;
    if (biases) biases->push_back(noisy && o.imu_noise ? ImuBias{bg, ba} : ImuBias{});
    if (noisy && o.imu_noise) {
      for (int a = 0; a < 3; ++a) {
        // The defective axis of sec. 5.2.2: far more noise and drift.
        const bool faulty = a == o.imu_faulty_axis;
        s.gyro[a] += bg[a] + sg * rng.normal();
        s.accel[a] += ba[a] + sa * (faulty ? 30.0 : 1.0) * rng.normal();
        bg[a] += wg * rng.normal();
        ba[a] += wa * (faulty ? 2000.0 : 1.0) * rng.normal();
      }
    }
    samples.push_back(s);
  }
  return samples;
}

std::vector<BodyState> Simulator::body_groundtruth() const {
  std::vector<ImuBias> biases;
  const std::vector<ImuSample> samples = imu_samples(true, &biases);
  std::vector<BodyState> states;
  states.reserve(samples.size());
  for (std::size_t k = 0; k < samples.size(); ++k) {
    // The stamp is on the camera clock: the truth at that true instant.
    const ImuTruth truth = imu_truth(static_cast<double>(samples[k].t_ns - kStartNs) * 1e-9);
    BodyState s;
    s.t_ns = samples[k].t_ns;
    s.position = truth.position;
    s.quaternion_wxyz = quaternion_wxyz(truth.R_wi);
    s.velocity = truth.velocity;
    s.gyro_bias = biases[k].gyro;
    s.accel_bias = biases[k].accel;
    s.has_velocity = s.has_bias = true;
    states.push_back(s);
  }
  return states;
}

std::vector<std::pair<int, int>> Simulator::loop_closures() const {
  const SimOptions& o = options_;
  std::vector<cv::Vec3d> pos(static_cast<std::size_t>(frames_));
  std::vector<cv::Vec3d> fwd(static_cast<std::size_t>(frames_));
  for (int i = 0; i < frames_; ++i) {
    const CameraState s = trajectory_.state(frame_time_s(i));
    pos[static_cast<std::size_t>(i)] = s.position;
    fwd[static_cast<std::size_t>(i)] = s.R_wc * cv::Vec3d(0, 0, 1);
  }
  const double cos_max = std::cos(o.loop_max_heading_deg * M_PI / 180.0);
  std::vector<std::pair<int, int>> loops;
  // For each frame, the nearest earlier frame that is old enough, if near enough.
  for (int j = 0; j < frames_; ++j) {
    int best = -1;
    double best_d = o.loop_max_distance_m;
    for (int i = 0; i < j; ++i) {
      if (frame_time_s(j) - frame_time_s(i) < o.loop_min_separation_s) break;
      const auto a = static_cast<std::size_t>(i), b = static_cast<std::size_t>(j);
      const double d = cv::norm(pos[a] - pos[b]);
      if (d <= best_d && fwd[a].dot(fwd[b]) >= cos_max) {
        best_d = d;
        best = i;
      }
    }
    if (best >= 0) loops.emplace_back(best, j);
  }
  return loops;
}

Json Simulator::scene_json() const {
  Json ffc = Json::array();
  for (const FfcEvent& e : ffc_)
    ffc.push_back({{"camera", e.camera},
                   {"t_start_ns", kStartNs + static_cast<TimestampNs>(std::llround(e.t_start_s * 1e9))},
                   {"duration_s", e.duration_s},
                   {"offset_jump_counts", e.offset_jump_counts},
                   {"first_frozen_pair", e.first_frame},
                   {"frozen_pairs", e.frame_count}});
  Json loops = Json::array();
  for (auto [i, j] : loop_closures()) loops.push_back({i, j});
  Json j = scene_.to_json();
  j["schema"] = 1;
  j["generator"] = "firebot simulate";
  j["preset"] = options_.preset;
  j["seed"] = static_cast<long long>(options_.seed);
  j["heat_level"] = to_string(options_.heat);
  j["frames"] = frames_;
  j["duration_s"] = frame_time_s(frames_ - 1) - frame_time_s(0);
  j["groundtruth_frame"] =
      "mav0/state_groundtruth_estimate0/data.csv: body = imu0 at the IMU rate (EuRoC columns: pose, world velocity, "
      "true biases), stamped in the camera clock (true time, without imu_time_offset_s); groundtruth.tum: cam0 at "
      "the image stamps; T_BS of cam0/cam1 = the camera in the body frame; world: x along the garage, z up";
  j["imu_time_offset_s"] = options_.imu_time_offset_s;
  j["ffc_events"] = ffc;
  j["loop_closures"] = loops;
  j["options"] = to_json(options_);
  j["options"].erase("threads");  // changes the speed only, never the output
  return j;
}

void Simulator::write(const fs::path& root, const std::function<void(int, int)>& progress) const {
  AslWriter writer(root);
  writer.write_calibration(written_calibration(calibration_, options_));
  if (has_calibration_error(options_)) {
    // The error is what a user's calibration would have; the truth stays at hand.
    fs::create_directories(root / "truth");
    write_euroc_camera(root / "truth" / "cam0_sensor.yaml", calibration_.left, "true left camera (rendered)");
    write_euroc_camera(root / "truth" / "cam1_sensor.yaml", calibration_.right, "true right camera (rendered)");
  }
  writer.write_imu_model(imu_model());
  for (const ImuSample& s : imu_samples(true)) writer.add_imu(s);
  std::vector<PoseStamped> poses;
  for (int i = 0; i < frames_; ++i) {
    const CameraState s = trajectory_.state(frame_time_s(i));
    poses.push_back({frame_stamp_ns(i), s.position, quaternion_wxyz(s.R_wc)});
  }
  writer.write_camera_groundtruth(poses);
  writer.write_body_groundtruth(body_groundtruth());
  const fs::path depth_dir = root / "mav0" / "depth0" / "data";
  if (options_.depth_every > 0) fs::create_directories(depth_dir);

  // Rendering runs on all cores while the previous pair is compressed and
  // written on one background task; memory stays at two pairs.
  cv::Mat last[2];
  std::future<void> pending;
  for (int i = 0; i < frames_; ++i) {
    cv::Mat images[2];
    for (int cam = 0; cam < 2; ++cam) images[cam] = frozen(cam, i) && !last[cam].empty() ? last[cam] : render(cam, i);
    if (pending.valid()) pending.get();
    const TimestampNs t = frame_stamp_ns(i);
    cv::Mat depth;
    if (options_.depth_every > 0 && i % options_.depth_every == 0) depth = render_depth(0, i);
    pending = std::async(std::launch::async, [&writer, t, left = images[0], right = images[1], depth, depth_dir] {
      writer.add_image(0, t, left);
      writer.add_image(1, t, right);
      if (!depth.empty()) {
        cv::Mat mm;
        depth.convertTo(mm, CV_16UC1, 1000.0);
        const fs::path file = depth_dir / (std::to_string(t) + ".png");
        write_png(file, mm);
      }
    });
    last[0] = images[0];
    last[1] = images[1];
    if (progress) progress(i + 1, frames_);
  }
  if (pending.valid()) pending.get();
  writer.flush();
  const fs::path scene_file = root / "scene.json";
  std::ofstream out(scene_file);
  out << scene_json().dump(2) << '\n';
  if (!out) throw DataError(scene_file, "cannot write");
  if (options_.drive == Drive::CalibRotation) {
    const fs::path truth_file = root / "truth.json";
    std::ofstream truth(truth_file);
    truth << cam_imu_truth_json().dump(2) << '\n';
    if (!truth) throw DataError(truth_file, "cannot write");
  }
}

Json Simulator::cam_imu_truth_json() const {
  auto rows = [](const auto& M, int n, int m) {
    Json j = Json::array();
    for (int r = 0; r < n; ++r) {
      Json row = Json::array();
      for (int c = 0; c < m; ++c) row.push_back(M(r, c));
      j.push_back(row);
    }
    return j;
  };
  return {{"what", "camera-IMU truth of this recording (`firebot calib cam-imu` estimates R_cam0_imu and the offset)"},
          {"R_cam0_imu", rows(R_ci_, 3, 3)},
          {"t_cam0_imu_m", {t_ci_[0], t_ci_[1], t_ci_[2]}},
          {"T_BS_cam0", rows(T_imu_cam0(), 4, 4)},
          {"imu_time_offset_s", options_.imu_time_offset_s},
          {"thermal_time_constant_ms", options_.thermal_time_constant_ms},
          {"note",
           "R_cam0_imu maps IMU axes to cam0 axes (p_cam0 = R p_imu + t, eqs. 52-53); an IMU sample stamped t "
           "measures the motion at t - imu_time_offset_s; the images lag the scene by about the thermal time "
           "constant as well, so the offset between image content and IMU stamps is about imu_time_offset_s - "
           "thermal_time_constant_ms"}};
}

}  // namespace firebot::sim
