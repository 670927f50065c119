#include "reports/cam_imu_report.h"

#include <Eigen/LU>
#include <cmath>
#include <cstdio>
#include <limits>

#include "reports/svg_line_chart.h"
#include "reports/svg_plot.h"

namespace firebot::report {
namespace {

std::string num(double v, int decimals) { return format_number(v, decimals); }

std::string matrix_rows(const cv::Matx44d& T, int rows) {
  std::string s;
  for (int r = 0; r < rows; ++r) {
    s += "    [";
    for (int c = 0; c < 4; ++c) s += (c ? ", " : "") + num(T(r, c), 6);
    s += "]\n";
  }
  return s;
}

}  // namespace

std::string cam_imu_markdown(const calib::CamImuResult& r, const CamImuReport& rep) {
  std::string md = "# Camera-IMU calibration\n\n";
  md += "Dataset: `" + rep.dataset + "`. " + std::to_string(r.tracked) + " of " + std::to_string(r.frames) +
        " frames tracked (stereo SLAM, no IMU), " + std::to_string(r.rate_samples) + " rate intervals of " +
        num(r.frame_period_s * 1e3, 1) + " ms, " + std::to_string(r.imu_samples) + " IMU samples; tracking " +
        num(rep.tracking_s, 1) + " s, all " + num(rep.total_s, 1) + " s.\n\n";
  md += "## Time offset\n\n";
  md += "**" + num(r.offset_s * 1e3, 2) + " ms** (IMU stamp - camera stamp of one instant; positive: the IMU lags), " +
        (r.offset_refined ? "refined by the SLAM's estimator" : "the FFT's") + ".\n\n";
  md += "| step | offset | quality |\n|---|---|---|\n";
  md += "| normalised cross-correlation of \\|omega\\| (FFT, parabola) | " + num(r.peak.lag_s * 1e3, 2) +
        " ms | correlation " + num(r.peak.correlation, 3) + ", next best alignment " +
        (r.peak.second_correlation > -1 ? num(r.peak.second_correlation, 3) : std::string("none")) + " |\n";
  md += "| SLAM estimator (integrated gyro vs visual rotation, all axes) | " +
        (r.check.ok ? num(r.check.offset_s * 1e3, 2) + " ms | contrast " + num(r.check.contrast, 2) + " (1: flat)"
                    : std::string("- | ") + markdown_cell(r.check.reason)) +
        " |\n\n";
  md += "This is the offset between the image *content* and the IMU: a microbolometer's image lags the scene by "
        "about its thermal time constant (8-12 ms), so the clocks differ by that much more. It is the value for the "
        "SLAM's `imu.time_offset_s`.\n\n";
  md += "## Rotation\n\n```\nR_cam0_imu (p_cam0 = R p_imu)\n";
  for (int i = 0; i < 3; ++i)
    md += "    [" + num(r.R_cam_imu(i, 0), 5) + ", " + num(r.R_cam_imu(i, 1), 5) + ", " + num(r.R_cam_imu(i, 2), 5) + "]\n";
  md += "```\n\n";
  md += "det = " + num(r.R_cam_imu.determinant(), 6) + "; " + std::to_string(r.pairs) + " synchronised pairs (" +
        std::to_string(r.outliers) + " outliers dropped). Residual RMS of omega_cam - R omega_imu: " +
        num(r.residual_rms_rad_s, 4) + " rad/s (x " + num(r.residual_rms_axis[0], 4) + ", y " +
        num(r.residual_rms_axis[1], 4) + ", z " + num(r.residual_rms_axis[2], 4) + ") against a camera rate RMS of " +
        num(r.rate_rms_rad_s, 3) + " rad/s.\n\n";
  md += "Excitation (RMS camera rate along its principal axes): " + num(r.excitation[0], 3) + ", " +
        num(r.excitation[1], 3) + ", " + num(r.excitation[2], 3) +
        " rad/s: the smallest should stand well above the residual RMS, or the rotation about that axis rests on "
        "noise.\n\n";
  md += "Gyro bias removed: [" + num(r.fitted_bias[0], 5) + ", " + num(r.fitted_bias[1], 5) + ", " +
        num(r.fitted_bias[2], 5) + "] rad/s" +
        (r.still_bias ? " (still start of " + num(r.still_start_s, 2) + " s, plus the constant fitted with the rotation)"
                      : " (no still start: the constant fitted with the rotation)") +
        ".\n\n";
  md += "## T_BS written (body = the IMU's body frame)\n\nThe translation is **not estimated**: " +
        rep.translation_source + ".\n\n```\ncam0 T_BS\n" + matrix_rows(rep.T_BS_cam0, 4) + "cam1 T_BS\n" +
        matrix_rows(rep.T_BS_cam1, 4) + "```\n\n";
  if (!r.warnings.empty()) {
    md += "## Warnings\n\n";
    for (const auto& w : r.warnings) md += "- " + w + "\n";
    md += "\n";
  }
  md += "Plot: `cam_imu_rates.svg`.\n";
  return md;
}

std::string cam_imu_rates_svg(const calib::CamImuResult& r) {
  LinePanel norms{"|omega| after synchronisation (IMU shifted by " + num(r.offset_s * 1e3, 1) + " ms)", "time [s]",
                  "rad/s", {{"camera", {}, {}}, {"IMU, rotated", {}, {}}}};
  LinePanel residual{"residual omega_cam - R omega_imu per camera axis", "time [s]", "rad/s",
                     {{"x", {}, {}}, {"y", {}, {}}, {"z", {}, {}}}};
  const double t0 = r.t_s.empty() ? 0.0 : r.t_s.front();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (std::size_t i = 0; i < r.t_s.size(); ++i) {
    // A gap in the tracking breaks the lines.
    if (i > 0 && r.t_s[i] - r.t_s[i - 1] > 1.5 * r.frame_period_s) {
      for (auto* p : {&norms, &residual})
        for (auto& s : p->series) s.x.push_back(nan), s.y.push_back(nan);
    }
    const double t = r.t_s[i] - t0;
    const Eigen::Vector3d e = r.omega_cam[i] - r.omega_imu_rotated[i];
    norms.series[0].x.push_back(t);
    norms.series[0].y.push_back(r.omega_cam[i].norm());
    norms.series[1].x.push_back(t);
    norms.series[1].y.push_back(r.omega_imu_rotated[i].norm());
    for (int k = 0; k < 3; ++k) {
      residual.series[static_cast<std::size_t>(k)].x.push_back(t);
      residual.series[static_cast<std::size_t>(k)].y.push_back(e[k]);
    }
  }
  return line_chart_svg({norms, residual});
}

}  // namespace firebot::report
