#include "reports/svg_line_chart.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "reports/svg_plot.h"

namespace firebot::report {
namespace {

// Okabe-Ito colours, as the bar charts (svg_plot.cpp), without the yellow
// that lines on white hide.
const char* const kLineColours[] = {"#0072B2", "#E69F00", "#009E73", "#D55E00", "#CC79A7", "#56B4E9", "#000000"};
constexpr double kChartLeft = 70, kChartRight = 20, kChartTop = 34, kChartBottom = 44;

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
  const double w = width - kChartLeft - kChartRight, h = height - kChartTop - kChartBottom;
  auto X = [&](double x) { return kChartLeft + (x - x0) / (x1 - x0) * w; };
  auto Y = [&](double y) { return top + kChartTop + (y1 - y) / (y1 - y0) * h; };
  svg += "<text x=\"" + svg_px(kChartLeft) + "\" y=\"" + svg_px(top + 18) + "\" font-size=\"14\" font-weight=\"bold\">" +
         xml_escape(p.title) + "</text>\n";
  svg += "<rect x=\"" + svg_px(kChartLeft) + "\" y=\"" + svg_px(top + kChartTop) + "\" width=\"" + svg_px(w) + "\" height=\"" + svg_px(h) +
         "\" fill=\"none\" stroke=\"#999\"/>\n";
  for (double t = x0; t <= x1 + xs * 1e-6; t += xs)
    svg += "<line x1=\"" + svg_px(X(t)) + "\" y1=\"" + svg_px(Y(y0)) + "\" x2=\"" + svg_px(X(t)) + "\" y2=\"" + svg_px(Y(y0) + 4) +
           "\" stroke=\"#999\"/><text x=\"" + svg_px(X(t)) + "\" y=\"" + svg_px(Y(y0) + 16) +
           "\" font-size=\"11\" text-anchor=\"middle\">" + tick_label(t, xs) + "</text>\n";
  for (double t = y0; t <= y1 + ys * 1e-6; t += ys)
    svg += "<line x1=\"" + svg_px(kChartLeft) + "\" y1=\"" + svg_px(Y(t)) + "\" x2=\"" + svg_px(kChartLeft + w) + "\" y2=\"" + svg_px(Y(t)) +
           "\" stroke=\"#eee\"/><text x=\"" + svg_px(kChartLeft - 6) + "\" y=\"" + svg_px(Y(t) + 4) +
           "\" font-size=\"11\" text-anchor=\"end\">" + tick_label(t, ys) + "</text>\n";
  svg += "<text x=\"" + svg_px(kChartLeft + w / 2) + "\" y=\"" + svg_px(top + height - 8) +
         "\" font-size=\"12\" text-anchor=\"middle\">" + xml_escape(p.x_label) + "</text>\n";
  svg += "<text transform=\"translate(16," + svg_px(top + kChartTop + h / 2) +
         ") rotate(-90)\" font-size=\"12\" text-anchor=\"middle\">" + xml_escape(p.y_label) + "</text>\n";
  for (std::size_t k = 0; k < p.series.size(); ++k) {
    const LineSeries& s = p.series[k];
    const char* colour = kLineColours[k % (sizeof kLineColours / sizeof *kLineColours)];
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
      points += svg_px(X(s.x[i])) + "," + svg_px(Y(s.y[i])) + " ";
    }
    flush();
    const double lx = kChartLeft + w - 180, ly = top + kChartTop + 16 + 16 * static_cast<double>(k);
    svg += std::string("<line x1=\"") + svg_px(lx) + "\" y1=\"" + svg_px(ly - 4) + "\" x2=\"" + svg_px(lx + 24) + "\" y2=\"" +
           svg_px(ly - 4) + "\" stroke=\"" + colour + "\" stroke-width=\"2\"/><text x=\"" + svg_px(lx + 30) + "\" y=\"" +
           svg_px(ly) + "\" font-size=\"11\">" + xml_escape(s.name) + "</text>\n";
  }
}

}  // namespace

std::string line_chart_svg(const std::vector<LinePanel>& panels, double width, double panel_height) {
  const double height = panel_height * static_cast<double>(std::max<std::size_t>(1, panels.size()));
  std::string svg = "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + svg_px(width) + "\" height=\"" + svg_px(height) +
                    "\" viewBox=\"0 0 " + svg_px(width) + " " + svg_px(height) + "\" font-family=\"sans-serif\">\n";
  svg += "<rect width=\"100%\" height=\"100%\" fill=\"#fff\"/>\n";
  for (std::size_t i = 0; i < panels.size(); ++i)
    panel_svg(svg, panels[i], panel_height * static_cast<double>(i), width, panel_height);
  svg += "</svg>\n";
  return svg;
}

}  // namespace firebot::report
