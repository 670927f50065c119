#include "reports/svg_line_chart.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "reports/svg_plot.h"

namespace firebot::report {
namespace {

// Okabe-Ito colours, as the bar charts (svg_plot.cpp).
const char* const kColours[] = {"#0072B2", "#E69F00", "#009E73", "#D55E00", "#CC79A7", "#56B4E9", "#000000"};
constexpr double kLeft = 70, kRight = 20, kTop = 34, kBottom = 44;

std::string px(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", v);
  return buf;
}

struct Range {
  double lo = std::numeric_limits<double>::infinity(), hi = -std::numeric_limits<double>::infinity();
  void add(double v) {
    if (std::isfinite(v)) lo = std::min(lo, v), hi = std::max(hi, v);
  }
  void settle() {
    if (!std::isfinite(lo)) lo = 0, hi = 1;
    if (hi - lo <= 0) hi = lo + 1;
  }
};

// 1, 2 or 5 times a power of ten, close to range / 5.
double nice_step(double range) {
  const double raw = range / 5.0;
  const double power = std::pow(10.0, std::floor(std::log10(raw)));
  const double f = raw / power;
  return (f <= 1.0 ? 1.0 : f <= 2.0 ? 2.0 : f <= 5.0 ? 5.0 : 10.0) * power;
}

std::string tick_label(double v, double step) {
  const int decimals = std::max(0, static_cast<int>(-std::floor(std::log10(step) + 1e-9)));
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, std::abs(v) < step * 1e-6 ? 0.0 : v);
  return buf;
}

void panel_svg(std::string& svg, const LinePanel& p, double top, double width, double height) {
  Range xr, yr;
  for (const auto& s : p.series) {
    for (double x : s.x) xr.add(x);
    for (double y : s.y) yr.add(y);
  }
  xr.settle();
  yr.settle();
  const double xs = nice_step(xr.hi - xr.lo), ys = nice_step(yr.hi - yr.lo);
  const double x0 = std::floor(xr.lo / xs) * xs, x1 = std::ceil(xr.hi / xs) * xs;
  const double y0 = std::floor(yr.lo / ys) * ys, y1 = std::ceil(yr.hi / ys) * ys;
  const double w = width - kLeft - kRight, h = height - kTop - kBottom;
  auto X = [&](double x) { return kLeft + (x - x0) / (x1 - x0) * w; };
  auto Y = [&](double y) { return top + kTop + (y1 - y) / (y1 - y0) * h; };
  svg += "<text x=\"" + px(kLeft) + "\" y=\"" + px(top + 18) + "\" font-size=\"14\" font-weight=\"bold\">" +
         xml_escape(p.title) + "</text>\n";
  svg += "<rect x=\"" + px(kLeft) + "\" y=\"" + px(top + kTop) + "\" width=\"" + px(w) + "\" height=\"" + px(h) +
         "\" fill=\"none\" stroke=\"#999\"/>\n";
  for (double t = x0; t <= x1 + xs * 1e-6; t += xs)
    svg += "<line x1=\"" + px(X(t)) + "\" y1=\"" + px(Y(y0)) + "\" x2=\"" + px(X(t)) + "\" y2=\"" + px(Y(y0) + 4) +
           "\" stroke=\"#999\"/><text x=\"" + px(X(t)) + "\" y=\"" + px(Y(y0) + 16) +
           "\" font-size=\"11\" text-anchor=\"middle\">" + tick_label(t, xs) + "</text>\n";
  for (double t = y0; t <= y1 + ys * 1e-6; t += ys)
    svg += "<line x1=\"" + px(kLeft) + "\" y1=\"" + px(Y(t)) + "\" x2=\"" + px(kLeft + w) + "\" y2=\"" + px(Y(t)) +
           "\" stroke=\"#eee\"/><text x=\"" + px(kLeft - 6) + "\" y=\"" + px(Y(t) + 4) +
           "\" font-size=\"11\" text-anchor=\"end\">" + tick_label(t, ys) + "</text>\n";
  svg += "<text x=\"" + px(kLeft + w / 2) + "\" y=\"" + px(top + height - 8) +
         "\" font-size=\"12\" text-anchor=\"middle\">" + xml_escape(p.x_label) + "</text>\n";
  svg += "<text transform=\"translate(16," + px(top + kTop + h / 2) +
         ") rotate(-90)\" font-size=\"12\" text-anchor=\"middle\">" + xml_escape(p.y_label) + "</text>\n";
  for (std::size_t k = 0; k < p.series.size(); ++k) {
    const LineSeries& s = p.series[k];
    const char* colour = kColours[k % (sizeof kColours / sizeof *kColours)];
    std::string points;
    auto flush = [&] {
      if (!points.empty())
        svg += std::string("<polyline fill=\"none\" stroke-width=\"1.2\" stroke=\"") + colour + "\" points=\"" + points +
               "\"/>\n";
      points.clear();
    };
    for (std::size_t i = 0; i < std::min(s.x.size(), s.y.size()); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) {
        flush();
        continue;
      }
      points += px(X(s.x[i])) + "," + px(Y(s.y[i])) + " ";
    }
    flush();
    const double lx = kLeft + w - 180, ly = top + kTop + 16 + 16 * static_cast<double>(k);
    svg += std::string("<line x1=\"") + px(lx) + "\" y1=\"" + px(ly - 4) + "\" x2=\"" + px(lx + 24) + "\" y2=\"" +
           px(ly - 4) + "\" stroke=\"" + colour + "\" stroke-width=\"2\"/><text x=\"" + px(lx + 30) + "\" y=\"" +
           px(ly) + "\" font-size=\"11\">" + xml_escape(s.name) + "</text>\n";
  }
}

}  // namespace

std::string line_chart_svg(const std::vector<LinePanel>& panels, double width, double panel_height) {
  const double height = panel_height * static_cast<double>(std::max<std::size_t>(1, panels.size()));
  std::string svg = "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + px(width) + "\" height=\"" + px(height) +
                    "\" viewBox=\"0 0 " + px(width) + " " + px(height) + "\" font-family=\"sans-serif\">\n";
  svg += "<rect width=\"100%\" height=\"100%\" fill=\"#fff\"/>\n";
  for (std::size_t i = 0; i < panels.size(); ++i)
    panel_svg(svg, panels[i], panel_height * static_cast<double>(i), width, panel_height);
  svg += "</svg>\n";
  return svg;
}

}  // namespace firebot::report
