#include "slam/imu_fusion.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "core/error.h"

namespace firebot::slam {
namespace {

// The rotation comparison (compare_rotation): consecutive tracked frames at
// most this far apart; a warning needs this much gyro rotation in all (a
// full turn) and a ratio off by more than the tolerance. Measured against
// the ground truth on the whole garage-hot drive: the camera's rotation is
// 0.06-0.08 % short with the exact calibration and 0.35-0.46 % long with a
// left-lens k1 error of -0.008 (configs/sim/calibration-error.json); against
// the gyro on the whole drives, exact -0.02 / +0.10 / +0.15 % (hot / cold /
// warm), with the error +0.32 / +0.25 / +0.40 %: the tolerance separates
// them, with little margin on cold. A gyro's own scale error reads the same.
constexpr double kRotationMaxGapS = 0.25;
constexpr double kRotationMinTotalRad = 6.283185307179586;
constexpr double kRotationRatioTolerance = 0.002;

// History long enough for the velocity estimate, the health test's three
// poses and the moving initialisation, with a margin.
double history_span_s(const ImuParams& p) {
  return std::max({p.velocity_window_s, 2 * p.health_window_s, p.init_window_s, p.stationary_min_s}) + 1.0;
}

Pose pose_of(const cv::Matx44d& m) {
  Pose T = Pose::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) T.linear()(r, c) = m(r, c);
    T.translation()[r] = m(r, 3);
  }
  return normalised(T);
}

Json vec_json(const Eigen::Vector3d& v) { return {v[0], v[1], v[2]}; }

std::string fixed(double v, int digits) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(digits);
  s << v;
  return s.str();
}

}  // namespace

Pose camera_from_imu(const StereoCalibration& calibration, const ImuModel& imu, const Eigen::Matrix3d& R_rect_left) {
  const Pose T_b_cam0 = pose_of(calibration.left.T_BS), T_b_imu = pose_of(imu.T_BS);
  Pose R = Pose::Identity();
  R.linear() = R_rect_left;
  return normalised(R * T_b_cam0.inverse() * T_b_imu);
}

ImuFusion::ImuFusion(const ImuParams& params, const ImuModel& model, std::vector<ImuSample> samples,
                     const std::string& source, const Pose& T_cb)
    : params_(params),
      noise_(noise_of(model)),
      rate_hz_(model.rate_hz),
      raw_(std::move(samples), source),
      T_cb_(T_cb),
      T_bc_(T_cb.inverse()) {
  if (raw_.empty()) throw DataError(source, "thermal-inertial mode needs IMU samples and the file has none");
  if (!(rate_hz_ > 0)) {
    const auto& s = raw_.samples();
    rate_hz_ = s.size() > 1 ? static_cast<double>(s.size() - 1) / ns_to_seconds(s.back().t_ns - s.front().t_ns) : 100.0;
  }
  for (const std::string& w : raw_.warnings()) say("warning: " + w);
  for (const ImuGap& g : raw_.gaps(0.1))
    say("warning: " + source + ": no IMU sample for " + fixed(g.seconds(), 3) + " s from t = " + std::to_string(g.start_ns) +
        " ns (frames there are tracked without the IMU)");
  offset_s_ = params_.time_offset_s;
  offset_fixed_ = !params_.estimate_time_offset;
  camera_ = raw_.shift(static_cast<TimestampNs>(std::llround(offset_s_ * 1e9)));
}

void ImuFusion::add_read_warnings(const std::vector<std::string>& warnings) {
  for (const std::string& w : warnings) {
    read_warnings_.push_back(w);
    say("warning: " + w);
  }
}

std::vector<std::string> ImuFusion::take_messages() {
  std::vector<std::string> out;
  out.swap(messages_);
  return out;
}

BodyPose ImuFusion::body_pose(TimestampNs t_ns, const Pose& T_cw) const {
  const Pose T_wb = T_cw.inverse() * T_cb_;
  return {t_ns, T_wb.rotation(), T_wb.translation()};
}

void ImuFusion::update_time_offset(double t_s) {
  if (offset_fixed_) return;
  // Tried every second until the window is full, then every 5 s while the
  // estimate is not clear (the robot has not turned yet), up to 12 windows.
  const double span = offset_frames_.empty() ? 0 : t_s - offset_first_s_;
  const bool window_full = span >= params_.time_offset_window_s;
  const bool last_try = span >= 12 * params_.time_offset_window_s;
  const double period = window_full ? 5.0 : 1.0;
  if (span < 3.0 || (!last_try && t_s - offset_last_try_s_ < period)) return;
  offset_last_try_s_ = t_s;
  const TimeOffsetEstimate e = estimate_time_offset(offset_frames_, raw_.samples(), params_.time_offset_s,
                                                    params_.time_offset_search_s);
  offset_estimate_ = e;
  if (e.ok && std::abs(e.offset_s - offset_s_) > 1e-4) {
    offset_s_ = e.offset_s;
    ImuStream shifted = raw_.shift(static_cast<TimestampNs>(std::llround(offset_s_ * 1e9)));
    std::lock_guard<std::mutex> lock(stream_mutex_);
    camera_ = std::move(shifted);
  }
  if ((window_full && e.ok) || last_try) {
    offset_fixed_ = true;
    offset_frames_.clear();
    say(e.ok ? "imu: time offset " + fixed(offset_s_ * 1000, 1) + " ms (IMU stamp - camera stamp; contrast " +
                   fixed(e.contrast, 1) + " over " + std::to_string(e.intervals) + " frame intervals)"
             : "warning: imu: time offset not estimated (" + e.reason + "); keeping " + fixed(offset_s_ * 1000, 1) +
                   " ms (imu.time_offset_s)");
  }
}

void ImuFusion::try_initialise(double t_s) {
  if (history_.size() < 4 || t_s - init_last_try_s_ < 0.25) return;
  init_last_try_s_ = t_s;
  const BodyPose& last = history_.back();
  // At rest: every pose of the last stationary_min_s within a few mm of the newest.
  std::vector<BodyPose> rest;
  for (auto it = history_.rbegin(); it != history_.rend(); ++it) {
    if ((it->p_wb - last.p_wb).norm() > params_.stationary_max_motion_m ||
        log_so3(it->R_wb.transpose() * last.R_wb).norm() > 0.005)
      break;
    rest.insert(rest.begin(), *it);
  }
  std::optional<InertialInitialisation> result;
  if (!rest.empty() && ns_to_seconds(last.t_ns - rest.front().t_ns) >= params_.stationary_min_s) {
    result = initialise_at_rest(rest, camera_.samples());
  } else if (motion_start_s_) {
    // Moving: poses at least 0.1 s apart over the last init_window_s.
    std::vector<BodyPose> poses;
    for (auto it = history_.rbegin(); it != history_.rend(); ++it) {
      if (ns_to_seconds(last.t_ns - it->t_ns) > params_.init_window_s) break;
      if (poses.empty() || ns_to_seconds(poses.front().t_ns - it->t_ns) >= 0.1) poses.insert(poses.begin(), *it);
    }
    if (poses.size() < 2 || ns_to_seconds(poses.back().t_ns - poses.front().t_ns) < 0.9 * params_.init_window_s) return;
    // The initialisation's window is 1.5 s of tracking right after the map
    // started: the frame-to-frame jitter (MovingInitOptions' 5 mm) applies,
    // not the guard's allowance for the steps that later map corrections cause.
    result = initialise_moving(poses, camera_.samples(), noise_);
    if (result->ok) {
      nav_.v_wb = result->velocities.back();
      state_t_ns_ = poses.back().t_ns;
    }
  }
  if (!result) return;
  ++init_attempts_;
  if (!result->ok) {
    init_last_reason_ = result->mode + ": " + result->reason;
    return;
  }
  init_ = result;
  init_t_s_ = t_s;
  gravity_w_ = result->gravity_w;
  guard_.emplace(params_, noise_, rate_hz_, result->bias,
                 result->mode == "stationary" ? 0.05 : 0.1);
  have_state_ = true;
  usable_.store(true, std::memory_order_release);
  if (result->mode == "stationary") {
    nav_.v_wb.setZero();
    state_t_ns_ = last.t_ns;
  }
  const double after = motion_start_s_ ? t_s - *motion_start_s_ : 0.0;
  say("imu: initialised " + result->mode + " at t = " + fixed(t_s - first_frame_s_, 2) + " s" +
      (motion_start_s_ ? " (" + fixed(after, 2) + " s after motion started)" : " (before moving)") +
      ", gravity vs specific force " + fixed(result->gravity_vs_specific_force_deg, 2) + " deg, gyro bias " +
      fixed(result->bias.gyro.norm(), 5) + " rad/s");
}

void ImuFusion::update_state(const BodyPose& pose) {
  nav_.R_wb = pose.R_wb;
  nav_.p_wb = pose.p_wb;
  // Velocity: the oldest pose within the window and the preintegration
  // between it and now give v at both ends exactly (given the bias):
  //   v_i = (p_j - p_i - g dt^2/2 - R_i dP) / dt,  v_j = v_i + g dt + R_i dV
  const double t = ns_to_seconds(pose.t_ns);
  const BodyPose* oldest = nullptr;
  for (const BodyPose& p : history_)
    if (t - ns_to_seconds(p.t_ns) <= params_.velocity_window_s) {
      oldest = &p;
      break;
    }
  const ImuBias bias = guard_->bias();
  if (oldest && t - ns_to_seconds(oldest->t_ns) >= 0.5 * params_.velocity_window_s) {
    try {
      const Preintegration pim = camera_.preintegrate(oldest->t_ns, pose.t_ns, bias, noise_);
      const double dt = pim.dt();
      const Eigen::Vector3d v_i = (pose.p_wb - oldest->p_wb - 0.5 * gravity_w_ * dt * dt -
                                   oldest->R_wb * pim.corrected_delta_P(bias)) / dt;
      nav_.v_wb = v_i + gravity_w_ * dt + oldest->R_wb * pim.corrected_delta_V(bias);
      have_state_ = true;
    } catch (const std::exception&) {
      have_state_ = false;  // an IMU gap: no prediction until the window is whole again
    }
  } else if (have_state_) {
    // Too short a history (just after a correction): carry the velocity on.
    try {
      nav_.v_wb = predict_state(nav_, state_t_ns_, pose.t_ns).v_wb;
    } catch (const std::exception&) {
      have_state_ = false;
    }
  }
  state_t_ns_ = pose.t_ns;
}

NavState ImuFusion::predict_state(const NavState& from, TimestampNs t0, TimestampNs t1) const {
  if (t1 <= t0) return from;
  const ImuBias bias = guard_->bias();
  return slam::predict(from, camera_.preintegrate(t0, t1, bias, noise_), gravity_w_, bias);
}

void ImuFusion::on_frame(TimestampNs t_ns, const std::optional<Pose>& T_cw, long epoch) {
  const double t_s = ns_to_seconds(t_ns);
  if (first_frame_s_ < 0) first_frame_s_ = t_s;
  if (fallback_s_ || !T_cw) return;
  const BodyPose pose = body_pose(t_ns, *T_cw);
  if (epoch != epoch_) {
    history_.clear();
    epoch_ = epoch;
  }
  history_.push_back(pose);
  while (!history_.empty() && t_s - ns_to_seconds(history_.front().t_ns) > history_span_s(params_)) history_.pop_front();
  if (!start_pose_) start_pose_ = pose;
  if (!motion_start_s_ && (pose.p_wb - start_pose_->p_wb).norm() > 0.05) motion_start_s_ = t_s;

  if (!offset_fixed_) {
    if (offset_frames_.empty()) offset_first_s_ = t_s;
    offset_frames_.push_back({t_ns, pose.R_wb});
    update_time_offset(t_s);
  }
  if (!initialised()) {
    try_initialise(t_s);
    if (!initialised()) return;
  }
  update_state(pose);
  compare_rotation(pose);
  if (const auto fault = guard_->update(t_s, history_, camera_.samples(), gravity_w_)) {
    fallback_s_ = t_s;
    usable_.store(false, std::memory_order_release);
    say("warning: imu: " + fault->message + " at t = " + fixed(t_s - first_frame_s_, 2) +
        " s; the IMU is dropped, tracking goes on stereo only");
    return;
  }
  if (t_s - last_state_record_s_ >= 1.0) {
    last_state_record_s_ = t_s;
    const ImuBias b = guard_->bias();
    states_.push_back({{"t_s", t_s - first_frame_s_}, {"velocity", vec_json(nav_.v_wb)},
                       {"gyro_bias", vec_json(b.gyro)}, {"accel_bias", vec_json(b.accel)}});
  }
}

void ImuFusion::compare_rotation(const BodyPose& pose) {
  const bool consecutive = rotation_last_ && rotation_epoch_ == epoch_ &&
                           ns_to_seconds(pose.t_ns - rotation_last_->t_ns) <= kRotationMaxGapS;
  if (consecutive) {
    try {
      const ImuBias bias = guard_->bias();
      const Preintegration pim = camera_.preintegrate(rotation_last_->t_ns, pose.t_ns, bias, noise_);
      const Eigen::Vector3d gyro = log_so3(pim.corrected_delta_R(bias));
      const Eigen::Vector3d visual = log_so3(rotation_last_->R_wb.transpose() * pose.R_wb);
      rotation_dot_ += visual.dot(gyro);
      rotation_gyro_sq_ += gyro.squaredNorm();
      rotation_gyro_rad_ += gyro.norm();
      ++rotation_intervals_;
    } catch (const std::exception&) {
      // an IMU gap: this interval is not compared
    }
  }
  rotation_last_ = pose;
  rotation_epoch_ = epoch_;
}

std::optional<std::string> ImuFusion::rotation_warning() const {
  if (rotation_gyro_rad_ < kRotationMinTotalRad) return std::nullopt;
  const double ratio = rotation_ratio();
  if (std::abs(ratio - 1.0) <= kRotationRatioTolerance) return std::nullopt;
  return "the camera turned " + fixed(100.0 * (ratio - 1.0), 2) + " % " + (ratio > 1 ? "more" : "less") +
         " than the gyro over " + fixed(rotation_gyro_rad_, 1) +
         " rad: either the camera model does not fit the lens (a focal length, or the left lens's own distortion, "
         "which the stereo rows cannot show; firebot calib stereo) or the gyro's scale factor is off (firebot calib "
         "imu), and the heading drifts for it; slam.json \"imu\".\"visual_vs_gyro_rotation\"";
}

std::optional<InertialContext> ImuFusion::mapping_context() const {
  if (!params_.inertial_ba || !usable()) return std::nullopt;
  InertialContext c;
  c.T_cb = T_cb_;
  c.gravity_w = gravity_w_;
  c.sigma_scale = params_.inertial_ba_sigma_scale;
  c.preintegrate = [this](TimestampNs t0, TimestampNs t1, const ImuBias& bias) -> std::optional<Preintegration> {
    std::lock_guard<std::mutex> lock(stream_mutex_);
    try {
      return camera_.preintegrate(t0, t1, bias, noise_);
    } catch (const std::exception&) {
      return std::nullopt;  // a gap: no edge
    }
  };
  return c;
}

std::optional<Pose> ImuFusion::predict(TimestampNs t_ns) const {
  if (!usable() || !have_state_) return std::nullopt;
  if (ns_to_seconds(t_ns - state_t_ns_) > params_.bridge_max_s + 0.5) return std::nullopt;
  try {
    const NavState s = predict_state(nav_, state_t_ns_, t_ns);
    Pose T_wb = Pose::Identity();
    T_wb.linear() = s.R_wb;
    T_wb.translation() = s.p_wb;
    return normalised(Pose(T_wb * T_bc_).inverse());
  } catch (const std::exception&) {
    return std::nullopt;  // the IMU does not cover t
  }
}

std::vector<std::string> ImuFusion::all_warnings() const {
  std::vector<std::string> all = read_warnings_;
  for (const std::string& w : raw_.warnings()) all.push_back(w);
  return all;
}

Json ImuFusion::report() const {
  Json j = {{"enabled", true},
            {"source", raw_.source()},
            {"samples", raw_.samples().size()},
            {"rate_hz", rate_hz_},
            {"warnings", all_warnings()},
            {"time_offset_s", offset_s_},
            {"time_offset_estimated", params_.estimate_time_offset}};
  if (offset_estimate_)
    j["time_offset_estimate"] = {{"ok", offset_estimate_->ok},
                                 {"offset_s", offset_estimate_->offset_s},
                                 {"contrast", offset_estimate_->contrast},
                                 {"intervals", offset_estimate_->intervals},
                                 {"rotation_rms_rad_s", offset_estimate_->rotation_rms_rad_s},
                                 {"reason", offset_estimate_->reason}};
  Json init = {{"initialised", initialised()}, {"attempts", init_attempts_}};
  if (motion_start_s_) init["motion_start_s"] = *motion_start_s_ - first_frame_s_;
  if (initialised()) {
    init["mode"] = init_->mode;
    init["t_s"] = init_t_s_ - first_frame_s_;
    if (motion_start_s_) init["after_motion_s"] = std::max(0.0, init_t_s_ - *motion_start_s_);
    init["gravity_w"] = vec_json(init_->gravity_w);
    init["gyro_bias"] = vec_json(init_->bias.gyro);
    init["accel_bias"] = vec_json(init_->bias.accel);
    init["gravity_vs_specific_force_deg"] = init_->gravity_vs_specific_force_deg;
  } else if (!init_last_reason_.empty()) {
    init["last_failure"] = init_last_reason_;
  }
  j["initialisation"] = init;
  if (guard_) j["health"] = guard_->report();
  j["fallback_s"] = fallback_s_ ? Json(*fallback_s_ - first_frame_s_) : Json(nullptr);
  j["gravity_w"] = vec_json(gravity_w_);
  const std::optional<std::string> rotation = rotation_warning();
  j["visual_vs_gyro_rotation"] = {
      {"ratio", rotation_ratio()},
      {"gyro_rotation_rad", rotation_gyro_rad_},
      {"intervals", rotation_intervals_},
      {"warning", rotation ? Json(*rotation) : Json(nullptr)},
      {"what", "least-squares ratio of the camera's rotation (tracked poses) to the gyro's (bias-corrected "
               "preintegration) between consecutive tracked frames; 1 when the camera model fits the lens"}};
  j["states"] = states_;
  return j;
}

}  // namespace firebot::slam
