#include "calib/imu_calibration_document.h"

#include <cstdio>
#include <sstream>

namespace firebot::calib {
namespace {

std::string num(double v, const char* format = "%.4g") {
  char buf[64];
  std::snprintf(buf, sizeof buf, format, v);
  return buf;
}

std::string unit_of(std::size_t channel, bool random_walk) {
  if (channel < 3) return random_walk ? "rad/s^2/sqrt(Hz)" : "rad/s/sqrt(Hz)";
  return random_walk ? "m/s^3/sqrt(Hz)" : "m/s^2/sqrt(Hz)";
}

Json fit_json(const SlopeFit& f) {
  if (!f.found) return nullptr;
  return {{"value", f.value}, {"tau_from_s", f.tau_from}, {"tau_to_s", f.tau_to}, {"points", f.points}};
}

Json vec_json(const cv::Vec3d& v) { return Json::array({v[0], v[1], v[2]}); }
Json mat_json(const cv::Matx33d& m) {
  Json rows = Json::array();
  for (int r = 0; r < 3; ++r) rows.push_back(Json::array({m(r, 0), m(r, 1), m(r, 2)}));
  return rows;
}

Json thesis_json(const ThesisSixPosition& t) {
  return {{"bias", vec_json(t.bias)},
          {"bias_se", vec_json(t.bias_se)},
          {"scale", vec_json(t.scale)},
          {"scale_se", vec_json(t.scale_se)},
          {"misalignment_thesis_index", mat_json(t.misalignment)},
          {"misalignment_se", mat_json(t.misalignment_se)}};
}

Json ls_json(const LeastSquaresSixPosition& l) {
  return {{"T", mat_json(l.T)}, {"T_se", mat_json(l.T_se)}, {"bias", vec_json(l.bias)},
          {"bias_se", vec_json(l.bias_se)}, {"residual_rms", l.residual_rms}};
}

Json six_json(const SixPositionResult& s) {
  return {{"folder", s.folder.string()},
          {"duration_s", s.duration_s},
          {"accel_eqs_22_24_26", thesis_json(s.thesis_accel)},
          {"gyro_eqs_23_25_27", thesis_json(s.thesis_gyro)},
          {"accel_least_squares", ls_json(s.least_squares_accel)},
          {"gyro_least_squares", ls_json(s.least_squares_gyro)},
          {"gyro_scale_determinable", s.gyro_scale_determinable},
          {"result",
           {{"accel_T", mat_json(s.least_squares_accel.T)},
            {"accel_bias", vec_json(s.thesis_accel.bias)},
            {"gyro_bias", vec_json(s.thesis_gyro.bias)},
            {"gyro_scale", s.gyro_scale_determinable ? vec_json(s.thesis_gyro.scale) : Json(nullptr)}}},
          {"notes", s.notes}};
}

std::string row3(const cv::Vec3d& v, const cv::Vec3d& se) {
  // Appended piece by piece: GCC 12 warns (-Wrestrict, falsely) on
  // " " + std::string temporaries here.
  std::string s;
  for (int i = 0; i < 3; ++i) {
    s += ' ';
    s += num(v[i], "%.5g");
    s += " ± ";
    s += num(se[i], "%.2g");
    s += " |";
  }
  return s;
}

void matrix_markdown(std::ostringstream& md, const std::string& title, const cv::Matx33d& m, const cv::Matx33d& se) {
  md << "\n" << title << "\n\n| | x | y | z |\n|---|---|---|---|\n";
  for (int r = 0; r < 3; ++r) {
    md << "| " << static_cast<char>('x' + r) << " |";
    for (int c = 0; c < 3; ++c) md << " " << num(m(r, c), "%.5g") << " ± " << num(se(r, c), "%.2g") << " |";
    md << "\n";
  }
}

void six_markdown(std::ostringstream& md, const SixPositionResult& s) {
  md << "\n## Six-position calibration (eqs. 20-27)\n\nFolder: `" << s.folder.string() << "`\n\n";
  md << "| | x | y | z |\n|---|---|---|---|\n";
  md << "| accel bias, eq. 22 [m/s^2] (the result) |" << row3(s.thesis_accel.bias, s.thesis_accel.bias_se) << "\n";
  md << "| accel bias, least squares [m/s^2] |" << row3(s.least_squares_accel.bias, s.least_squares_accel.bias_se) << "\n";
  md << "| accel scale S(i,i), eq. 24 |" << row3(s.thesis_accel.scale, s.thesis_accel.scale_se) << "\n";
  md << "| gyro bias, eq. 23 [rad/s] |" << row3(s.thesis_gyro.bias, s.thesis_gyro.bias_se) << "\n";
  md << "| gyro scale S(i,i), eq. 25" << (s.gyro_scale_determinable ? "" : " (not determinable)") << " |"
     << row3(s.thesis_gyro.scale, s.thesis_gyro.scale_se) << "\n";
  matrix_markdown(md, "Accelerometer T = I + S + M, least squares (row = measured axis, column = true axis; the result):",
                  s.least_squares_accel.T, s.least_squares_accel.T_se);
  matrix_markdown(md, "Accelerometer misalignment M(i,j), eq. 26 (the thesis's index: axis j read with axis i vertical):",
                  s.thesis_accel.misalignment, s.thesis_accel.misalignment_se);
  matrix_markdown(md, "Gyroscope misalignment M(i,j), eq. 27:", s.thesis_gyro.misalignment, s.thesis_gyro.misalignment_se);
  md << "\nLeast-squares residual: accelerometer " << num(s.least_squares_accel.residual_rms) << " m/s^2, gyroscope "
     << num(s.least_squares_gyro.residual_rms) << " rad/s.\n\n";
  for (const auto& n : s.notes) md << "- " << n << "\n";
}

}  // namespace

std::string noise_summary(const ImuCalibrationResult& r) {
  std::ostringstream out;
  for (std::size_t c = 0; c < 6; ++c) {
    const ChannelNoise& ch = r.channels[c];
    out << ch.name << ": N = ";
    if (ch.fit.white.found)
      out << num(ch.fit.white.value) << " " << unit_of(c, false) << " (tau " << num(ch.fit.white.tau_from, "%.3g")
          << "-" << num(ch.fit.white.tau_to, "%.3g") << " s)";
    else
      out << "not found";
    if (ch.fit.random_walk.found)
      out << ", K = " << num(ch.fit.random_walk.value) << " " << unit_of(c, true) << " (tau "
          << num(ch.fit.random_walk.tau_from, "%.3g") << "-" << num(ch.fit.random_walk.tau_to, "%.3g") << " s)";
    else
      out << ", K <= " << num(ch.fit.random_walk_bound) << " " << unit_of(c, true) << " (upper bound)";
    out << "\n";
    if (!ch.fit.note.empty()) out << "  " << ch.fit.note << "\n";
  }
  return out.str();
}

Json to_json(const ImuCalibrationResult& r) {
  Json axes = Json::array();
  for (std::size_t c = 0; c < 6; ++c) {
    const ChannelNoise& ch = r.channels[c];
    axes.push_back({{"name", ch.name},
                    {"noise_density", fit_json(ch.fit.white)},
                    {"random_walk", fit_json(ch.fit.random_walk)},
                    {"random_walk_upper_bound", ch.fit.random_walk_bound},
                    {"random_walk_bound_tau_s", ch.fit.bound_tau},
                    {"minimum_adev", ch.fit.minimum_adev},
                    {"minimum_tau_s", ch.fit.minimum_tau},
                    {"note", ch.fit.note},
                    {"tau_s", ch.curve.tau},
                    {"adev", ch.curve.adev}});
  }
  Json defects = Json::array();
  for (const DefectFinding& d : r.defects) defects.push_back({{"axis", r.channels[d.channel].name}, {"reason", d.reason}});
  Json j = {{"static_log", r.log_file.string()},
            {"samples", r.samples},
            {"duration_s", r.duration_s},
            {"rate_hz", r.rate_hz},
            {"axes", axes},
            {"defects", defects},
            {"model",
             {{"gyroscope_noise_density", r.model.gyroscope_noise_density},
              {"gyroscope_random_walk", r.model.gyroscope_random_walk},
              {"accelerometer_noise_density", r.model.accelerometer_noise_density},
              {"accelerometer_random_walk", r.model.accelerometer_random_walk},
              {"rate_hz", r.model.rate_hz},
              {"notes", r.model_notes}}},
            {"warnings", r.warnings},
            {"timing_s", {{"read_csv", r.read_seconds}, {"allan", r.allan_seconds}}}};
  if (r.datasheet)
    j["datasheet"] = {{"gyroscope_noise_density", (*r.datasheet)[0].noise_density},
                      {"gyroscope_random_walk", (*r.datasheet)[0].random_walk},
                      {"accelerometer_noise_density", (*r.datasheet)[1].noise_density},
                      {"accelerometer_random_walk", (*r.datasheet)[1].random_walk}};
  j["six_position"] = r.six_position ? six_json(*r.six_position) : Json(nullptr);
  return j;
}

std::string to_markdown(const ImuCalibrationResult& r) {
  std::ostringstream md;
  md << "# IMU calibration\n\nStatic log: `" << r.log_file.string() << "`, " << r.samples << " samples, "
     << num(r.duration_s / 3600.0, "%.2f") << " h at " << num(r.rate_hz, "%.1f") << " Hz.\n\n";
  md << "## Noise from the Allan deviation (allan.svg)\n\n"
     << "N is read on the fitted -1/2 line at tau = 1 s, K on the fitted +1/2 line at tau = 3 s (thesis sec. 4.1.4).\n\n"
     << "| axis | N | fit range [s] | K | fit range [s] |\n|---|---|---|---|---|\n";
  for (std::size_t c = 0; c < 6; ++c) {
    const NoiseFit& f = r.channels[c].fit;
    md << "| " << r.channels[c].name << " | "
       << (f.white.found ? num(f.white.value) + " " + unit_of(c, false) : "-") << " | "
       << (f.white.found ? num(f.white.tau_from, "%.3g") + " - " + num(f.white.tau_to, "%.3g") : "-") << " | "
       << (f.random_walk.found ? num(f.random_walk.value) : "<= " + num(f.random_walk_bound) + " (bound)") << " "
       << unit_of(c, true) << " | "
       << (f.random_walk.found ? num(f.random_walk.tau_from, "%.3g") + " - " + num(f.random_walk.tau_to, "%.3g") : "-")
       << " |\n";
  }
  md << "\n## Defect check\n\n";
  if (r.defects.empty()) md << "No axis flagged.\n";
  for (const DefectFinding& d : r.defects) md << "- **flagged** " << d.reason << "\n";
  md << "\n## Noise model written (imu0/sensor.yaml)\n\n"
     << "| | noise density | random walk |\n|---|---|---|\n"
     << "| gyroscope | " << num(r.model.gyroscope_noise_density) << " rad/s/sqrt(Hz) | "
     << num(r.model.gyroscope_random_walk) << " rad/s^2/sqrt(Hz) |\n"
     << "| accelerometer | " << num(r.model.accelerometer_noise_density) << " m/s^2/sqrt(Hz) | "
     << num(r.model.accelerometer_random_walk) << " m/s^3/sqrt(Hz) |\n\n";
  for (const auto& n : r.model_notes) md << "- " << n << "\n";
  if (r.six_position) six_markdown(md, *r.six_position);
  if (!r.warnings.empty()) {
    md << "\n## Warnings\n\n";
    for (const auto& w : r.warnings) md << "- " << w << "\n";
  }
  return md.str();
}

}  // namespace firebot::calib
