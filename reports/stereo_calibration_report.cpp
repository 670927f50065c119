#include "reports/stereo_calibration_report.h"

#include <cmath>
#include <fstream>
#include <sstream>

#include "core/error.h"
#include "reports/svg_plot.h"
#include "slam/point_cloud.h"  // write_file_atomically

namespace firebot::report {
namespace fs = std::filesystem;
namespace {

// Table 4's reprojection errors as the thesis reports them (settings 1-4).
constexpr double kThesisTable4[4] = {0.0311, 0.00619, 0.00707, 0.0244};

Json camera_json(const CameraModel& c) {
  return {{"fx", c.K(0, 0)},          {"fy", c.K(1, 1)},       {"cx", c.K(0, 2)},
          {"cy", c.K(1, 2)},          {"distortion", c.distortion}, {"distortion_model", c.distortion_model}};
}

Json difference_json(const calib::CalibrationDifference& d) {
  Json cams = Json::array();
  for (int c = 0; c < 2; ++c)
    cams.push_back({{"fx_percent", d.fx_percent[c]},
                    {"fy_percent", d.fy_percent[c]},
                    {"cx_percent", d.cx_percent[c]},
                    {"cy_percent", d.cy_percent[c]}});
  return {{"cameras", cams}, {"baseline_percent", d.baseline_percent}, {"rotation_deg", d.rotation_deg}};
}

Json fit_json(const calib::CalibrationFit& f, const std::optional<StereoCalibration>& reference) {
  Json j = {{"name", f.name},
            {"method", f.method},
            {"distortion", f.distortion},
            {"frames_left", f.frames_left},
            {"frames_right", f.frames_right},
            {"frames_stereo", f.frames_stereo},
            {"reprojection_rms_px", f.reprojection_rms_px},
            {"held_out_eq16_rms", f.held_out_epipolar.rms_eq16},
            {"held_out_epipolar_distance_rms_px", f.held_out_epipolar.rms_line_distance_px},
            {"held_out_eq19_dy_rms_px", f.held_out_rows.rms_px},
            {"held_out_points", f.held_out_rows.points},
            {"left", camera_json(f.calibration.left)},
            {"right", camera_json(f.calibration.right)},
            {"R", {{f.calibration.R(0, 0), f.calibration.R(0, 1), f.calibration.R(0, 2)},
                   {f.calibration.R(1, 0), f.calibration.R(1, 1), f.calibration.R(1, 2)},
                   {f.calibration.R(2, 0), f.calibration.R(2, 1), f.calibration.R(2, 2)}}},
            {"T_m", {f.calibration.T[0], f.calibration.T[1], f.calibration.T[2]}},
            {"baseline_m", cv::norm(f.calibration.T)}};
  if (reference) j["versus_reference"] = difference_json(calib::compare_calibrations(f.calibration, *reference));
  return j;
}

std::string fixed(double value, int decimals) { return format_number(value, decimals); }

// The eq. 19 map: one cell per region of the left image, coloured from
// white (0 px) to red (the largest cell), the value written in each.
std::string row_error_svg(const calib::RowError& e, const cv::Size& image) {
  const double scale = 640.0 / std::max(1, image.width);
  const double w = image.width * scale, h = image.height * scale;
  double worst = 0;
  for (double v : e.cell_rms_px)
    if (!std::isnan(v)) worst = std::max(worst, v);
  std::ostringstream s;
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << w << "\" height=\"" << h + 30 << "\">\n";
  s << "<text x=\"4\" y=\"16\" font-family=\"sans-serif\" font-size=\"13\">eq. 19: rectified row difference RMS "
       "per region of the left image [px], held-out frames</text>\n";
  const double cw = w / e.cells_x, ch = h / e.cells_y;
  for (int y = 0; y < e.cells_y; ++y)
    for (int x = 0; x < e.cells_x; ++x) {
      const double v = e.cell_rms_px[static_cast<std::size_t>(y * e.cells_x + x)];
      const int shade = std::isnan(v) || worst <= 0 ? 255 : static_cast<int>(255 - 200 * v / worst);
      s << "<rect x=\"" << x * cw << "\" y=\"" << 24 + y * ch << "\" width=\"" << cw << "\" height=\"" << ch
        << "\" fill=\"" << (std::isnan(v) ? "#dddddd" : "rgb(255," + std::to_string(shade) + "," + std::to_string(shade) + ")")
        << "\" stroke=\"#888\"/>\n";
      s << "<text x=\"" << x * cw + cw / 2 << "\" y=\"" << 24 + y * ch + ch / 2 + 4
        << "\" text-anchor=\"middle\" font-family=\"sans-serif\" font-size=\"12\">"
        << (std::isnan(v) ? "-" : fixed(v, 3)) << "</text>\n";
    }
  s << "</svg>\n";
  return s.str();
}

// Every fitted and held-out grid's outline over the left image.
std::string coverage_svg(const calib::StereoCalibrationResult& r, const calib::StereoCalibrationOptions& o) {
  const double scale = 640.0 / std::max(1, r.image_size.width);
  const double w = r.image_size.width * scale, h = r.image_size.height * scale;
  std::ostringstream s;
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << w << "\" height=\"" << h + 30 << "\">\n";
  s << "<text x=\"4\" y=\"16\" font-family=\"sans-serif\" font-size=\"13\">left image: fitted grids (blue), "
       "held-out grids (grey)</text>\n";
  s << "<rect x=\"0\" y=\"24\" width=\"" << w << "\" height=\"" << h << "\" fill=\"white\" stroke=\"black\"/>\n";
  const int cols = o.pattern.width, rows = o.pattern.height;
  auto outline = [&](std::size_t index, const char* colour) {
    const auto& c = r.observations[index].left.centres;
    const std::size_t corners[4] = {0, static_cast<std::size_t>(cols - 1), static_cast<std::size_t>(rows * cols - 1),
                                    static_cast<std::size_t>((rows - 1) * cols)};
    s << "<polygon fill=\"none\" stroke=\"" << colour << "\" stroke-width=\"1\" points=\"";
    for (std::size_t k : corners) s << c[k].x * scale << "," << 24 + c[k].y * scale << " ";
    s << "\"/>\n";
  };
  for (std::size_t i : r.held_out) outline(i, "#aaaaaa");
  for (std::size_t i : r.selected) outline(i, "#1f5fbf");
  s << "</svg>\n";
  return s.str();
}

// Three significant digits: eq. 16's algebraic residual is ~1e-6 on a good
// calibration, which a fixed number of decimals shows as 0.
std::string significant(double value) {
  std::ostringstream s;
  s.precision(3);
  s << value;
  return s.str();
}

}  // namespace

Json stereo_calibration_json(const calib::StereoCalibrationResult& r, const calib::StereoCalibrationOptions& o,
                             const std::optional<StereoCalibration>& reference) {
  std::size_t left = 0, right = 0, stereo = 0;
  for (const auto& ob : r.observations) {
    left += ob.left.found;
    right += ob.right.found;
    stereo += ob.stereo();
  }
  Json table4 = Json::array();
  for (std::size_t i = 0; i < r.table4.size(); ++i) {
    Json f = fit_json(r.table4[i], reference);
    f["thesis_reprojection_error"] = kThesisTable4[i];
    table4.push_back(f);
  }
  Json map = {{"cells_x", r.result.held_out_rows.cells_x}, {"cells_y", r.result.held_out_rows.cells_y}};
  Json cells = Json::array();
  for (double v : r.result.held_out_rows.cell_rms_px) cells.push_back(std::isnan(v) ? Json() : Json(v));
  map["dy_rms_px"] = cells;
  map["points"] = r.result.held_out_rows.cell_points;
  return {{"options",
           {{"grid", {o.pattern.width, o.pattern.height}},
            {"step_m", o.step_m},
            {"distortion", o.distortion},
            {"mono_first", o.mono_first},
            {"max_frames", o.max_frames},
            {"alpha", o.alpha}}},
          {"image_size", {r.image_size.width, r.image_size.height}},
          {"pairs", r.observations.size()},
          {"grids_found", {{"left", left}, {"right", right}, {"stereo", stereo}}},
          {"frames_fitted", r.selected.size()},
          {"frames_held_out", r.held_out.size()},
          {"held_out_are_fitted", r.held_out == r.selected},
          {"result", fit_json(r.result, reference)},
          {"rectified_baseline_m", r.rectification.baseline},
          {"row_error_map", map},
          {"table4", table4},
          {"seconds", {{"detection", r.seconds_detection}, {"calibration", r.seconds_calibration}}}};
}

void write_stereo_calibration_report(const fs::path& out, const calib::StereoCalibrationResult& r,
                                     const calib::StereoCalibrationOptions& o,
                                     const std::optional<StereoCalibration>& reference) {
  const Json j = stereo_calibration_json(r, o, reference);
  slam::write_file_atomically(out / "stereo_calibration.json", j.dump(2) + "\n");
  slam::write_file_atomically(out / "row_error_map.svg", row_error_svg(r.result.held_out_rows, r.image_size));
  slam::write_file_atomically(out / "coverage.svg", coverage_svg(r, o));

  std::ostringstream md;
  const auto& f = r.result;
  md << "# Stereo calibration\n\n";
  md << "Grid " << o.pattern.width << " x " << o.pattern.height << " (asymmetric), step " << o.step_m * 1000
     << " mm; " << r.observations.size() << " pairs, grid found in " << j["grids_found"]["left"] << " left, "
     << j["grids_found"]["right"] << " right, " << j["grids_found"]["stereo"] << " both; " << r.selected.size()
     << " fitted (chosen for spread of position, size and tilt), " << r.held_out.size() << " held out"
     << (r.held_out == r.selected ? " (too few frames: the fitted ones reused)" : "") << ".\n\n";
  md << "| | left | right |\n|---|---|---|\n";
  md << "| fx, fy [px] | " << fixed(f.calibration.left.K(0, 0), 2) << ", " << fixed(f.calibration.left.K(1, 1), 2)
     << " | " << fixed(f.calibration.right.K(0, 0), 2) << ", " << fixed(f.calibration.right.K(1, 1), 2) << " |\n";
  md << "| cx, cy [px] | " << fixed(f.calibration.left.K(0, 2), 2) << ", " << fixed(f.calibration.left.K(1, 2), 2)
     << " | " << fixed(f.calibration.right.K(0, 2), 2) << ", " << fixed(f.calibration.right.K(1, 2), 2) << " |\n\n";
  md << "Baseline " << fixed(cv::norm(f.calibration.T) * 1000, 2) << " mm, T = (" << fixed(f.calibration.T[0] * 1000, 2)
     << ", " << fixed(f.calibration.T[1] * 1000, 2) << ", " << fixed(f.calibration.T[2] * 1000, 2) << ") mm.\n\n";
  md << "Quality (" << f.method << ", " << f.distortion << "): reprojection RMS " << fixed(f.reprojection_rms_px, 4)
     << " px; on held-out frames eq. 16 RMS " << significant(f.held_out_epipolar.rms_eq16)
     << " (distance to the epipolar line " << fixed(f.held_out_epipolar.rms_line_distance_px, 4)
     << " px), eq. 19 row difference after rectification " << fixed(f.held_out_rows.rms_px, 4) << " px (thesis: 1.09 px).\n\n";
  if (reference) {
    const auto d = calib::compare_calibrations(f.calibration, *reference);
    md << "Against the reference calibration: fx " << fixed(d.fx_percent[0], 3) << " / " << fixed(d.fx_percent[1], 3)
       << " %, fy " << fixed(d.fy_percent[0], 3) << " / " << fixed(d.fy_percent[1], 3) << " %, cx "
       << fixed(d.cx_percent[0], 3) << " / " << fixed(d.cx_percent[1], 3) << " %, cy " << fixed(d.cy_percent[0], 3)
       << " / " << fixed(d.cy_percent[1], 3) << " % (left / right), baseline " << fixed(d.baseline_percent, 3)
       << " %, rotation " << fixed(d.rotation_deg, 4) << " deg.\n\n";
  }
  if (!r.table4.empty()) {
    md << "## Table 4, in this run\n\n";
    md << "| settings | method | k | frames L/R/stereo | reprojection RMS [px] | thesis | eq. 16 RMS | epipolar distance [px] | eq. 19 dy RMS [px] |"
       << (reference ? " baseline err [%] | rotation err [deg] |" : "") << "\n";
    md << "|---|---|---|---|---|---|---|---|---|" << (reference ? "---|---|" : "") << "\n";
    for (std::size_t i = 0; i < r.table4.size(); ++i) {
      const auto& t = r.table4[i];
      md << "| " << t.name << " | " << t.method << " | " << t.distortion << " | " << t.frames_left << "/"
         << t.frames_right << "/" << t.frames_stereo << " | " << fixed(t.reprojection_rms_px, 4) << " | "
         << kThesisTable4[i] << " | " << significant(t.held_out_epipolar.rms_eq16) << " | "
         << fixed(t.held_out_epipolar.rms_line_distance_px, 4) << " | " << fixed(t.held_out_rows.rms_px, 4) << " |";
      if (reference) {
        const auto d = calib::compare_calibrations(t.calibration, *reference);
        md << " " << fixed(d.baseline_percent, 3) << " | " << fixed(d.rotation_deg, 4) << " |";
      }
      md << "\n";
    }
    md << "\nThe thesis's column is what ROS image_pipeline printed for its calibrations; its definition is not "
          "the reprojection RMS of this column, so compare the trend between settings, not the values.\n\n";
  }
  md << "## Where the rows disagree\n\n![eq. 19 per region](row_error_map.svg)\n\n![fitted views](coverage.svg)\n";
  slam::write_file_atomically(out / "stereo_calibration.md", md.str());
}

}  // namespace firebot::report
