#include "datasets/sim/sim_trajectory.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "datasets/sim/sim_random.h"
#include "datasets/sim/sim_scene.h"

namespace firebot::sim {
namespace {

// Quintic Hermite basis on s in [0, 1] with zero second derivative at both
// ends: value, first and second derivative with respect to s.
struct Hermite5 {
  double h0, h1, h2, h3;      // p0, m0, p1, m1 weights
  double d0, d1, d2, d3;      // first derivatives
  double e0, e1, e2, e3;      // second derivatives
};

Hermite5 hermite5(double s) {
  const double s2 = s * s, s3 = s2 * s, s4 = s3 * s, s5 = s4 * s;
  Hermite5 h{};
  h.h0 = 1 - 10 * s3 + 15 * s4 - 6 * s5;
  h.h1 = s - 6 * s3 + 8 * s4 - 3 * s5;
  h.h3 = -4 * s3 + 7 * s4 - 3 * s5;
  h.h2 = 10 * s3 - 15 * s4 + 6 * s5;
  h.d0 = -30 * s2 + 60 * s3 - 30 * s4;
  h.d1 = 1 - 18 * s2 + 32 * s3 - 15 * s4;
  h.d3 = -12 * s2 + 28 * s3 - 15 * s4;
  h.d2 = 30 * s2 - 60 * s3 + 30 * s4;
  h.e0 = -60 * s + 180 * s2 - 120 * s3;
  h.e1 = -36 * s + 96 * s2 - 60 * s3;
  h.e3 = -24 * s + 84 * s2 - 60 * s3;
  h.e2 = 60 * s - 180 * s2 + 120 * s3;
  return h;
}

struct Waypoint {
  double x, y;
  double speed;     // 0 = stop here
  bool reverse;     // the segment that ends here is driven backwards
  double yaw_turn;  // > 0: turn in place by this (signed, rad) after arriving
};

double wrap_angle(double a) {
  while (a > M_PI) a -= 2 * M_PI;
  while (a < -M_PI) a += 2 * M_PI;
  return a;
}

// Key poses from waypoints: the heading at a key is the mean direction of the
// segments around it (flipped when reversing), the time of a segment is its
// length over the mean speed at its ends.
std::vector<KeyPose> keys_from_waypoints(const std::vector<Waypoint>& w, double initial_yaw) {
  std::vector<KeyPose> keys;
  double t = 0.0;
  double yaw = initial_yaw;
  for (std::size_t i = 0; i < w.size(); ++i) {
    KeyPose k;
    k.x = w[i].x;
    k.y = w[i].y;
    double dir_in = std::nan(""), dir_out = std::nan("");
    if (i > 0) dir_in = std::atan2(w[i].y - w[i - 1].y, w[i].x - w[i - 1].x) + (w[i].reverse ? M_PI : 0.0);
    if (i + 1 < w.size()) dir_out = std::atan2(w[i + 1].y - w[i].y, w[i + 1].x - w[i].x) + (w[i + 1].reverse ? M_PI : 0.0);
    double heading = yaw;
    if (!std::isnan(dir_in) && !std::isnan(dir_out) && w[i].speed > 0)
      heading = dir_in + 0.5 * wrap_angle(dir_out - dir_in);
    else if (!std::isnan(dir_in))
      heading = dir_in;
    else if (!std::isnan(dir_out))
      heading = dir_out;
    yaw = yaw + wrap_angle(heading - yaw);  // unwrapped
    k.yaw = yaw;
    const double sign = (i + 1 < w.size() && w[i + 1].reverse) || (i + 1 == w.size() && w[i].reverse) ? -1.0 : 1.0;
    k.vx = sign * w[i].speed * std::cos(yaw);
    k.vy = sign * w[i].speed * std::sin(yaw);
    if (i > 0) {
      const double length = std::hypot(w[i].x - w[i - 1].x, w[i].y - w[i - 1].y);
      const double mean_speed = std::max(0.2, 0.5 * (w[i].speed + w[i - 1].speed));
      // A quintic from rest covers its chord at 15/8 of the mean speed: allow for it.
      const double factor = (w[i].speed == 0 || w[i - 1].speed == 0) ? 1.4 : 1.0;
      t += factor * length / mean_speed;
    }
    k.t = t;
    keys.push_back(k);
    if (w[i].yaw_turn != 0.0) {  // turn in place at 0.35 rad/s mean
      KeyPose turned = k;
      turned.vx = turned.vy = 0;
      keys.back().vx = keys.back().vy = 0;
      yaw += w[i].yaw_turn;
      turned.yaw = yaw;
      t += std::abs(w[i].yaw_turn) / 0.35;
      turned.t = t;
      keys.push_back(turned);
    }
  }
  // Yaw rates: central differences of the key yaws, zero where the vehicle stops.
  for (std::size_t i = 1; i + 1 < keys.size(); ++i) {
    const bool stopped = keys[i].vx == 0 && keys[i].vy == 0;
    if (stopped) continue;
    keys[i].yaw_rate = (keys[i + 1].yaw - keys[i - 1].yaw) / (keys[i + 1].t - keys[i - 1].t);
  }
  return keys;
}

}  // namespace

cv::Matx33d vehicle_from_camera() {
  // Columns: camera x (right) = vehicle -y, camera y (down) = vehicle -z,
  // camera z (forward) = vehicle x.
  return cv::Matx33d(0, 0, 1, -1, 0, 0, 0, -1, 0);
}

cv::Vec4d quaternion_wxyz(const cv::Matx33d& R) {
  // Shepperd's method: pick the largest diagonal combination for stability.
  const double tr = R(0, 0) + R(1, 1) + R(2, 2);
  cv::Vec4d q;
  if (tr > 0) {
    const double s = std::sqrt(tr + 1.0) * 2;
    q = {0.25 * s, (R(2, 1) - R(1, 2)) / s, (R(0, 2) - R(2, 0)) / s, (R(1, 0) - R(0, 1)) / s};
  } else if (R(0, 0) > R(1, 1) && R(0, 0) > R(2, 2)) {
    const double s = std::sqrt(1.0 + R(0, 0) - R(1, 1) - R(2, 2)) * 2;
    q = {(R(2, 1) - R(1, 2)) / s, 0.25 * s, (R(0, 1) + R(1, 0)) / s, (R(0, 2) + R(2, 0)) / s};
  } else if (R(1, 1) > R(2, 2)) {
    const double s = std::sqrt(1.0 + R(1, 1) - R(0, 0) - R(2, 2)) * 2;
    q = {(R(0, 2) - R(2, 0)) / s, (R(0, 1) + R(1, 0)) / s, 0.25 * s, (R(1, 2) + R(2, 1)) / s};
  } else {
    const double s = std::sqrt(1.0 + R(2, 2) - R(0, 0) - R(1, 1)) * 2;
    q = {(R(1, 0) - R(0, 1)) / s, (R(0, 2) + R(2, 0)) / s, (R(1, 2) + R(2, 1)) / s, 0.25 * s};
  }
  if (q[0] < 0) q = -q;  // unique sign: w >= 0
  return q / cv::norm(q);
}

Trajectory::Trajectory(const SimOptions& options, std::vector<KeyPose> keys)
    : keys_(std::move(keys)),
      stationary_s_(options.stationary_start_s),
      shake_mps2_(options.imu_vibration_mps2),
      height_(options.camera_height_m),
      vib_rad_(options.vibration_deg * M_PI / 180.0),
      hand_held_(options.drive == Drive::CalibRotation) {
  if (keys_.size() < 2) throw ConfigError("simulate: a drive needs at least two key poses");
  Rng rng(options.seed ^ 0x7261'6a65'6374ULL);
  for (double& p : phase_) p = rng.uniform(0.0, 2 * M_PI);
}

Trajectory::Planar Trajectory::planar(double t) const {
  t = std::clamp(t, 0.0, drive_duration());
  std::size_t i = 1;
  while (i + 1 < keys_.size() && keys_[i].t < t) ++i;
  const KeyPose& a = keys_[i - 1];
  const KeyPose& b = keys_[i];
  const double T = b.t - a.t;
  const double s = (t - a.t) / T;
  const Hermite5 h = hermite5(s);
  auto eval = [&](double p0, double m0, double p1, double m1, double& v, double& dv, double& ddv) {
    v = h.h0 * p0 + h.h1 * m0 * T + h.h2 * p1 + h.h3 * m1 * T;
    dv = (h.d0 * p0 + h.d1 * m0 * T + h.d2 * p1 + h.d3 * m1 * T) / T;
    ddv = (h.e0 * p0 + h.e1 * m0 * T + h.e2 * p1 + h.e3 * m1 * T) / (T * T);
  };
  Planar p{};
  eval(a.x, a.vx, b.x, b.vx, p.x, p.dx, p.ddx);
  eval(a.y, a.vy, b.y, b.vy, p.y, p.dy, p.ddy);
  eval(a.yaw, a.yaw_rate, b.yaw, b.yaw_rate, p.yaw, p.dyaw, p.ddyaw);
  return p;
}

// Vibration: roll and pitch are sums of two sines (a few Hz), so their rates
// are exact too. Returns angles and rates.
namespace {
struct Vibration {
  double roll, pitch, droll, dpitch, bob, dbob, ddbob;
};
Vibration vibration(double t, double amp, const double* phase) {
  const double w1 = 2 * M_PI * 1.3, w2 = 2 * M_PI * 2.1, w3 = 2 * M_PI * 0.9;
  Vibration v{};
  v.roll = amp * (0.6 * std::sin(w1 * t + phase[0]) + 0.4 * std::sin(w2 * t + phase[1]));
  v.droll = amp * (0.6 * w1 * std::cos(w1 * t + phase[0]) + 0.4 * w2 * std::cos(w2 * t + phase[1]));
  v.pitch = amp * (0.7 * std::sin(w3 * t + phase[2]) + 0.3 * std::sin(w1 * t + phase[3]));
  v.dpitch = amp * (0.7 * w3 * std::cos(w3 * t + phase[2]) + 0.3 * w1 * std::cos(w1 * t + phase[3]));
  const double bob_amp = 0.1 * amp;  // metres per radian of vibration: ~0.3 mm
  v.bob = bob_amp * std::sin(w2 * t + phase[2]);
  v.dbob = bob_amp * w2 * std::cos(w2 * t + phase[2]);
  v.ddbob = -bob_amp * w2 * w2 * std::sin(w2 * t + phase[2]);
  return v;
}

// The hand's roll and pitch (calib_rotation): slower sines than the
// vibration's (0.3-0.8 Hz, periods of a hand's sway), at frequencies with no
// common period, so that |omega| over time has one best alignment with the
// IMU's; times a quintic fade-in over the first kFadeS (zero rate and
// acceleration at the start). No bob: the hand keeps the camera in place.
Vibration hand_tilt(double t, double amp, const double* phase) {
  constexpr double kFadeS = 2.0;
  const double s = std::clamp(t / kFadeS, 0.0, 1.0);
  const double fade = s * s * s * (10 - 15 * s + 6 * s * s);
  const double dfade = t < kFadeS ? 30 * s * s * (1 - s) * (1 - s) / kFadeS : 0.0;
  const double w1 = 2 * M_PI * 0.37, w2 = 2 * M_PI * 0.83, w3 = 2 * M_PI * 0.29, w4 = 2 * M_PI * 0.61;
  const double r = 0.6 * std::sin(w1 * t + phase[0]) + 0.4 * std::sin(w2 * t + phase[1]);
  const double dr = 0.6 * w1 * std::cos(w1 * t + phase[0]) + 0.4 * w2 * std::cos(w2 * t + phase[1]);
  const double p = 0.7 * std::sin(w3 * t + phase[2]) + 0.3 * std::sin(w4 * t + phase[3]);
  const double dp = 0.7 * w3 * std::cos(w3 * t + phase[2]) + 0.3 * w4 * std::cos(w4 * t + phase[3]);
  Vibration v{};
  v.roll = amp * fade * r;
  v.droll = amp * (dfade * r + fade * dr);
  v.pitch = amp * fade * p;
  v.dpitch = amp * (dfade * p + fade * dp);
  return v;
}

// Roll, pitch and their rates: the vibration, or calib_rotation's hand.
Vibration attitude(bool hand_held, double t, double amp, const double* phase) {
  return hand_held ? hand_tilt(t, amp, phase) : vibration(t, amp, phase);
}
}  // namespace

cv::Vec3d Trajectory::vehicle_omega(double t) const {
  const Planar p = planar(t);
  const Vibration v = attitude(hand_held_, t, vib_rad_, phase_);
  // Z-Y-X Euler angles (yaw, pitch, roll) to body rates.
  const double cr = std::cos(v.roll), sr = std::sin(v.roll), cp = std::cos(v.pitch), sp = std::sin(v.pitch);
  return {v.droll - p.dyaw * sp, v.dpitch * cr + p.dyaw * cp * sr, p.dyaw * cp * cr - v.dpitch * sr};
}

CameraState Trajectory::state(double t) const {
  // Without a standstill every t (also before 0, which clamps) is the drive's, as it always was.
  if (stationary_s_ <= 0.0 || t >= stationary_s_) return drive_state(t - stationary_s_);
  // Standing at the drive's first pose, vibration frozen: every rate is zero,
  // so the IMU measures gravity and its noise only. The vibration's rates
  // start with a small step when the drive does (the engine starting).
  CameraState s = drive_state(0.0);
  s.velocity = s.acceleration = s.omega_c = s.omega_dot_c = cv::Vec3d();
  return s;
}

CameraState Trajectory::drive_state(double t) const {
  t = std::clamp(t, 0.0, drive_duration());
  const Planar p = planar(t);
  const Vibration v = attitude(hand_held_, t, vib_rad_, phase_);
  CameraState s;
  s.position = {p.x, p.y, height_ + v.bob};
  s.velocity = {p.dx, p.dy, v.dbob};
  s.acceleration = {p.ddx, p.ddy, v.ddbob};
  if (shake_mps2_ > 0) {
    // a = A sin(w t + phi) per axis, so v = -A/w cos(w t + phi) and
    // p = -A/w^2 sin(w t + phi): position, velocity and the IMU agree.
    const double hz[3] = {23.3, 29.7, 37.1};
    for (int k = 0; k < 3; ++k) {
      const double w = 2 * M_PI * hz[k], phase = w * t + phase_[k + 1];
      s.position[k] -= shake_mps2_ / (w * w) * std::sin(phase);
      s.velocity[k] -= shake_mps2_ / w * std::cos(phase);
      s.acceleration[k] += shake_mps2_ * std::sin(phase);
    }
  }
  const double cy = std::cos(p.yaw), sy = std::sin(p.yaw);
  const double cp = std::cos(v.pitch), sp = std::sin(v.pitch);
  const double cr = std::cos(v.roll), sr = std::sin(v.roll);
  const cv::Matx33d Rz(cy, -sy, 0, sy, cy, 0, 0, 0, 1);
  const cv::Matx33d Ry(cp, 0, sp, 0, 1, 0, -sp, 0, cp);
  const cv::Matx33d Rx(1, 0, 0, 0, cr, -sr, 0, sr, cr);
  const cv::Matx33d R_wv = Rz * Ry * Rx;
  const cv::Matx33d R_vc = vehicle_from_camera();
  s.R_wc = R_wv * R_vc;
  s.omega_c = R_vc.t() * vehicle_omega(t);
  // The angular acceleration only enters the IMU through its ~5 cm lever
  // arm; a central difference of the exact rates is accurate to ~1e-9.
  const double h = 1e-5;
  const double t0 = std::max(0.0, t - h), t1 = std::min(drive_duration(), t + h);
  s.omega_dot_c = t1 > t0 ? R_vc.t() * (vehicle_omega(t1) - vehicle_omega(t0)) * (1.0 / (t1 - t0)) : cv::Vec3d();
  return s;
}

namespace {

// calib_rotation: standing at (6.0, 7.5), facing the central car 5 m ahead
// (with the cars at the south wall and the burning one to the right at the
// sweep's end), the rig turned left and right through irregular angles and
// durations (quintic segments, resting at each end: a hand's sweep), after
// the fade-in of the roll and pitch. Irregular, so that |omega| never
// repeats and its correlation with the IMU's has a single peak. 39.6 s.
std::vector<KeyPose> calib_rotation_keys() {
  constexpr double kX = 6.0, kY = 7.5, kFadeS = 2.0;
  // (yaw relative to facing the car [rad], seconds to get there)
  const double sweeps[][2] = {{0.40, 2.6},  {-0.35, 3.1}, {0.25, 2.2},  {-0.45, 3.4}, {0.30, 2.5},
                              {-0.20, 2.0}, {0.45, 3.3},  {-0.30, 2.7}, {0.15, 1.8},  {-0.40, 3.0},
                              {0.35, 2.9},  {-0.25, 2.3}, {0.40, 3.2},  {0.00, 2.6}};
  std::vector<KeyPose> keys;
  KeyPose k;
  k.x = kX;
  k.y = kY;
  keys.push_back(k);
  k.t = kFadeS;  // yaw rests while roll and pitch fade in
  keys.push_back(k);
  for (const auto& sweep : sweeps) {
    k.t += sweep[1];
    k.yaw = sweep[0];
    keys.push_back(k);
  }
  return keys;
}

}  // namespace

Trajectory make_drive(const SimOptions& o) {
  if (o.drive == Drive::CalibRotation) return Trajectory(o, calib_rotation_keys());
  const double v = o.speed_mps;
  std::vector<Waypoint> w;
  double initial_yaw = 0.0;
  if (o.drive == Drive::Tiny) {
    // 4 s: a gentle forward curve looking across the garage at the barrels and the burning car.
    w = {{4.0, 7.5, 0.0, false, 0.0}, {5.2, 6.9, v, false, 0.0}, {6.3, 6.0, 0.0, false, 0.0}};
    initial_yaw = -0.45;
  } else if (o.drive == Drive::TurnExit) {
    // TSC 3 (the hot run): a wider loop that passes the burning car and the
    // pallets, back past the entry point, then a turn on the spot and out
    // forwards (sec. 5.5.2: the final turn sees only the door and a wall).
    w = {{1.2, 7.5, 0.0, false, 0.0},  {3.5, 7.5, v, false, 0.0},   {6.0, 7.0, v, false, 0.0},
         {7.6, 5.0, v, false, 0.0},    {10.5, 4.9, v, false, 0.0},  {14.5, 4.7, v, false, 0.0},
         {17.0, 6.2, v, false, 0.0},   {16.6, 9.8, v, false, 0.0},  {13.0, 11.0, v, false, 0.0},
         {9.0, 11.2, v, false, 0.0},   {5.8, 10.4, v, false, 0.0},  {4.0, 8.9, v, false, 0.0},
         {4.4, 7.4, v, false, 0.0},    {6.0, 7.0, v, false, 0.0},   {7.6, 5.0, v, false, 0.0},
         {9.6, 4.6, 0.0, false, M_PI * 0.92}, {8.0, 5.1, v, false, 0.0}, {6.0, 7.3, v, false, 0.0},
         {3.5, 7.6, v, false, 0.0},    {1.2, 7.5, 0.0, false, 0.0}};
  } else {
    // Drive in through the door (x = 0), circle the central car, return to
    // the entry point (loop closure), then back out along the path just
    // driven, camera still facing inward (TSC 1-2). The cold run circles
    // counter-clockwise (south side first), the warm run clockwise (north
    // side first), so that the two drives see the garage in another order.
    w = {{1.2, 7.5, 0.0, false, 0.0},  {3.5, 7.5, v, false, 0.0},   {6.0, 7.3, v, false, 0.0},
         {8.0, 4.6, v, false, 0.0},    {11.5, 4.0, v, false, 0.0},  {15.0, 5.2, v, false, 0.0},
         {15.8, 8.0, v, false, 0.0},   {14.5, 10.6, v, false, 0.0}, {11.0, 11.2, v, false, 0.0},
         {7.8, 10.6, v, false, 0.0},   {5.0, 9.9, v, false, 0.0},   {3.7, 8.6, v, false, 0.0},
         {4.4, 7.45, v, false, 0.0},   {6.0, 7.3, v, false, 0.0},   {8.0, 4.6, v, false, 0.0},
         {9.6, 4.2, 0.0, false, 0.0}};
    w.push_back({8.0, 4.6, v * 0.8, true, 0.0});
    w.push_back({6.0, 7.3, v * 0.8, true, 0.0});
    w.push_back({3.5, 7.5, v * 0.8, true, 0.0});
    w.push_back({1.2, 7.5, 0.0, true, 0.0});
    if (o.drive == Drive::ClockwiseReverseExit)
      for (Waypoint& p : w) p.y = Scene::kWidth - p.y;  // mirrored across the garage's long axis
  }
  return Trajectory(o, keys_from_waypoints(w, initial_yaw));
}

}  // namespace firebot::sim
