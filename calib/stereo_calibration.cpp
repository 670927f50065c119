#include "calib/stereo_calibration.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <mutex>
#include <opencv2/calib3d.hpp>

#include "core/error.h"
#include "core/progress.h"  // seconds_since
#include "datasets/asl_dataset.h"
#include "datasets/sim/sim_parallel.h"

namespace firebot::calib {
namespace fs = std::filesystem;
namespace {

using Clock = std::chrono::steady_clock;
int distortion_flags(const std::string& distortion) {
  if (distortion == "k2") return cv::CALIB_FIX_K3;
  if (distortion == "k3") return 0;
  if (distortion == "k4") return cv::CALIB_RATIONAL_MODEL | cv::CALIB_FIX_K5 | cv::CALIB_FIX_K6;
  if (distortion == "k3p") return cv::CALIB_THIN_PRISM_MODEL | cv::CALIB_FIX_K4 | cv::CALIB_FIX_K5 | cv::CALIB_FIX_K6;
  throw ConfigError("calib stereo: unknown --distortion '" + distortion + "' (known: k2, k3, k4, k3p)");
}

std::size_t coefficient_count(const std::string& distortion) {
  if (distortion == "k4") return 8;
  if (distortion == "k3p") return 12;
  return 5;
}

std::string model_name(std::size_t coefficients) {
  if (coefficients == 8) return "rational";
  if (coefficients == 12) return "thin-prism";
  return "radial-tangential";
}

// OpenCV may hand back a longer vector (14 after stereoCalibrate with the
// rational model) whose extra coefficients were held at zero: keep the
// model's own `count`.
CameraModel to_camera(const cv::Mat& K, const cv::Mat& D, const cv::Size& size, std::size_t count) {
  CameraModel c;
  c.resolution = size;
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k) c.K(r, k) = K.at<double>(r, k);
  const cv::Mat d = D.reshape(1, 1);
  for (int i = 0; i < std::min(d.cols, static_cast<int>(count)); ++i) c.distortion.push_back(d.at<double>(0, i));
  c.distortion_model = model_name(c.distortion.size());
  return c;
}

cv::Mat to_mat(const cv::Matx33d& K) { return cv::Mat(K).clone(); }

std::vector<cv::Point3f> board_points(const StereoCalibrationOptions& o) {
  std::vector<cv::Point3f> points;
  for (int i = 0; i < o.pattern.height; ++i)
    for (int j = 0; j < o.pattern.width; ++j)
      points.emplace_back(static_cast<float>((2 * j + i % 2) * o.step_m), static_cast<float>(i * o.step_m), 0.0f);
  return points;
}

std::vector<cv::Point2f> to_float(const std::vector<cv::Point2d>& points) {
  std::vector<cv::Point2f> out;
  out.reserve(points.size());
  for (const auto& p : points) out.emplace_back(static_cast<float>(p.x), static_cast<float>(p.y));
  return out;
}

// Levenberg-Marquardt stops when a step changes the parameters by less than
// 1e-10 (relative), far below what the data can tell.
const cv::TermCriteria kCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-10);

// One camera's intrinsics from `frames` (indices into observations).
struct MonoFit {
  cv::Mat K, D;
  double rms = 0;
};
MonoFit calibrate_mono(const std::vector<BoardObservation>& observations, const std::vector<std::size_t>& frames,
                       bool left, const cv::Size& size, const StereoCalibrationOptions& o, const std::string& distortion) {
  std::vector<std::vector<cv::Point3f>> object(frames.size(), board_points(o));
  std::vector<std::vector<cv::Point2f>> image;
  for (std::size_t f : frames) image.push_back(to_float((left ? observations[f].left : observations[f].right).centres));
  MonoFit fit;
  fit.K = cv::Mat::eye(3, 3, CV_64F);
  fit.D = cv::Mat::zeros(1, static_cast<int>(coefficient_count(distortion)), CV_64F);
  std::vector<cv::Mat> rvecs, tvecs;
  fit.rms = cv::calibrateCamera(object, image, size, fit.K, fit.D, rvecs, tvecs, distortion_flags(distortion),
                                kCriteria);
  return fit;
}

// R, T (and with `fix_intrinsics` false, both cameras refined) from the
// stereo frames, starting from the mono fits.
double calibrate_extrinsics(const std::vector<BoardObservation>& observations, const std::vector<std::size_t>& frames,
                            const cv::Size& size, const StereoCalibrationOptions& o, const std::string& distortion,
                            MonoFit& left, MonoFit& right, bool fix_intrinsics, cv::Mat& R, cv::Mat& T) {
  std::vector<std::vector<cv::Point3f>> object(frames.size(), board_points(o));
  std::vector<std::vector<cv::Point2f>> image_left, image_right;
  for (std::size_t f : frames) {
    image_left.push_back(to_float(observations[f].left.centres));
    image_right.push_back(to_float(observations[f].right.centres));
  }
  cv::Mat E, F;
  const int flags = distortion_flags(distortion) | (fix_intrinsics ? cv::CALIB_FIX_INTRINSIC : cv::CALIB_USE_INTRINSIC_GUESS);
  return cv::stereoCalibrate(object, image_left, image_right, left.K, left.D, right.K, right.D, size, R, T, E, F,
                             flags, kCriteria);
}

std::vector<std::size_t> stereo_indices(const std::vector<BoardObservation>& observations) {
  std::vector<std::size_t> out;
  for (std::size_t i = 0; i < observations.size(); ++i)
    if (observations[i].stereo()) out.push_back(i);
  return out;
}

// Up to `count` observations where camera `left` (or right) saw the grid,
// spread by select_spread.
std::vector<std::size_t> spread_frames(const std::vector<BoardObservation>& observations,
                                       const std::vector<std::size_t>& candidates, bool left, const cv::Size& size,
                                       const StereoCalibrationOptions& o, int count) {
  std::vector<BoardView> views;
  for (std::size_t c : candidates)
    views.push_back(board_view((left ? observations[c].left : observations[c].right).centres, o.pattern, size));
  std::vector<std::size_t> out;
  for (std::size_t k : select_spread(views, count)) out.push_back(candidates[k]);
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<StereoPoints> stereo_points(const std::vector<BoardObservation>& observations,
                                        const std::vector<std::size_t>& frames) {
  std::vector<StereoPoints> out;
  for (std::size_t f : frames) out.push_back({observations[f].left.centres, observations[f].right.centres});
  return out;
}

void check_enough(std::size_t have, std::size_t need, const std::string& what) {
  if (have < need)
    throw ConfigError("calib stereo: " + std::to_string(have) + " " + what + ", at least " + std::to_string(need) +
                      " are needed (record more board poses, closer, covering the whole image)");
}

CalibrationFit finish_fit(std::string name, std::string method, std::string distortion, const MonoFit& left,
                          const MonoFit& right, const cv::Mat& R, const cv::Mat& T, double rms, const cv::Size& size,
                          const std::vector<BoardObservation>& observations, const std::vector<std::size_t>& held_out,
                          const StereoCalibrationOptions& o) {
  CalibrationFit fit;
  fit.name = std::move(name);
  fit.method = std::move(method);
  fit.distortion = std::move(distortion);
  fit.reprojection_rms_px = rms;
  fit.calibration.left = to_camera(left.K, left.D, size, coefficient_count(fit.distortion));
  fit.calibration.right = to_camera(right.K, right.D, size, coefficient_count(fit.distortion));
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) fit.calibration.R(r, k) = R.at<double>(r, k);
    fit.calibration.T[r] = T.at<double>(r);
  }
  validate(fit.calibration, "calib stereo: " + fit.name);
  const auto points = stereo_points(observations, held_out);
  fit.held_out_epipolar = epipolar_error(fit.calibration, points);
  fit.held_out_rows = rectified_row_error(fit.calibration, build_rectification(fit.calibration, o.alpha), points);
  return fit;
}

// Reprojection RMS of a calibration with fixed intrinsics and extrinsics on
// `frames` (each frame's board pose from the left camera's solvePnP and the
// right camera's through R, T): for settings 3, whose parts come from
// different fits, so no fit reports it.
double stereo_rms(const std::vector<BoardObservation>& observations, const std::vector<std::size_t>& frames,
                  const StereoCalibrationOptions& o, const MonoFit& left, const MonoFit& right, const cv::Mat& R,
                  const cv::Mat& T) {
  const auto object = board_points(o);
  double sum = 0;
  std::size_t n = 0;
  for (std::size_t f : frames) {
    const auto left_points = to_float(observations[f].left.centres);
    const auto right_points = to_float(observations[f].right.centres);
    cv::Mat rvec, tvec;
    cv::solvePnP(object, left_points, left.K, left.D, rvec, tvec);
    std::vector<cv::Point2f> projected;
    cv::projectPoints(object, rvec, tvec, left.K, left.D, projected);
    for (std::size_t i = 0; i < projected.size(); ++i, ++n) sum += std::pow(cv::norm(projected[i] - left_points[i]), 2);
    cv::Mat R_board;
    cv::Rodrigues(rvec, R_board);
    cv::Mat rvec_right;
    cv::Rodrigues(R * R_board, rvec_right);
    const cv::Mat tvec_right = R * tvec + T;
    cv::projectPoints(object, rvec_right, tvec_right, right.K, right.D, projected);
    for (std::size_t i = 0; i < projected.size(); ++i, ++n) sum += std::pow(cv::norm(projected[i] - right_points[i]), 2);
  }
  return n ? std::sqrt(sum / static_cast<double>(n)) : 0.0;
}

}  // namespace

const std::vector<std::string>& distortion_choices() {
  static const std::vector<std::string> choices{"k2", "k3", "k4", "k3p"};
  return choices;
}

BoardView board_view(const std::vector<cv::Point2d>& centres, const cv::Size& pattern, const cv::Size& image) {
  const int cols = pattern.width, rows = pattern.height;
  if (centres.size() != static_cast<std::size_t>(cols * rows)) throw ConfigError("calib: a detection of the wrong size");
  BoardView view;
  cv::Point2d mean(0, 0);
  for (const auto& c : centres) mean += c;
  mean *= 1.0 / static_cast<double>(centres.size());
  view.x = mean.x / image.width;
  view.y = mean.y / image.height;
  // The outline through the four outer centres, in order around it.
  const cv::Point2d a = centres[0], b = centres[static_cast<std::size_t>(cols - 1)],
                    c = centres[static_cast<std::size_t>(rows * cols - 1)],
                    d = centres[static_cast<std::size_t>((rows - 1) * cols)];
  const double area = 0.5 * std::abs((a.x * b.y - b.x * a.y) + (b.x * c.y - c.x * b.y) + (c.x * d.y - d.x * c.y) +
                                     (d.x * a.y - a.x * d.y));
  view.size = std::sqrt(area / image.area());
  const cv::Point2d u = b - a, v = d - a;
  const double angle = std::acos(std::clamp(u.dot(v) / (cv::norm(u) * cv::norm(v)), -1.0, 1.0));
  view.skew = std::min(1.0, 2.0 * std::abs(M_PI / 2.0 - angle));
  return view;
}

std::vector<std::size_t> select_spread(const std::vector<BoardView>& views, int count) {
  std::vector<std::size_t> chosen;
  if (views.empty() || count <= 0) return chosen;
  auto distance = [](const BoardView& p, const BoardView& q) {
    return std::abs(p.x - q.x) + std::abs(p.y - q.y) + std::abs(p.size - q.size) + std::abs(p.skew - q.skew);
  };
  BoardView middle;
  for (const auto& v : views) {
    middle.x += v.x / static_cast<double>(views.size());
    middle.y += v.y / static_cast<double>(views.size());
    middle.size += v.size / static_cast<double>(views.size());
    middle.skew += v.skew / static_cast<double>(views.size());
  }
  std::vector<double> nearest(views.size());
  for (std::size_t i = 0; i < views.size(); ++i) nearest[i] = -distance(views[i], middle);  // first: the middle one
  std::vector<bool> taken(views.size(), false);
  while (chosen.size() < std::min(views.size(), static_cast<std::size_t>(count))) {
    std::size_t best = 0;
    double best_distance = -1e300;
    for (std::size_t i = 0; i < views.size(); ++i)
      if (!taken[i] && nearest[i] > best_distance) {
        best = i;
        best_distance = nearest[i];
      }
    taken[best] = true;
    chosen.push_back(best);
    for (std::size_t i = 0; i < views.size(); ++i) {
      const double d = distance(views[i], views[best]);
      nearest[i] = chosen.size() == 1 ? d : std::min(nearest[i], d);
    }
  }
  return chosen;
}

std::vector<BoardObservation> detect_boards(std::size_t pairs,
                                            const std::function<std::pair<cv::Mat, cv::Mat>(std::size_t)>& load,
                                            const std::vector<TimestampNs>& stamps,
                                            const StereoCalibrationOptions& options,
                                            const std::function<void(std::size_t)>& progress) {
  std::vector<BoardObservation> observations(pairs);
  CircleGridOptions grid;
  grid.pattern = options.pattern;
  std::mutex progress_mutex;
  std::size_t done = 0;
  sim::parallel_for(static_cast<int>(pairs), options.threads, [&](int index) {
    const std::size_t i = static_cast<std::size_t>(index);
    const auto [left, right] = load(i);
    BoardObservation& o = observations[i];
    o.pair = i;
    o.t_ns = i < stamps.size() ? stamps[i] : 0;
    o.left = detect_circle_grid(left, grid);
    o.right = detect_circle_grid(right, grid);
    if (progress) {
      const std::lock_guard<std::mutex> lock(progress_mutex);
      progress(++done);
    }
  });
  return observations;
}

StereoCalibrationResult calibrate_stereo(std::vector<BoardObservation> observations, const cv::Size& image_size,
                                         const StereoCalibrationOptions& o) {
  distortion_flags(o.distortion);  // an unknown model fails before any work
  const auto start = Clock::now();
  StereoCalibrationResult result;
  result.image_size = image_size;
  result.observations = std::move(observations);
  const auto& obs = result.observations;
  std::vector<std::size_t> in_left, in_right;
  for (std::size_t i = 0; i < obs.size(); ++i) {
    if (obs[i].left.found) in_left.push_back(i);
    if (obs[i].right.found) in_right.push_back(i);
  }
  const std::vector<std::size_t> stereo = stereo_indices(obs);
  check_enough(stereo.size(), 6, "of " + std::to_string(obs.size()) + " pairs show the whole grid in both cameras (left alone: " +
                                     std::to_string(in_left.size()) + ", right alone: " + std::to_string(in_right.size()) + ")");

  result.selected = spread_frames(obs, stereo, true, image_size, o, o.max_frames);
  std::vector<std::size_t> rest;
  std::set_difference(stereo.begin(), stereo.end(), result.selected.begin(), result.selected.end(),
                      std::back_inserter(rest));
  // Held out: evenly spread over the rest; with too few left, the fitted
  // frames themselves (said in the report by held_out == selected).
  const std::size_t keep = std::min(rest.size(), static_cast<std::size_t>(std::max(0, o.max_held_out)));
  for (std::size_t k = 0; k < keep; ++k) result.held_out.push_back(rest[k * rest.size() / keep]);
  if (result.held_out.empty()) result.held_out = result.selected;

  // Monocular fits take twice the views (the thesis: 120 and 122 against
  // 100 stereo): each camera has its own border views the other missed.
  const std::vector<std::size_t> mono_left = spread_frames(obs, in_left, true, image_size, o, 2 * o.max_frames);
  const std::vector<std::size_t> mono_right = spread_frames(obs, in_right, false, image_size, o, 2 * o.max_frames);

  auto stereo_fit = [&](const std::string& name, const std::string& distortion) {
    MonoFit left = calibrate_mono(obs, result.selected, true, image_size, o, distortion);
    MonoFit right = calibrate_mono(obs, result.selected, false, image_size, o, distortion);
    cv::Mat R, T;
    const double rms = calibrate_extrinsics(obs, result.selected, image_size, o, distortion, left, right, false, R, T);
    CalibrationFit fit = finish_fit(name, "stereo", distortion, left, right, R, T, rms, image_size, obs,
                                    result.held_out, o);
    fit.frames_left = fit.frames_right = fit.frames_stereo = static_cast<int>(result.selected.size());
    return fit;
  };
  auto mono_first_fit = [&](const std::string& name, const std::string& distortion) {
    MonoFit left = calibrate_mono(obs, mono_left, true, image_size, o, distortion);
    MonoFit right = calibrate_mono(obs, mono_right, false, image_size, o, distortion);
    cv::Mat R, T;
    const double rms = calibrate_extrinsics(obs, result.selected, image_size, o, distortion, left, right, true, R, T);
    CalibrationFit fit = finish_fit(name, "mono first", distortion, left, right, R, T, rms, image_size, obs,
                                    result.held_out, o);
    fit.frames_left = static_cast<int>(mono_left.size());
    fit.frames_right = static_cast<int>(mono_right.size());
    fit.frames_stereo = static_cast<int>(result.selected.size());
    return fit;
  };

  result.result = o.mono_first ? mono_first_fit("result", o.distortion) : stereo_fit("result", o.distortion);
  // A settings row that is the result's own fit is not fitted again.
  auto stereo_row = [&](const std::string& name, const std::string& distortion) {
    if (o.mono_first || o.distortion != distortion) return stereo_fit(name, distortion);
    CalibrationFit same = result.result;
    same.name = name;
    return same;
  };
  if (o.table4) {
    result.table4.push_back(stereo_row("settings 1", "k2"));
    result.table4.push_back(stereo_row("settings 2", "k3"));
    // Settings 3: each camera on its own frames (border views the other
    // camera missed included), R and T kept from settings 2.
    {
      MonoFit left = calibrate_mono(obs, mono_left, true, image_size, o, "k3");
      MonoFit right = calibrate_mono(obs, mono_right, false, image_size, o, "k3");
      const StereoCalibration& s2 = result.table4[1].calibration;
      const cv::Mat R = to_mat(s2.R), T = cv::Mat(s2.T).clone();
      const double rms = stereo_rms(obs, result.selected, o, left, right, R, T);
      CalibrationFit fit = finish_fit("settings 3", "mono + fixed extrinsics", "k3", left, right, R, T, rms,
                                      image_size, obs, result.held_out, o);
      fit.frames_left = static_cast<int>(mono_left.size());
      fit.frames_right = static_cast<int>(mono_right.size());
      fit.frames_stereo = static_cast<int>(result.selected.size());
      result.table4.push_back(fit);
    }
    result.table4.push_back(stereo_row("settings 4", "k4"));
  }
  result.rectification = build_rectification(result.result.calibration, o.alpha);
  result.seconds_calibration = seconds_since(start);
  return result;
}

StereoCalibrationResult calibrate_stereo_dataset(const fs::path& dataset, const StereoCalibrationOptions& options,
                                                 const std::function<void(std::size_t, std::size_t)>& progress) {
  const fs::path mav0 = dataset / "mav0";
  if (!fs::is_directory(mav0)) throw DataError(dataset, "no mav0/ folder: not an ASL recording");
  const auto left = read_camera_csv(mav0 / "cam0" / "data.csv");
  const auto right = read_camera_csv(mav0 / "cam1" / "data.csv");
  const PairingResult pairing = pair_by_timestamp(left, right, PairingOptions{});
  if (pairing.pairs.empty()) throw DataError(dataset, "no stereo pairs (no left and right stamps within 5 ms)");
  std::vector<TimestampNs> stamps;
  for (const auto& p : pairing.pairs) stamps.push_back(p.t_ns);
  const cv::Size size = load_thermal_png(pairing.pairs.front().left.file, stamps.front()).raw16.size();
  auto load = [&](std::size_t i) {
    const StereoEntry& p = pairing.pairs[i];
    cv::Mat l = load_thermal_png(p.left.file, p.t_ns).raw16;
    cv::Mat r = load_thermal_png(p.right.file, p.t_ns).raw16;
    if (l.size() != size) throw DataError(p.left.file, "image size differs from the first image's");
    if (r.size() != size) throw DataError(p.right.file, "image size differs from the left images'");
    return std::make_pair(l, r);
  };
  const auto start = Clock::now();
  std::vector<BoardObservation> observations = detect_boards(
      pairing.pairs.size(), load, stamps, options,
      [&](std::size_t done) { if (progress) progress(done, pairing.pairs.size()); });
  const double detection = seconds_since(start);
  std::size_t found = 0;
  for (const auto& o : observations) found += o.left.found || o.right.found;
  if (found == 0)
    throw DataError(dataset, "the " + std::to_string(options.pattern.width) + "x" + std::to_string(options.pattern.height) +
                                 " asymmetric circle grid was found in none of " + std::to_string(observations.size()) +
                                 " pairs (check --grid, that the board is heated and in view)");
  StereoCalibrationResult result = calibrate_stereo(std::move(observations), size, options);
  result.seconds_detection = detection;
  return result;
}

CalibrationDifference compare_calibrations(const StereoCalibration& estimate, const StereoCalibration& reference) {
  CalibrationDifference d;
  const CameraModel* e[2] = {&estimate.left, &estimate.right};
  const CameraModel* r[2] = {&reference.left, &reference.right};
  for (int c = 0; c < 2; ++c) {
    d.fx_percent[c] = 100.0 * (e[c]->K(0, 0) - r[c]->K(0, 0)) / r[c]->K(0, 0);
    d.fy_percent[c] = 100.0 * (e[c]->K(1, 1) - r[c]->K(1, 1)) / r[c]->K(1, 1);
    d.cx_percent[c] = 100.0 * (e[c]->K(0, 2) - r[c]->K(0, 2)) / r[c]->K(0, 2);
    d.cy_percent[c] = 100.0 * (e[c]->K(1, 2) - r[c]->K(1, 2)) / r[c]->K(1, 2);
  }
  d.baseline_percent = 100.0 * (cv::norm(estimate.T) - cv::norm(reference.T)) / cv::norm(reference.T);
  cv::Vec3d rvec;
  cv::Rodrigues(estimate.R * reference.R.t(), rvec);
  d.rotation_deg = cv::norm(rvec) * 180.0 / M_PI;
  return d;
}

}  // namespace firebot::calib
