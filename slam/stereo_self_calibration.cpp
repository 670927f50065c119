#include "slam/stereo_self_calibration.h"

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <array>
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>

#include "core/camera_models.h"
#include "datasets/asl_dataset.h"
#include "features/frame_preparation.h"
#include "features/pipeline.h"
#include "slam/frontend.h"
#include "slam/slam_config.h"
#include "slam/stereo_camera.h"

namespace firebot::slam {
namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;
// Huber's threshold of the fit [px]: rows of true matches scatter by a few
// tenths of a pixel; wrong partners inside the row band are bounded by it.
constexpr double kHuberPx = 0.5;
// A correction beyond these is not a calibration a little off: the fit
// followed wrong matches, or the rig was knocked and needs calibrating again.
constexpr double kMaxDeltaK = 0.1;
constexpr double kMaxAngleRad = 1.0 / kRadToDeg;
// The radial terms are pinned by the rows' spread: each third of the image's
// height must hold this share of the matches.
constexpr double kMinThirdShare = 0.05;
// Enough to pin four parameters; more only costs time.
constexpr std::size_t kMaxFitSamples = 6000;

CameraModel corrected_lens(const CameraModel& camera, const RightCameraCorrection& c) {
  CameraModel lens = camera;
  if (lens.distortion.size() >= 2) {
    lens.distortion[0] += c.delta_k1;
    lens.distortion[1] += c.delta_k2;
  }
  return lens;
}

// The correction's rotation dR: a ray v' of the corrected camera is the
// written camera's v = dR v'.
cv::Matx33d correction_rotation(const RightCameraCorrection& c) {
  const Eigen::Matrix3d dR = exp_so3(Eigen::Vector3d(c.pitch_rad, 0.0, c.roll_rad));
  cv::Matx33d d;
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k) d(r, k) = dR(r, k);
  return d;
}

cv::Matx33d corrected_rotation(const Rectification& rect, const RightCameraCorrection& c) {
  return rect.R2 * correction_rotation(c);
}

// The raw right-camera pixels the rectification took each sample's right
// keypoint from (the inverse of the rectification with the written lens).
std::vector<cv::Point2d> raw_right_pixels(const std::vector<StereoMatchSample>& samples,
                                          const StereoCalibration& calibration, const Rectification& rect) {
  const double fx = rect.P2(0, 0), fy = rect.P2(1, 1), cx = rect.P2(0, 2), cy = rect.P2(1, 2);
  const cv::Matx33d Rt = rect.R2.t();
  std::vector<cv::Point3d> rays;
  rays.reserve(samples.size());
  for (const auto& s : samples) {
    const cv::Vec3d ray = Rt * cv::Vec3d((s.right_u - cx) / fx, (s.right_v - cy) / fy, 1.0);
    rays.emplace_back(ray[0], ray[1], ray[2]);
  }
  return project_points(calibration.right, rays);
}

std::vector<double> rows_from_raw(const std::vector<cv::Point2d>& raw, const StereoCalibration& calibration,
                                  const Rectification& rect, const RightCameraCorrection& c) {
  const std::vector<cv::Point2d> rectified =
      undistort_points(corrected_lens(calibration.right, c), raw, corrected_rotation(rect, c), rect.P2);
  std::vector<double> rows(rectified.size());
  for (std::size_t i = 0; i < rectified.size(); ++i) rows[i] = rectified[i].y;
  return rows;
}

// The largest move of a pixel of the right image's inner 80 % (a 17 x 17
// grid) that the correction makes, for the report: columns move with the
// rows (11 px for the exact correction of configs/sim/calibration-error.json
// on a lens of k1 -0.26), and that is the disparity bias it removes.
double largest_shift_px(const StereoCalibration& calibration, const Rectification& rect,
                        const RightCameraCorrection& c) {
  std::vector<StereoMatchSample> grid;
  for (int i = 0; i <= 16; ++i)
    for (int j = 0; j <= 16; ++j) {
      const double u = (rect.size.width - 1) * (0.1 + 0.05 * i), v = (rect.size.height - 1) * (0.1 + 0.05 * j);
      grid.push_back({u, v, u, v});
    }
  const std::vector<cv::Point2d> raw = raw_right_pixels(grid, calibration, rect);
  const std::vector<cv::Point2d> moved =
      undistort_points(corrected_lens(calibration.right, c), raw, corrected_rotation(rect, c), rect.P2);
  double largest = 0.0;
  for (std::size_t i = 0; i < grid.size(); ++i) {
    const double shift = std::hypot(moved[i].x - grid[i].right_u, moved[i].y - grid[i].right_v);
    if (std::isfinite(shift)) largest = std::max(largest, shift);
  }
  return largest;
}

// Of the finite values (a sample the corrected lens cannot map is NaN).
double median_abs(const std::vector<double>& all) {
  std::vector<double> values;
  for (double v : all)
    if (std::isfinite(v)) values.push_back(std::abs(v));
  if (values.empty()) return 0.0;
  const auto mid = values.begin() + static_cast<long>(values.size() / 2);
  std::nth_element(values.begin(), mid, values.end());
  return *mid;
}

RightCameraCorrection from_parameters(const Eigen::VectorXd& x, bool radial) {
  RightCameraCorrection c;
  int i = 0;
  if (radial) {
    c.delta_k1 = x[i++];
    c.delta_k2 = x[i++];
  }
  c.pitch_rad = x[i++];
  c.roll_rad = x[i];
  return c;
}

struct Fit {
  RightCameraCorrection correction;
  bool converged = false;
};

// Robust Gauss-Newton (Huber weights, forward-difference Jacobian) of the
// right rows onto the left rows.
Fit gauss_newton(const std::vector<cv::Point2d>& raw, const std::vector<double>& left_rows,
                 const StereoCalibration& calibration, const Rectification& rect, bool radial) {
  const int n = radial ? 4 : 2;
  const std::vector<double> steps = radial ? std::vector<double>{1e-4, 1e-4, 1e-5, 1e-5} : std::vector<double>{1e-5, 1e-5};
  Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
  const std::size_t m = raw.size();
  auto residuals = [&](const Eigen::VectorXd& p) {
    std::vector<double> r = rows_from_raw(raw, calibration, rect, from_parameters(p, radial));
    for (std::size_t i = 0; i < m; ++i) r[i] -= left_rows[i];
    return r;
  };
  Fit fit;
  for (int iteration = 0; iteration < 50; ++iteration) {
    const std::vector<double> r0 = residuals(x);
    Eigen::MatrixXd J(static_cast<Eigen::Index>(m), n);
    for (int k = 0; k < n; ++k) {
      Eigen::VectorXd xk = x;
      xk[k] += steps[static_cast<std::size_t>(k)];
      const std::vector<double> rk = residuals(xk);
      for (std::size_t i = 0; i < m; ++i)
        J(static_cast<Eigen::Index>(i), k) = (rk[i] - r0[i]) / steps[static_cast<std::size_t>(k)];
    }
    // Samples the lens model cannot map (far off axis) are left out.
    std::vector<char> usable(m, 0);
    std::size_t used = 0;
    Eigen::MatrixXd H = Eigen::MatrixXd::Zero(n, n);
    Eigen::VectorXd g = Eigen::VectorXd::Zero(n);
    for (std::size_t i = 0; i < m; ++i) {
      if (!std::isfinite(r0[i]) || !J.row(static_cast<Eigen::Index>(i)).allFinite()) continue;
      usable[i] = 1;
      ++used;
      const double w = std::abs(r0[i]) <= kHuberPx ? 1.0 : kHuberPx / std::abs(r0[i]);
      const auto Ji = J.row(static_cast<Eigen::Index>(i));
      H.noalias() += w * Ji.transpose() * Ji;
      g.noalias() += w * Ji.transpose() * r0[i];
    }
    if (used < static_cast<std::size_t>(4 * n)) return fit;
    H.diagonal() *= 1.0 + 1e-9;
    const Eigen::VectorXd delta = H.ldlt().solve(-g);
    if (!delta.allFinite()) return fit;
    x += delta;
    // Converged when the step moves the rows by a thousandth of a pixel
    // (RMS). Huber's reweighting converges linearly: ~20 steps from 4 px.
    double moved_sq = 0.0;
    for (std::size_t i = 0; i < m; ++i)
      if (usable[i]) moved_sq += std::pow(J.row(static_cast<Eigen::Index>(i)).dot(delta), 2);
    const double moved = std::sqrt(moved_sq / static_cast<double>(used));
    if (moved < 1e-3) {
      fit.converged = true;
      break;
    }
  }
  fit.correction = from_parameters(x, radial);
  if (!fit.converged) return fit;
  fit.converged = x.allFinite();
  return fit;
}

std::string format(const char* pattern, double a, double b) {
  char text[200];
  std::snprintf(text, sizeof text, pattern, a, b);
  return text;
}

}  // namespace

StereoSelfCalibration fit_right_camera_correction(const std::vector<StereoMatchSample>& samples_in,
                                                  const StereoCalibration& calibration, const Rectification& rect,
                                                  const StereoSelfCalibrationParams& params) {
  StereoSelfCalibration result;
  result.matches = samples_in.size();
  result.radial = calibration.right.distortion.size() >= 2;
  if (samples_in.size() < static_cast<std::size_t>(std::max(params.min_matches, 10))) {
    result.reason = "too few stereo matches to fit (" + std::to_string(samples_in.size()) + " < " +
                    std::to_string(params.min_matches) + ")";
    return result;
  }
  // An even spread of at most kMaxFitSamples, the same on every run.
  std::vector<StereoMatchSample> samples;
  const std::size_t stride = (samples_in.size() + kMaxFitSamples - 1) / kMaxFitSamples;
  for (std::size_t i = 0; i < samples_in.size(); i += stride) samples.push_back(samples_in[i]);

  const std::vector<cv::Point2d> all_raw = raw_right_pixels(samples, calibration, rect);
  std::vector<cv::Point2d> raw;
  std::vector<double> left_rows, before;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    if (!std::isfinite(all_raw[i].x) || !std::isfinite(all_raw[i].y)) continue;
    raw.push_back(all_raw[i]);
    left_rows.push_back(samples[i].left_v);
    before.push_back(samples[i].right_v - samples[i].left_v);
  }
  if (result.radial) {
    std::array<std::size_t, 3> per_third{};
    for (const auto& sample : samples)
      ++per_third[static_cast<std::size_t>(std::clamp(static_cast<int>(3.0 * sample.left_v / rect.size.height), 0, 2))];
    for (std::size_t third : per_third)
      if (static_cast<double>(third) < kMinThirdShare * static_cast<double>(samples.size())) {
        result.reason = "the stereo matches do not cover the image's height (each third needs 5 % of them)";
        return result;
      }
  }
  result.median_abs_before_px = median_abs(before);
  result.median_abs_after_px = result.median_abs_before_px;
  if (result.median_abs_before_px < params.min_offset_px) {
    result.reason = format("the rows agree (median |difference| %.2f px < %.2f px)", result.median_abs_before_px,
                           params.min_offset_px);
    return result;
  }
  const Fit fit = gauss_newton(raw, left_rows, calibration, rect, result.radial);
  if (!fit.converged) {
    result.reason = "the fit of the row differences did not converge";
    return result;
  }
  std::vector<double> after = rows_from_raw(raw, calibration, rect, fit.correction);
  for (std::size_t i = 0; i < after.size(); ++i) after[i] -= left_rows[i];
  result.median_abs_after_px = median_abs(after);
  result.correction = fit.correction;
  result.largest_shift_px = largest_shift_px(calibration, rect, fit.correction);
  const RightCameraCorrection& c = fit.correction;
  if (!(std::abs(c.delta_k1) <= kMaxDeltaK && std::abs(c.delta_k2) <= kMaxDeltaK &&
        std::abs(c.pitch_rad) <= kMaxAngleRad && std::abs(c.roll_rad) <= kMaxAngleRad)) {
    result.reason = format("the fitted correction is too large for a calibration a little off (k1 %+.3f, pitch "
                           "%+.2f deg; limits 0.1 and 1 deg): recalibrate",
                           c.delta_k1, c.pitch_rad * kRadToDeg);
    return result;
  }
  if (result.median_abs_after_px > params.max_after_ratio * result.median_abs_before_px) {
    result.reason = format("the correction does not explain the row differences (median |difference| %.2f -> %.2f px)",
                           result.median_abs_before_px, result.median_abs_after_px);
    return result;
  }
  result.applied = true;
  result.reason = format("the rows were apart (median |difference| %.2f px, %.2f px after the correction)",
                         result.median_abs_before_px, result.median_abs_after_px);
  return result;
}

// A wider row band than tracking's: an error of a pixel or two at the
// image's top and bottom would otherwise lose the very matches that show it.
StereoSelfCalibration self_calibrate(const AslDataset& dataset, const std::vector<std::size_t>& indices,
                                     const SlamConfig& config, const Pipeline& pipeline, const Rectification& rect) {
  const auto t0 = std::chrono::steady_clock::now();
  const StereoSelfCalibrationParams& params = config.self_calibration;
  const std::size_t span = std::min(indices.size(), static_cast<std::size_t>(params.span_frames));
  const std::size_t count = std::min(span, static_cast<std::size_t>(params.frames));
  FrontendParams frontend_params = config.frontend;
  frontend_params.stereo_row_tolerance_px = std::max(frontend_params.stereo_row_tolerance_px, 4.0);
  StereoFrontend frontend(pipeline, StereoCamera::from_rectification(rect), frontend_params);
  std::vector<StereoMatchSample> samples;
  frontend.record_matches(&samples);
  FramePreparation preparation(config.thermal, rect);
  std::size_t frames = 0;
  for (std::size_t k = 0; k < count; ++k) {
    // A pair that cannot be read or described is left out here: the run
    // itself meets it and reports it, with its outputs written.
    try {
      StereoFrame pair = preparation.load(dataset, indices[k * span / count]);
      if (pair.left.frozen || pair.right.frozen) continue;
      frontend.process(pair);
      ++frames;
    } catch (const std::exception&) {
      continue;
    }
  }
  StereoSelfCalibration result = fit_right_camera_correction(samples, *dataset.calibration(), rect, params);
  result.frames = frames;
  result.elapsed_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

CameraModel corrected_right_camera(const CameraModel& right, const RightCameraCorrection& correction) {
  CameraModel camera = corrected_lens(right, correction);
  // Rays v = dR v' (correction_rotation): the orientation in the body is R_BS * dR.
  const cv::Matx33d R = right.T_BS.get_minor<3, 3>(0, 0) * correction_rotation(correction);
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k) camera.T_BS(r, k) = R(r, k);
  return camera;
}

Rectification corrected_rectification(const StereoCalibration& calibration, const Rectification& rect,
                                      const RightCameraCorrection& correction) {
  Rectification out = rect;
  out.R2 = corrected_rotation(rect, correction);
  init_undistort_rectify_map(corrected_lens(calibration.right, correction), out.R2, out.P2, out.size, CV_16SC2,
                             out.map1_right, out.map2_right);
  cv::convertMaps(out.map1_right, out.map2_right, out.mask_x_right, out.mask_y_right, CV_32FC1);
  return out;
}

std::string RightCameraCorrection::text() const {
  char out[160];
  std::snprintf(out, sizeof out, "k1 %+.4f, k2 %+.4f, pitch %+.3f deg, roll %+.3f deg", delta_k1, delta_k2,
                pitch_rad * kRadToDeg, roll_rad * kRadToDeg);
  return out;
}

Json StereoSelfCalibration::to_json(bool enabled) const {
  Json j = {{"enabled", enabled},
            {"applied", applied},
            {"reason", reason},
            {"frames", frames},
            {"matches", matches},
            {"median_abs_row_difference_px", {{"before", median_abs_before_px}, {"after", median_abs_after_px}}},
            {"largest_shift_px", largest_shift_px}};
  j["right_camera"] = {{"delta_k1", correction.delta_k1},
                       {"delta_k2", correction.delta_k2},
                       {"pitch_deg", correction.pitch_rad * kRadToDeg},
                       {"roll_deg", correction.roll_rad * kRadToDeg}};
  return j;
}

}  // namespace firebot::slam
