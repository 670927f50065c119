#include "datasets/sim/sim_imu_calibration.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>

#include "core/calibration.h"
#include "core/error.h"
#include "datasets/sim/sim_random.h"

namespace firebot::sim {
namespace fs = std::filesystem;
namespace {

constexpr TimestampNs kStartNs = 1'000'000'000;  // as the garage simulator
constexpr double kPositionGapS = 60.0;           // turning the box between positions
constexpr const char* kImuHeader =
    "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
    "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]";

const char* kStatic = "calib-imu-static";
const char* kSix = "calib-six-position";

// ---- options ------------------------------------------------------------------

Json array_json(const double* v, std::size_t n) {
  Json a = Json::array();
  for (std::size_t i = 0; i < n; ++i) a.push_back(v[i]);
  return a;
}

template <std::size_t N>
std::array<double, N> array_from_json(const Json& j, const std::string& name) {
  if (!j.is_array() || j.size() != N)
    throw ConfigError("simulate: option '" + name + "' must be an array of " + std::to_string(N) + " numbers");
  std::array<double, N> a{};
  for (std::size_t i = 0; i < N; ++i) {
    if (!j[i].is_number() || !std::isfinite(j[i].get<double>()))
      throw ConfigError("simulate: option '" + name + "' must hold finite numbers");
    a[i] = j[i].get<double>();
  }
  return a;
}

ParamSchema common_schema(const ImuCalibSimOptions& d) {
  return {
      {"preset", d.preset, "preset the options started from (informational)"},
      {"seed", static_cast<long long>(d.seed), "seed of every random choice", 0.0, 9.0e15},
      {"duration_s", d.duration_s, "length of the static log; of each position for calib-six-position [s]", 1.0, 1.0e6},
      {"rate_hz", d.rate_hz, "IMU rate [Hz]", 1.0, 10000.0},
      {"gyro_noise_density", d.gyro_noise_density, "rad/s/sqrt(Hz)", 0.0, 1.0},
      {"gyro_random_walk", d.gyro_random_walk, "rad/s^2/sqrt(Hz)", 0.0, 1.0},
      {"accel_noise_density", d.accel_noise_density, "m/s^2/sqrt(Hz)", 0.0, 10.0},
      {"accel_random_walk", d.accel_random_walk, "m/s^3/sqrt(Hz)", 0.0, 10.0},
      {"gravity_mps2", d.gravity_mps2, "local gravity [m/s^2]", 9.7, 9.9},
      {"gyro_bias", array_json(d.gyro_bias.data(), 3), "turn-on gyro bias x y z [rad/s]"},
      {"accel_bias", array_json(d.accel_bias.data(), 3), "turn-on accelerometer bias x y z [m/s^2]"},
  };
}

ParamSchema static_schema(const ImuCalibSimOptions& d) {
  ParamSchema s = common_schema(d);
  s.push_back({"gravity_axis", d.gravity_axis, "the axis pointing up", {}, {}, {"x", "-x", "y", "-y", "z", "-z"}});
  s.push_back({"defect_sensor", d.defect_sensor, "sensor of the defective axis", {}, {}, {"accel", "gyro"}});
  s.push_back({"defect_axis", d.defect_axis, "-1 (none) or the defective axis 0..2 (sec. 5.2.2)", -1.0, 2.0});
  s.push_back({"defect_noise_factor", d.defect_noise_factor, "white noise of the defective axis, times", 0.0, 1.0e4});
  s.push_back(
      {"defect_random_walk_factor", d.defect_random_walk_factor, "bias random walk of the defective axis, times", 0.0, 1.0e6});
  return s;
}

ParamSchema six_schema(const ImuCalibSimOptions& d) {
  ParamSchema s = common_schema(d);
  s.push_back({"accel_scale", array_json(d.accel_scale.data(), 3), "S_a diagonal x y z (eq. 20)"});
  s.push_back({"accel_misalignment", array_json(d.accel_misalignment.data(), 6),
               "M_a off-diagonals xy xz yx yz zx zy (row = measured axis, column = true axis; eq. 20)"});
  s.push_back({"gyro_scale", array_json(d.gyro_scale.data(), 3), "S_g diagonal x y z (eq. 21)"});
  s.push_back({"gyro_misalignment", array_json(d.gyro_misalignment.data(), 6), "M_g off-diagonals xy xz yx yz zx zy"});
  s.push_back({"latitude_deg", d.latitude_deg, "latitude psi_l [deg] (Enschede 52.2)", -90.0, 90.0});
  s.push_back({"heading_deg", d.heading_deg, "heading of the body x axis from east [deg]", -360.0, 360.0});
  s.push_back({"earth_rate_radps", d.earth_rate_radps, "omega_e [rad/s]", 0.0, 1.0});
  s.push_back({"placement_error_deg", d.placement_error_deg, "std of a random tilt of each position [deg]", 0.0, 10.0});
  return s;
}

ImuCalibSimOptions preset_defaults(const std::string& preset) {
  ImuCalibSimOptions o;
  o.preset = preset;
  if (preset == kSix) o.duration_s = 600.0;
  return o;
}

// ---- the noise process --------------------------------------------------------

// White noise and bias random walk of both sensors, sample by sample, in
// one portable random stream (sim_random.h): the same seed gives the same
// bytes on every platform.
class NoiseProcess {
 public:
  NoiseProcess(const ImuCalibSimOptions& o, std::uint64_t stream) : rng_(hash_key(o.seed, stream)) {
    const double dt = 1.0 / o.rate_hz;
    for (int a = 0; a < 3; ++a) {
      gyro_white_[a] = o.gyro_noise_density * std::sqrt(o.rate_hz);
      accel_white_[a] = o.accel_noise_density * std::sqrt(o.rate_hz);
      gyro_step_[a] = o.gyro_random_walk * std::sqrt(dt);
      accel_step_[a] = o.accel_random_walk * std::sqrt(dt);
      gyro_bias_[a] = o.gyro_bias[a];
      accel_bias_[a] = o.accel_bias[a];
    }
    if (o.preset == kStatic && o.defect_axis >= 0) {
      const int a = o.defect_axis;
      double* white = o.defect_sensor == "gyro" ? gyro_white_ : accel_white_;
      double* step = o.defect_sensor == "gyro" ? gyro_step_ : accel_step_;
      white[a] *= o.defect_noise_factor;
      step[a] *= o.defect_random_walk_factor;
    }
  }

  // Adds the current bias and white noise, then steps the random walk.
  void corrupt(cv::Vec3d& gyro, cv::Vec3d& accel) {
    for (int a = 0; a < 3; ++a) {
      gyro[a] += gyro_bias_[a] + gyro_white_[a] * rng_.normal();
      accel[a] += accel_bias_[a] + accel_white_[a] * rng_.normal();
      gyro_bias_[a] += gyro_step_[a] * rng_.normal();
      accel_bias_[a] += accel_step_[a] * rng_.normal();
    }
  }
  cv::Vec3d gyro_bias() const { return {gyro_bias_[0], gyro_bias_[1], gyro_bias_[2]}; }
  cv::Vec3d accel_bias() const { return {accel_bias_[0], accel_bias_[1], accel_bias_[2]}; }
  AxisNoise gyro_noise(int a) const { return {gyro_white_[a], gyro_step_[a]}; }
  AxisNoise accel_noise(int a) const { return {accel_white_[a], accel_step_[a]}; }

 private:
  Rng rng_;
  double gyro_white_[3], accel_white_[3], gyro_step_[3], accel_step_[3];
  double gyro_bias_[3], accel_bias_[3];
};

std::size_t sample_count(const ImuCalibSimOptions& o) {
  return static_cast<std::size_t>(std::floor(o.duration_s * o.rate_hz)) + 1;
}

TimestampNs stamp(double t0_s, std::size_t k, double rate_hz) {
  return kStartNs + static_cast<TimestampNs>(std::llround((t0_s + static_cast<double>(k) / rate_hz) * 1e9));
}

// ---- geometry of the positions ---------------------------------------------

cv::Matx33d rot_x(double a) { return {1, 0, 0, 0, std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a)}; }
cv::Matx33d rot_y(double a) { return {std::cos(a), 0, std::sin(a), 0, 1, 0, -std::sin(a), 0, std::cos(a)}; }
cv::Matx33d rot_z(double a) { return {std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a), 0, 0, 0, 1}; }

// Body -> world (east, north, up) of position p, before any placement error:
// the heading, then the turn that brings the named axis up or down.
cv::Matx33d nominal_orientation(const ImuCalibSimOptions& o, int p) {
  const double h = o.heading_deg * M_PI / 180.0, q = M_PI / 2;
  static const std::array<cv::Matx33d, 6> turns = {rot_y(-q), rot_y(q), rot_x(q), rot_x(-q), cv::Matx33d::eye(),
                                                   rot_x(M_PI)};
  return rot_z(h) * turns[static_cast<std::size_t>(p)];
}

// A small random tilt per position (a box on an imperfect table), drawn from
// its own stream so it does not shift the noise.
cv::Matx33d placed_orientation(const ImuCalibSimOptions& o, int p) {
  Rng rng(hash_key(o.seed, 0x5e7, static_cast<std::uint64_t>(p)));
  const double s = o.placement_error_deg * M_PI / 180.0;
  const double ex = s * rng.normal(), ey = s * rng.normal();
  return rot_x(ex) * rot_y(ey) * nominal_orientation(o, p);
}

cv::Matx33d sensor_matrix(const std::array<double, 3>& scale, const std::array<double, 6>& m) {
  return {1 + scale[0], m[0], m[1], m[2], 1 + scale[1], m[3], m[4], m[5], 1 + scale[2]};
}

struct PositionTruth {
  cv::Matx33d R_world_body;
  cv::Vec3d accel_body, gyro_body;       // true specific force and rate in the body
  cv::Vec3d accel_bias_mean, gyro_bias_mean;  // realised over the position
};

// Generates the six positions in order through `sink(position, sample)`;
// returns what each position truly was.
std::vector<PositionTruth> generate_six(const ImuCalibSimOptions& o,
                                        const std::function<void(int, const ImuSample&)>& sink) {
  NoiseProcess noise(o, 0x51c);
  const cv::Matx33d Ta = sensor_matrix(o.accel_scale, o.accel_misalignment);
  const cv::Matx33d Tg = sensor_matrix(o.gyro_scale, o.gyro_misalignment);
  const double lat = o.latitude_deg * M_PI / 180.0;
  const cv::Vec3d earth_enu(0.0, o.earth_rate_radps * std::cos(lat), o.earth_rate_radps * std::sin(lat));
  const cv::Vec3d up_force(0.0, 0.0, o.gravity_mps2);  // specific force at rest points up
  const std::size_t n = sample_count(o);
  std::vector<PositionTruth> truths;
  for (int p = 0; p < 6; ++p) {
    PositionTruth t;
    t.R_world_body = placed_orientation(o, p);
    t.accel_body = t.R_world_body.t() * up_force;
    t.gyro_body = t.R_world_body.t() * earth_enu;
    const cv::Vec3d accel_m = Ta * t.accel_body, gyro_m = Tg * t.gyro_body;
    const double t0 = p * (o.duration_s + kPositionGapS);
    cv::Vec3d bg_sum, ba_sum;
    for (std::size_t k = 0; k < n; ++k) {
      bg_sum += noise.gyro_bias();
      ba_sum += noise.accel_bias();
      ImuSample s{stamp(t0, k, o.rate_hz), gyro_m, accel_m};
      noise.corrupt(s.gyro, s.accel);
      sink(p, s);
    }
    t.gyro_bias_mean = bg_sum / static_cast<double>(n);
    t.accel_bias_mean = ba_sum / static_cast<double>(n);
    truths.push_back(t);
  }
  return truths;
}

cv::Vec3d static_up_force(const ImuCalibSimOptions& o) {
  cv::Vec3d f;
  const char axis = o.gravity_axis.back();
  f[axis - 'x'] = (o.gravity_axis.front() == '-' ? -1.0 : 1.0) * o.gravity_mps2;
  return f;
}

void generate_static(const ImuCalibSimOptions& o, const std::function<void(const ImuSample&)>& sink) {
  NoiseProcess noise(o, 0x57a);
  const cv::Vec3d force = static_up_force(o);
  const std::size_t n = sample_count(o);
  // The Earth rate is left out of the static log: a constant does not change
  // an Allan deviation, and the six-position recording has it.
  for (std::size_t k = 0; k < n; ++k) {
    ImuSample s{stamp(0.0, k, o.rate_hz), cv::Vec3d(), force};
    noise.corrupt(s.gyro, s.accel);
    sink(s);
  }
}

// ---- writing -----------------------------------------------------------------

// data.csv through a large buffer and std::to_chars: no stream formatting
// per field (a 4 h log at 200 Hz is 2.9 million lines).
class CsvWriter {
 public:
  explicit CsvWriter(const fs::path& file) : file_(file), buffer_(1 << 20) {
    out_ = std::fopen(file.c_str(), "wb");
    if (!out_) throw DataError(file, "cannot open file for writing");
    append(kImuHeader);
    append("\n");
  }
  ~CsvWriter() {
    if (out_) std::fclose(out_);
  }
  CsvWriter(const CsvWriter&) = delete;
  CsvWriter& operator=(const CsvWriter&) = delete;

  void add(const ImuSample& s) {
    if (buffer_.size() - used_ < 256) flush();
    char* p = buffer_.data() + used_;
    char* end = buffer_.data() + buffer_.size();
    p = std::to_chars(p, end, s.t_ns).ptr;
    for (int i = 0; i < 6; ++i) {
      *p++ = ',';
      p = std::to_chars(p, end, i < 3 ? s.gyro[i] : s.accel[i - 3], std::chars_format::general, 10).ptr;
    }
    *p++ = '\n';
    used_ = static_cast<std::size_t>(p - buffer_.data());
  }
  void close() {
    flush();
    const bool ok = std::fclose(out_) == 0;
    out_ = nullptr;
    if (!ok) throw DataError(file_, "write error");
  }

 private:
  void append(const std::string& text) {
    std::copy(text.begin(), text.end(), buffer_.data() + used_);
    used_ += text.size();
  }
  void flush() {
    if (used_ > 0 && std::fwrite(buffer_.data(), 1, used_, out_) != used_) throw DataError(file_, "write error");
    used_ = 0;
  }
  fs::path file_;
  std::vector<char> buffer_;
  std::size_t used_ = 0;
  std::FILE* out_ = nullptr;
};

fs::path make_imu_folder(const fs::path& root) {
  const fs::path folder = root / "mav0" / "imu0";
  std::error_code ec;
  fs::create_directories(folder, ec);
  if (ec || !fs::is_directory(folder)) throw DataError(folder, "cannot create folder" + (ec ? ": " + ec.message() : ""));
  return folder;
}

void write_sensor_yaml(const ImuCalibSimOptions& o, const fs::path& imu_folder) {
  ImuModel m;
  m.gyroscope_noise_density = o.gyro_noise_density;
  m.gyroscope_random_walk = o.gyro_random_walk;
  m.accelerometer_noise_density = o.accel_noise_density;
  m.accelerometer_random_walk = o.accel_random_walk;
  m.rate_hz = o.rate_hz;
  write_euroc_imu(imu_folder / "sensor.yaml", m,
                  "firebot simulate --preset " + o.preset + " (the nominal noise; truth.json has every axis)");
}

void write_json(const fs::path& file, const Json& j) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  if (!out) throw DataError(file, "cannot open file for writing");
  out << j.dump(2) << '\n';
  if (!out) throw DataError(file, "write error");
}

Json vec_json(const cv::Vec3d& v) { return Json::array({v[0], v[1], v[2]}); }
Json mat_json(const cv::Matx33d& m) {
  Json rows = Json::array();
  for (int r = 0; r < 3; ++r) rows.push_back(Json::array({m(r, 0), m(r, 1), m(r, 2)}));
  return rows;
}

Json static_truth(const ImuCalibSimOptions& o) {
  const NoiseProcess noise(o, 0x57a);
  Json axes = Json::array();
  for (int a = 0; a < 3; ++a) {
    // Back from the per-sample values to the densities.
    const AxisNoise g = noise.gyro_noise(a), ac = noise.accel_noise(a);
    const double sr = std::sqrt(o.rate_hz);
    axes.push_back({{"axis", std::string(1, static_cast<char>('x' + a))},
                    {"gyro_noise_density", g.noise_density / sr},
                    {"gyro_random_walk", g.random_walk * sr},
                    {"accel_noise_density", ac.noise_density / sr},
                    {"accel_random_walk", ac.random_walk * sr},
                    {"defective", o.defect_axis == a}});
  }
  return {{"kind", "static IMU log for the Allan variance"},
          {"axes", axes},
          {"gyro_bias_initial", array_json(o.gyro_bias.data(), 3)},
          {"accel_bias_initial", array_json(o.accel_bias.data(), 3)},
          {"specific_force", vec_json(static_up_force(o))},
          {"defect",
           o.defect_axis < 0 ? Json(nullptr)
                             : Json{{"sensor", o.defect_sensor},
                                    {"axis", o.defect_axis},
                                    {"noise_factor", o.defect_noise_factor},
                                    {"random_walk_factor", o.defect_random_walk_factor}}}};
}

Json six_truth(const ImuCalibSimOptions& o, const std::vector<PositionTruth>& truths) {
  Json positions = Json::object();
  cv::Vec3d bg, ba;
  for (int p = 0; p < 6; ++p) {
    const PositionTruth& t = truths[static_cast<std::size_t>(p)];
    positions[six_position_names()[static_cast<std::size_t>(p)]] = {
        {"R_world_body", mat_json(t.R_world_body)},
        {"specific_force_body", vec_json(t.accel_body)},
        {"angular_rate_body", vec_json(t.gyro_body)},
        {"accel_bias_mean", vec_json(t.accel_bias_mean)},
        {"gyro_bias_mean", vec_json(t.gyro_bias_mean)}};
    bg += t.gyro_bias_mean / 6.0;
    ba += t.accel_bias_mean / 6.0;
  }
  const cv::Matx33d Ta = sensor_matrix(o.accel_scale, o.accel_misalignment);
  const cv::Matx33d Tg = sensor_matrix(o.gyro_scale, o.gyro_misalignment);
  const double lat = o.latitude_deg * M_PI / 180.0;
  return {{"kind", "six static positions (eqs. 20-27)"},
          {"world", "east north up; R_world_body maps body vectors to it"},
          {"convention", "T = I + S + M: row = measured axis, column = true axis (eqs. 20-21)"},
          {"accel_T", mat_json(Ta)},
          {"accel_scale", array_json(o.accel_scale.data(), 3)},
          {"accel_bias_initial", array_json(o.accel_bias.data(), 3)},
          {"accel_bias_mean", vec_json(ba)},
          {"gyro_T", mat_json(Tg)},
          {"gyro_scale", array_json(o.gyro_scale.data(), 3)},
          {"gyro_bias_initial", array_json(o.gyro_bias.data(), 3)},
          {"gyro_bias_mean", vec_json(bg)},
          {"gravity_mps2", o.gravity_mps2},
          {"earth_rate_vertical_radps", o.earth_rate_radps * std::sin(lat)},
          {"earth_rate_horizontal_radps", o.earth_rate_radps * std::cos(lat)},
          {"positions", positions}};
}

}  // namespace

const std::vector<std::string>& six_position_names() {
  static const std::vector<std::string> names = {"x_up", "x_down", "y_up", "y_down", "z_up", "z_down"};
  return names;
}

bool is_imu_calibration_preset(const std::string& preset) {
  return preset.rfind("calib-imu", 0) == 0 || preset.rfind("calib-six", 0) == 0;
}

std::vector<std::string> imu_calibration_preset_names() { return {kStatic, kSix}; }

ImuCalibSimOptions resolve_imu_calibration_options(const std::string& preset, const Json& overrides) {
  if (preset != kStatic && preset != kSix)
    throw ConfigError("simulate: unknown preset '" + preset + "' (IMU calibration presets: " + kStatic + ", " + kSix +
                      ")");
  const ImuCalibSimOptions d = preset_defaults(preset);
  const Json j = resolve_params(preset == kSix ? six_schema(d) : static_schema(d), overrides,
                                "simulate preset '" + preset + "'");
  ImuCalibSimOptions o = d;
  o.seed = static_cast<std::uint64_t>(j["seed"].get<long long>());
  o.duration_s = j["duration_s"].get<double>();
  o.rate_hz = j["rate_hz"].get<double>();
  o.gyro_noise_density = j["gyro_noise_density"].get<double>();
  o.gyro_random_walk = j["gyro_random_walk"].get<double>();
  o.accel_noise_density = j["accel_noise_density"].get<double>();
  o.accel_random_walk = j["accel_random_walk"].get<double>();
  o.gravity_mps2 = j["gravity_mps2"].get<double>();
  o.gyro_bias = array_from_json<3>(j["gyro_bias"], "gyro_bias");
  o.accel_bias = array_from_json<3>(j["accel_bias"], "accel_bias");
  if (preset == kStatic) {
    o.gravity_axis = j["gravity_axis"].get<std::string>();
    o.defect_sensor = j["defect_sensor"].get<std::string>();
    o.defect_axis = j["defect_axis"].get<int>();
    o.defect_noise_factor = j["defect_noise_factor"].get<double>();
    o.defect_random_walk_factor = j["defect_random_walk_factor"].get<double>();
  } else {
    o.accel_scale = array_from_json<3>(j["accel_scale"], "accel_scale");
    o.accel_misalignment = array_from_json<6>(j["accel_misalignment"], "accel_misalignment");
    o.gyro_scale = array_from_json<3>(j["gyro_scale"], "gyro_scale");
    o.gyro_misalignment = array_from_json<6>(j["gyro_misalignment"], "gyro_misalignment");
    o.latitude_deg = j["latitude_deg"].get<double>();
    o.heading_deg = j["heading_deg"].get<double>();
    o.earth_rate_radps = j["earth_rate_radps"].get<double>();
    o.placement_error_deg = j["placement_error_deg"].get<double>();
  }
  return o;
}

Json to_json(const ImuCalibSimOptions& o) {
  const ParamSchema schema = o.preset == kSix ? six_schema(o) : static_schema(o);
  Json j = Json::object();
  for (const ParamSpec& p : schema) j[p.name] = p.default_value;
  return j;
}

std::vector<ImuSample> static_log_samples(const ImuCalibSimOptions& options) {
  std::vector<ImuSample> samples;
  samples.reserve(sample_count(options));
  generate_static(options, [&](const ImuSample& s) { samples.push_back(s); });
  return samples;
}

std::vector<ImuSample> six_position_samples(const ImuCalibSimOptions& options, int position) {
  std::vector<ImuSample> samples;
  generate_six(options, [&](int p, const ImuSample& s) {
    if (p == position) samples.push_back(s);
  });
  return samples;
}

std::size_t imu_calibration_sample_count(const ImuCalibSimOptions& o) {
  return (o.preset == kSix ? 6 : 1) * sample_count(o);
}

Json imu_calibration_truth(const ImuCalibSimOptions& options) {
  Json truth = options.preset == kSix ? six_truth(options, generate_six(options, [](int, const ImuSample&) {}))
                                      : static_truth(options);
  truth["options"] = to_json(options);
  return truth;
}

std::size_t write_imu_calibration(const ImuCalibSimOptions& o, const fs::path& out, const SampleProgress& progress) {
  const std::size_t total = imu_calibration_sample_count(o);
  std::size_t done = 0;
  auto tick = [&] {
    if (++done % 100000 == 0 && progress) progress(done, total);
  };
  Json truth;
  if (o.preset == kSix) {
    std::vector<std::unique_ptr<CsvWriter>> writers;
    for (const std::string& name : six_position_names()) {
      const fs::path folder = make_imu_folder(out / name);
      write_sensor_yaml(o, folder);
      writers.push_back(std::make_unique<CsvWriter>(folder / "data.csv"));
    }
    const auto truths = generate_six(o, [&](int p, const ImuSample& s) {
      writers[static_cast<std::size_t>(p)]->add(s);
      tick();
    });
    for (auto& w : writers) w->close();
    truth = six_truth(o, truths);
  } else {
    const fs::path folder = make_imu_folder(out);
    write_sensor_yaml(o, folder);
    CsvWriter writer(folder / "data.csv");
    generate_static(o, [&](const ImuSample& s) {
      writer.add(s);
      tick();
    });
    writer.close();
    truth = static_truth(o);
  }
  truth["options"] = to_json(o);
  write_json(out / "truth.json", truth);
  if (progress) progress(total, total);
  return total;
}

}  // namespace firebot::sim
