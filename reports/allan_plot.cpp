#include "reports/allan_plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "reports/svg_plot.h"

namespace firebot::report {
namespace {

constexpr double kPanelW = 520, kPanelH = 380, kLeft = 70, kTop = 40, kPlotW = 420, kPlotH = 290;
const char* kAxisColours[3] = {"#d62728", "#2ca02c", "#1f77b4"};

// Decade-aligned log range of the positive values.
struct LogRange {
  double lo = 0, hi = 1;  // log10
  void fit(double v) {
    if (!(v > 0)) return;
    const double l = std::log10(v);
    if (empty) {
      lo = hi = l;
      empty = false;
    }
    lo = std::min(lo, l);
    hi = std::max(hi, l);
  }
  void round_out() {
    lo = std::floor(lo);
    hi = std::max(lo + 1, std::ceil(hi));
  }
  bool empty = true;
};

struct Panel {
  double x0;  // left edge of the panel
  LogRange tx, ty;
  double px(double tau) const { return x0 + kLeft + (std::log10(tau) - tx.lo) / (tx.hi - tx.lo) * kPlotW; }
  double py(double s) const { return kTop + kPlotH - (std::log10(s) - ty.lo) / (ty.hi - ty.lo) * kPlotH; }
};

std::string fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", v);
  return buf;
}

void polyline(std::ostringstream& svg, const Panel& p, const std::vector<double>& tau, const std::vector<double>& s,
              const std::string& colour, const std::string& extra) {
  svg << "<polyline fill=\"none\" stroke=\"" << colour << "\" " << extra << " points=\"";
  for (std::size_t i = 0; i < tau.size(); ++i)
    if (s[i] > 0) svg << fmt(p.px(tau[i])) << "," << fmt(p.py(s[i])) << " ";
  svg << "\"/>\n";
}

// A line of slope `slope` through value at tau_ref, drawn from a to b.
void slope_line(std::ostringstream& svg, const Panel& p, double value, double tau_ref, double slope, double a, double b,
                const std::string& colour, const std::string& dash) {
  const std::vector<double> tau = {a, b};
  const std::vector<double> s = {value * std::pow(a / tau_ref, slope), value * std::pow(b / tau_ref, slope)};
  polyline(svg, p, tau, s, colour, "stroke-width=\"1.5\" stroke-dasharray=\"" + dash + "\"");
}

void axes(std::ostringstream& svg, const Panel& p, const std::string& title, const std::string& unit) {
  svg << "<rect x=\"" << fmt(p.x0 + kLeft) << "\" y=\"" << kTop << "\" width=\"" << kPlotW << "\" height=\"" << kPlotH
      << "\" fill=\"none\" stroke=\"#444\"/>\n";
  svg << "<text x=\"" << fmt(p.x0 + kLeft + kPlotW / 2) << "\" y=\"24\" text-anchor=\"middle\" font-size=\"14\">"
      << xml_escape(title) << "</text>\n";
  for (int d = static_cast<int>(p.tx.lo); d <= static_cast<int>(p.tx.hi); ++d) {
    const double x = p.px(std::pow(10.0, d));
    svg << "<line x1=\"" << fmt(x) << "\" y1=\"" << kTop << "\" x2=\"" << fmt(x) << "\" y2=\"" << kTop + kPlotH
        << "\" stroke=\"#ddd\"/><text x=\"" << fmt(x) << "\" y=\"" << kTop + kPlotH + 16
        << "\" text-anchor=\"middle\" font-size=\"11\">1e" << d << "</text>\n";
  }
  for (int d = static_cast<int>(p.ty.lo); d <= static_cast<int>(p.ty.hi); ++d) {
    const double y = p.py(std::pow(10.0, d));
    svg << "<line x1=\"" << fmt(p.x0 + kLeft) << "\" y1=\"" << fmt(y) << "\" x2=\"" << fmt(p.x0 + kLeft + kPlotW)
        << "\" y2=\"" << fmt(y) << "\" stroke=\"#ddd\"/><text x=\"" << fmt(p.x0 + kLeft - 6) << "\" y=\"" << fmt(y + 4)
        << "\" text-anchor=\"end\" font-size=\"11\">1e" << d << "</text>\n";
  }
  svg << "<text x=\"" << fmt(p.x0 + kLeft + kPlotW / 2) << "\" y=\"" << kTop + kPlotH + 34
      << "\" text-anchor=\"middle\" font-size=\"12\">tau [s]</text>\n";
  svg << "<text transform=\"translate(" << fmt(p.x0 + 16) << "," << kTop + kPlotH / 2
      << ") rotate(-90)\" text-anchor=\"middle\" font-size=\"12\">Allan deviation [" << xml_escape(unit) << "]</text>\n";
}

void panel(std::ostringstream& svg, const calib::ImuCalibrationResult& r, std::size_t sensor, double x0) {
  Panel p{x0, {}, {}};
  for (std::size_t c = 3 * sensor; c < 3 * sensor + 3; ++c) {
    for (double t : r.channels[c].curve.tau) p.tx.fit(t);
    for (double s : r.channels[c].curve.adev) p.ty.fit(s);
  }
  p.tx.round_out();
  p.ty.round_out();
  axes(svg, p, sensor == 0 ? "Gyroscope" : "Accelerometer", sensor == 0 ? "rad/s" : "m/s^2");
  const double t_lo = std::pow(10.0, p.tx.lo), t_hi = std::pow(10.0, p.tx.hi);
  // Curves and fits are clipped to the plot area.
  svg << "<clipPath id=\"clip" << sensor << "\"><rect x=\"" << fmt(x0 + kLeft) << "\" y=\"" << kTop << "\" width=\""
      << kPlotW << "\" height=\"" << kPlotH << "\"/></clipPath><g clip-path=\"url(#clip" << sensor << ")\">\n";
  for (std::size_t a = 0; a < 3; ++a) {
    const calib::ChannelNoise& ch = r.channels[3 * sensor + a];
    polyline(svg, p, ch.curve.tau, ch.curve.adev, kAxisColours[a], "stroke-width=\"2\"");
    if (ch.fit.white.found)
      slope_line(svg, p, ch.fit.white.value, 1.0, -0.5, ch.fit.white.tau_from / 3, ch.fit.white.tau_to * 3, kAxisColours[a],
                 "6,3");
    if (ch.fit.random_walk.found)
      slope_line(svg, p, ch.fit.random_walk.value, 3.0, 0.5, ch.fit.random_walk.tau_from / 3,
                 ch.fit.random_walk.tau_to * 3, kAxisColours[a], "6,3");
  }
  if (r.datasheet) {
    const calib::SensorSpec& s = (*r.datasheet)[sensor];
    if (s.noise_density > 0) slope_line(svg, p, s.noise_density, 1.0, -0.5, t_lo, t_hi, "#000", "2,3");
    if (s.random_walk > 0) slope_line(svg, p, s.random_walk, 3.0, 0.5, t_lo, t_hi, "#000", "2,3");
  }
  svg << "</g>\n";
  // Legend.
  for (std::size_t a = 0; a < 3; ++a)
    svg << "<text x=\"" << fmt(x0 + kLeft + 8) << "\" y=\"" << kTop + 16 + 14 * static_cast<double>(a)
        << "\" font-size=\"11\" fill=\"" << kAxisColours[a] << "\">" << xml_escape(r.channels[3 * sensor + a].name)
        << "</text>\n";
  svg << "<text x=\"" << fmt(x0 + kLeft + 8) << "\" y=\"" << kTop + 58 << "\" font-size=\"10\" fill=\"#444\">"
      << "dashed: fitted -1/2, +1/2 lines" << (r.datasheet ? "; dotted: datasheet" : "") << "</text>\n";
}

}  // namespace

std::string allan_plot_svg(const calib::ImuCalibrationResult& r) {
  std::ostringstream svg;
  svg << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << 2 * kPanelW << "\" height=\"" << kPanelH
      << "\" font-family=\"sans-serif\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  panel(svg, r, 0, 0);
  panel(svg, r, 1, kPanelW);
  svg << "</svg>\n";
  return svg.str();
}

}  // namespace firebot::report
