#include "datasets/sim/sim_calibration_board.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "core/camera_models.h"
#include "core/error.h"
#include "datasets/asl_dataset.h"
#include "datasets/sim/sim_parallel.h"
#include "datasets/sim/sim_random.h"
#include "datasets/sim/simulator.h"

namespace firebot::sim {
namespace fs = std::filesystem;
namespace {

cv::Matx33d axis_angle(const cv::Vec3d& axis, double angle) {
  cv::Matx33d R;
  cv::Rodrigues(cv::Vec3d(axis * (angle / std::max(cv::norm(axis), 1e-300))), R);
  return R;
}

// The rotation taking the camera's z axis onto `direction` (unit), the
// smallest one: a board held square to the line of sight.
cv::Matx33d facing(const cv::Vec3d& direction) {
  const cv::Vec3d z(0, 0, 1);
  const cv::Vec3d axis = z.cross(direction);
  const double s = cv::norm(axis), c = z.dot(direction);
  if (s < 1e-12) return cv::Matx33d::eye();
  return axis_angle(axis, std::atan2(s, c));
}

// Undistorted rays (x, y, 1) of every pixel centre of a camera.
std::vector<cv::Vec3d> pixel_rays(const CameraModel& camera) {
  std::vector<cv::Point2d> pixels;
  pixels.reserve(static_cast<std::size_t>(camera.resolution.area()));
  for (int v = 0; v < camera.resolution.height; ++v)
    for (int u = 0; u < camera.resolution.width; ++u) pixels.emplace_back(u, v);
  const auto normalised = undistort_points(camera, pixels);
  std::vector<cv::Vec3d> rays(normalised.size());
  for (std::size_t i = 0; i < rays.size(); ++i) rays[i] = {normalised[i].x, normalised[i].y, 1.0};
  return rays;
}

}  // namespace

ParamSchema board_option_schema() {
  const BoardOptions d;
  return {
      {"seed", static_cast<long long>(d.seed), "seed of every random choice", 0.0, {}},
      {"frames", d.frames, "board poses (stereo pairs)", 1.0, 100000.0},
      {"fps", d.fps, "frame rate of the stamps [Hz]", 0.1, 200.0},
      {"columns", d.columns, "circles per row (OpenCV's asymmetric grid width)", 2.0, 20.0},
      {"rows", d.rows, "rows of circles", 3.0, 40.0},
      {"step_m", d.step_m, "grid step [m] (OpenCV's square size)", 0.005, 0.5},
      {"circle_diameter_m", d.circle_diameter_m, "circle diameter [m]", 0.002, 0.4},
      {"margin_m", d.margin_m, "board beyond the outer circles [m]", 0.0, 0.5},
      {"warm_circles", d.warm_circles, "true: warm circles on a cooler board; false: cool holes in a heated board"},
      {"ambient_c", d.ambient_c, "background temperature [degC]", -40.0, 200.0},
      {"board_c", d.board_c, "board temperature [degC]", -40.0, 200.0},
      {"circle_c", d.circle_c, "circle temperature [degC]", -40.0, 200.0},
      {"heating_gradient_c", d.heating_gradient_c, "board warmer at one edge than the other by this [degC]", 0.0,
       100.0},
      {"heat_blur_mm", d.heat_blur_mm, "heat spread in the board (Gaussian sigma) [mm]", 0.0, 20.0},
      {"min_distance_m", d.min_distance_m, "nearest board distance [m]", 0.1, 20.0},
      {"max_distance_m", d.max_distance_m, "farthest board distance [m]", 0.1, 20.0},
      {"max_tilt_deg", d.max_tilt_deg, "largest tilt of the board from facing the camera [deg]", 0.0, 80.0},
      {"max_roll_deg", d.max_roll_deg, "largest in-plane rotation [deg]", 0.0, 45.0},
      {"border_fraction", d.border_fraction, "share of poses aimed at the image's outer 20 %", 0.0, 1.0},
      {"camera_preset", d.camera_preset, "simulator preset whose cameras and detector render the board", {}, {},
       preset_names()},
  };
}

BoardOptions resolve_board_options(const Json& overrides) {
  const Json j = resolve_params(board_option_schema(), overrides, "simulate preset 'calib-board'");
  BoardOptions o;
  o.seed = static_cast<std::uint64_t>(j["seed"].get<long long>());
  o.frames = j["frames"].get<int>();
  o.fps = j["fps"].get<double>();
  o.columns = j["columns"].get<int>();
  o.rows = j["rows"].get<int>();
  o.step_m = j["step_m"].get<double>();
  o.circle_diameter_m = j["circle_diameter_m"].get<double>();
  o.margin_m = j["margin_m"].get<double>();
  o.warm_circles = j["warm_circles"].get<bool>();
  o.ambient_c = j["ambient_c"].get<double>();
  o.board_c = j["board_c"].get<double>();
  o.circle_c = j["circle_c"].get<double>();
  o.heating_gradient_c = j["heating_gradient_c"].get<double>();
  o.heat_blur_mm = j["heat_blur_mm"].get<double>();
  o.min_distance_m = j["min_distance_m"].get<double>();
  o.max_distance_m = j["max_distance_m"].get<double>();
  o.max_tilt_deg = j["max_tilt_deg"].get<double>();
  o.max_roll_deg = j["max_roll_deg"].get<double>();
  o.border_fraction = j["border_fraction"].get<double>();
  o.camera_preset = j["camera_preset"].get<std::string>();
  if (o.min_distance_m > o.max_distance_m)
    throw ConfigError("simulate preset 'calib-board': min_distance_m > max_distance_m");
  if (o.circle_diameter_m >= std::sqrt(2.0) * o.step_m)
    throw ConfigError("simulate preset 'calib-board': circles of diameter " + std::to_string(o.circle_diameter_m) +
                      " m overlap at a step of " + std::to_string(o.step_m) + " m (neighbours are step * sqrt 2 apart)");
  return o;
}

Json to_json(const BoardOptions& o) {
  return {{"seed", o.seed},
          {"frames", o.frames},
          {"fps", o.fps},
          {"columns", o.columns},
          {"rows", o.rows},
          {"step_m", o.step_m},
          {"circle_diameter_m", o.circle_diameter_m},
          {"margin_m", o.margin_m},
          {"warm_circles", o.warm_circles},
          {"ambient_c", o.ambient_c},
          {"board_c", o.board_c},
          {"circle_c", o.circle_c},
          {"heating_gradient_c", o.heating_gradient_c},
          {"heat_blur_mm", o.heat_blur_mm},
          {"min_distance_m", o.min_distance_m},
          {"max_distance_m", o.max_distance_m},
          {"max_tilt_deg", o.max_tilt_deg},
          {"max_roll_deg", o.max_roll_deg},
          {"border_fraction", o.border_fraction},
          {"camera_preset", o.camera_preset}};
}

BoardSimulator::BoardSimulator(BoardOptions board, SimOptions camera)
    : board_(std::move(board)), camera_(std::move(camera)), calibration_(simulated_calibration(camera_)) {
  calibration_.left.rate_hz = calibration_.right.rate_hz = board_.fps;
  {
    Rng rng(hash_key(board_.seed, 0x67ad));
    const double angle = rng.uniform(0.0, 2.0 * M_PI);
    gradient_direction_ = {std::cos(angle), std::sin(angle)};
  }
  rays_[0] = pixel_rays(calibration_.left);
  rays_[1] = pixel_rays(calibration_.right);
  const auto points = object_points();
  const cv::Vec3d grid_centre((2.0 * (board_.columns - 1) + 1.0) * board_.step_m / 2.0,
                              (board_.rows - 1) * board_.step_m / 2.0, 0.0);
  const cv::Size size = calibration_.left.resolution;
  for (int frame = 0; frame < board_.frames; ++frame) {
    Rng rng(hash_key(board_.seed, 0xb0a2d, static_cast<std::uint64_t>(frame)));
    cv::Matx33d R;
    cv::Vec3d t;
    // Retry until the whole grid is in the left image: a user looks at the
    // live image and moves the board back in (the last try is kept anyway).
    for (int attempt = 0; attempt < 40; ++attempt) {
      double u = 0, v = 0;
      if (rng.uniform() < board_.border_fraction) {
        const double a = rng.uniform(0.0, 0.2), b = rng.uniform();
        const int side = static_cast<int>(rng.uniform() * 4.0);
        const double edge = side % 2 == 0 ? a : 1.0 - a;
        u = (side < 2 ? edge : b) * size.width;
        v = (side < 2 ? b : edge) * size.height;
      } else {
        u = rng.uniform(0.2, 0.8) * size.width;
        v = rng.uniform(0.2, 0.8) * size.height;
      }
      const cv::Point2d ray = undistort_points(calibration_.left, {cv::Point2d(u, v)})[0];
      cv::Vec3d direction(ray.x, ray.y, 1.0);
      direction /= cv::norm(direction);
      const double distance = rng.uniform(board_.min_distance_m, board_.max_distance_m);
      const double tilt = rng.uniform(0.0, board_.max_tilt_deg) * M_PI / 180.0;
      const double azimuth = rng.uniform(0.0, 2.0 * M_PI);
      const double roll = rng.uniform(-board_.max_roll_deg, board_.max_roll_deg) * M_PI / 180.0;
      R = facing(direction) * axis_angle({std::cos(azimuth), std::sin(azimuth), 0.0}, tilt) *
          axis_angle({0, 0, 1}, roll);
      t = direction * distance - R * grid_centre;
      bool inside = true;
      std::vector<cv::Point3d> in_camera;
      for (const auto& p : points) {
        const cv::Vec3d q = R * cv::Vec3d(p.x, p.y, p.z) + t;
        in_camera.emplace_back(q[0], q[1], q[2]);
      }
      for (const cv::Point2d& px : project_points(calibration_.left, in_camera))
        inside = inside && px.x > 8 && px.y > 8 && px.x < size.width - 9 && px.y < size.height - 9;
      if (inside) break;
    }
    R_.push_back(R);
    t_.push_back(t);
  }
}

std::vector<cv::Point3d> BoardSimulator::object_points() const {
  std::vector<cv::Point3d> points;
  for (int i = 0; i < board_.rows; ++i)
    for (int j = 0; j < board_.columns; ++j) points.emplace_back((2 * j + i % 2) * board_.step_m, i * board_.step_m, 0.0);
  return points;
}

cv::Matx33d BoardSimulator::board_rotation(int frame) const { return R_.at(static_cast<std::size_t>(frame)); }
cv::Vec3d BoardSimulator::board_translation(int frame) const { return t_.at(static_cast<std::size_t>(frame)); }

std::vector<cv::Point2d> BoardSimulator::true_centres(int camera, int frame) const {
  const CameraModel& model = camera == 0 ? calibration_.left : calibration_.right;
  std::vector<cv::Point3d> in_camera;
  for (const auto& p : object_points()) {
    cv::Vec3d q = board_rotation(frame) * cv::Vec3d(p.x, p.y, p.z) + board_translation(frame);
    if (camera == 1) q = calibration_.R * q + calibration_.T;
    in_camera.emplace_back(q[0], q[1], q[2]);
  }
  auto pixels = project_points(model, in_camera);
  for (const cv::Point2d& px : pixels)
    if (!(px.x >= 0 && px.y >= 0 && px.x <= model.resolution.width - 1 && px.y <= model.resolution.height - 1))
      return {};
  return pixels;
}

double BoardSimulator::temperature(double x, double y) const {
  const double s = board_.step_m;
  const double width = (2.0 * (board_.columns - 1) + 1.0) * s;
  const double height = (board_.rows - 1) * s;
  const double m = board_.margin_m;
  if (x < -m || y < -m || x > width + m || y > height + m) return std::nan("");
  // The nearest circle is in the row of y or a neighbouring one.
  double nearest = 1e9;
  const int row = static_cast<int>(std::lround(y / s));
  for (int i = std::max(0, row - 1); i <= std::min(board_.rows - 1, row + 1); ++i) {
    const int shift = i % 2;
    const int j = std::clamp(static_cast<int>(std::lround((x / s - shift) / 2.0)), 0, board_.columns - 1);
    nearest = std::min(nearest, std::hypot(x - (2 * j + shift) * s, y - i * s));
  }
  // A disc blurred by a Gaussian of sigma << radius: the edge profile is erfc.
  const double radius = board_.circle_diameter_m / 2.0;
  const double sigma = std::max(board_.heat_blur_mm * 1e-3, 1e-6);
  const double inside = 0.5 * std::erfc((nearest - radius) / (std::sqrt(2.0) * sigma));
  // The heating gradient over the board's extent, zero at its centre.
  const double extent = std::hypot(width, height) / 2.0;
  const double along = ((x - width / 2.0) * gradient_direction_[0] + (y - height / 2.0) * gradient_direction_[1]) / extent;
  const double warming = 0.5 * board_.heating_gradient_c * along;
  const double board_c = board_.board_c + warming;
  const double circle_c = board_.warm_circles ? board_.circle_c + warming : board_.ambient_c;
  return board_c + (circle_c - board_c) * inside;
}

cv::Mat BoardSimulator::render(int camera, int frame) const {
  const CameraModel& model = camera == 0 ? calibration_.left : calibration_.right;
  const int w = model.resolution.width, h = model.resolution.height;
  // Board -> this camera, then the camera centre and rays in board coordinates.
  cv::Matx33d R = board_rotation(frame);
  cv::Vec3d t = board_translation(frame);
  if (camera == 1) {
    t = calibration_.R * t + calibration_.T;
    R = calibration_.R * R;
  }
  const cv::Matx33d R_bc = R.t();
  const cv::Vec3d origin = -(R_bc * t);
  const std::vector<cv::Vec3d>& rays = rays_[camera];
  cv::Mat celsius(h, w, CV_64F);
  // 2 x 2 samples per pixel; a sample's ray comes from the pixel's ray and
  // the differences to its neighbours (the distortion is smooth at this scale).
  const double offsets[2] = {-0.25, 0.25};
  for (int v = 0; v < h; ++v) {
    double* row = celsius.ptr<double>(v);
    for (int u = 0; u < w; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * static_cast<std::size_t>(w) + static_cast<std::size_t>(u);
      const cv::Vec3d du = u + 1 < w ? rays[i + 1] - rays[i] : rays[i] - rays[i - 1];
      const cv::Vec3d dv = v + 1 < h ? rays[i + static_cast<std::size_t>(w)] - rays[i]
                                     : rays[i] - rays[i - static_cast<std::size_t>(w)];
      double sum = 0.0;
      for (double a : offsets)
        for (double b : offsets) {
          const cv::Vec3d ray = rays[i] + du * a + dv * b;
          const cv::Vec3d d = R_bc * ray;
          double value = std::nan("");
          if (d[2] != 0.0) {
            const double s = -origin[2] / d[2];
            if (s > 0) value = temperature(origin[0] + s * d[0], origin[1] + s * d[1]);
          }
          // Behind the board: a wall at ambient temperature with a gentle
          // gradient across the view (fixed to the camera: the rig stands still).
          if (std::isnan(value)) value = board_.ambient_c + 1.5 * ray[1] + 0.8 * std::sin(2.0 * ray[0]);
          sum += value;
        }
      row[u] = sum / 4.0;
    }
  }
  cv::Mat counts = (celsius - 15.0) * camera_.counts_per_c + camera_.counts_at_15c;
  const double blur = camera == 0 ? camera_.optics_blur_px : camera_.right_optics_blur_px;
  if (blur > 0) cv::GaussianBlur(counts, counts, cv::Size(0, 0), blur, blur, cv::BORDER_REFLECT);
  const double gain = camera == 0 ? 1.0 : camera_.right_gain;
  const double offset = camera == 0 ? 0.0 : camera_.right_offset_counts;
  cv::Mat out(h, w, CV_16UC1);
  for (int v = 0; v < h; ++v) {
    const double* in = counts.ptr<double>(v);
    std::uint16_t* o = out.ptr<std::uint16_t>(v);
    for (int u = 0; u < w; ++u) {
      const std::uint64_t key = hash_key(board_.seed ^ 0x6f61'7264ULL, static_cast<std::uint64_t>(frame),
                                         static_cast<std::uint64_t>(camera),
                                         static_cast<std::uint64_t>(v) * static_cast<std::uint64_t>(w) +
                                             static_cast<std::uint64_t>(u));
      const double value = camera_.counts_at_15c + gain * (in[u] - camera_.counts_at_15c) + offset +
                           camera_.temporal_noise_counts * normal_from_hash(key);
      // 14-bit data shifted left by 2, as the garage drives.
      const double clamped = std::clamp(std::round(value / 4.0), 0.0, 16383.0) * 4.0;
      o[u] = static_cast<std::uint16_t>(clamped);
    }
  }
  return out;
}

void BoardSimulator::write(const fs::path& root, const std::function<void(int, int)>& progress) const {
  AslWriter writer(root);
  fs::create_directories(root / "truth");
  write_opencv_stereo(root / "truth" / "stereo.yaml", calibration_);
  write_euroc_camera(root / "truth" / "cam0_sensor.yaml", calibration_.left, "true left camera (calib-board)");
  StereoCalibration euroc = calibration_;
  euroc.right.T_BS = right_T_BS(euroc);  // cam0 is the body
  write_euroc_camera(root / "truth" / "cam1_sensor.yaml", euroc.right, "true right camera (calib-board)");

  Json frames = Json::array();
  const int n = board_.frames;
  const int batch = 8;  // pairs rendered in parallel, then written in order
  for (int first = 0; first < n; first += batch) {
    const int count = std::min(batch, n - first);
    std::vector<cv::Mat> images(static_cast<std::size_t>(2 * count));
    parallel_for(2 * count, camera_.threads, [&](int k) {
      images[static_cast<std::size_t>(k)] = render(k % 2, first + k / 2);
    });
    for (int k = 0; k < count; ++k) {
      const int frame = first + k;
      const TimestampNs t_ns = Simulator::kStartNs + static_cast<TimestampNs>(std::llround(frame * 1e9 / board_.fps));
      writer.add_image(0, t_ns, images[static_cast<std::size_t>(2 * k)]);
      writer.add_image(1, t_ns, images[static_cast<std::size_t>(2 * k + 1)]);
      cv::Vec3d rvec;
      cv::Rodrigues(board_rotation(frame), rvec);
      const cv::Vec3d tr = board_translation(frame);
      frames.push_back({{"t_ns", t_ns},
                        {"rvec_board_to_cam0", {rvec[0], rvec[1], rvec[2]}},
                        {"t_board_to_cam0_m", {tr[0], tr[1], tr[2]}},
                        {"grid_in_cam0", !true_centres(0, frame).empty()},
                        {"grid_in_cam1", !true_centres(1, frame).empty()}});
      if (progress) progress(frame + 1, n);
    }
  }
  writer.flush();
  Json points = Json::array();
  for (const auto& p : object_points()) points.push_back({p.x, p.y, p.z});
  const Json truth = {{"kind", "calib-board"},
                      {"board", to_json(board_)},
                      {"camera_options", to_json(camera_)},
                      {"object_points_m", points},
                      {"frames", frames}};
  const fs::path truth_file = root / "truth.json";
  std::ofstream out(truth_file);
  out << truth.dump(1) << '\n';
  if (!out) throw DataError(truth_file, "cannot write");
}

}  // namespace firebot::sim
