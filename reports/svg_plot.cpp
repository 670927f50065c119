#include "reports/svg_plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

namespace firebot::report {
namespace {

// Okabe-Ito colours: distinguishable with the common colour-vision deficiencies.
const char* const kColours[] = {"#0072B2", "#E69F00", "#009E73", "#D55E00", "#CC79A7", "#56B4E9", "#F0E442", "#000000"};

constexpr double kPlotHeight = 300;  // px of the value axis
constexpr double kValueSpace = 56;   // px kept free for the vertical value labels beyond the bars
constexpr double kCharWidth = 6.6;   // px per character at 12 px (a generous average)

struct Axis {
  double lo = 0, hi = 1, step = 0.2;
  int decimals = 1;
};

// Spans every value and zero (bars start at zero), rounded out to whole ticks.
Axis make_axis(const BarChart& chart) {
  double lo = 0, hi = 0;
  for (const auto& s : chart.series)
    for (const auto& v : s.values)
      if (v) lo = std::min(lo, *v), hi = std::max(hi, *v);
  if (hi - lo <= 0) hi = lo + 1;
  Axis axis;
  axis.step = nice_step(hi - lo);
  // The tolerance keeps a value that is a whole tick (0 above all) from
  // adding an empty tick beyond it.
  axis.lo = std::floor(lo / axis.step + 1e-9) * axis.step;
  axis.hi = std::ceil(hi / axis.step - 1e-9) * axis.step;
  if (axis.hi <= axis.lo) axis.hi = axis.lo + axis.step;
  axis.decimals = std::max(0, static_cast<int>(-std::floor(std::log10(axis.step) + 1e-9)));
  return axis;
}

std::size_t longest(const std::vector<std::string>& names) {
  std::size_t n = 0;
  for (const auto& s : names) n = std::max(n, s.size());
  return n;
}

struct LegendItem {
  double x, y;
};

// Legend entries laid out left to right, wrapping at `width`.
std::vector<LegendItem> layout_legend(const BarChart& chart, double x0, double y0, double width) {
  std::vector<LegendItem> items;
  double x = x0, y = y0;
  for (const auto& s : chart.series) {
    const double w = 22 + kCharWidth * static_cast<double>(s.name.size()) + 16;
    if (x + w > x0 + width && x > x0) x = x0, y += 18;
    items.push_back({x, y});
    x += w;
  }
  return items;
}

}  // namespace

std::string svg_px(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", v);
  return buf;
}

double nice_step(double range) {
  const double raw = range / 5.0;
  const double power = std::pow(10.0, std::floor(std::log10(raw)));
  const double f = raw / power;
  const double nice = f <= 1.0 ? 1.0 : f <= 2.0 ? 2.0 : f <= 5.0 ? 5.0 : 10.0;
  return nice * power;
}

std::string xml_escape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&#39;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string format_number(std::optional<double> value, int decimals) {
  if (!value || !std::isfinite(*value)) return "-";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, *value);
  std::string s = buf;
  if (s[0] == '-' && s.find_first_not_of("-0.") == std::string::npos) s.erase(0, 1);  // "-0.00" is "0.00"
  return s;
}

std::string bar_chart_svg(const BarChart& chart) {
  const std::size_t n_series = std::max<std::size_t>(chart.series.size(), 1);
  const double bar_w = n_series == 1 ? 24 : 14;
  const double group_w = static_cast<double>(n_series) * bar_w + 12;
  const double label_len = static_cast<double>(std::min<std::size_t>(longest(chart.groups), 40));
  // Group labels are rotated by 45 degrees: they reach down and to the left by
  // about 0.71 x their length.
  const double label_reach = label_len * kCharWidth * 0.71;
  const double left = std::max(72.0, label_reach - group_w / 2 + 12);
  // Wide enough for the bars and for the title (15 px bold: ~8.6 px a
  // character); with few groups the groups spread over the width.
  const double n_groups = static_cast<double>(std::max<std::size_t>(chart.groups.size(), 1));
  const double title_w = 8.6 * static_cast<double>(chart.title.size());
  const double plot_w = std::max({n_groups * group_w, 360.0, title_w});
  const double slot_w = plot_w / n_groups;
  const double width = left + plot_w + 24;

  const std::vector<LegendItem> legend = layout_legend(chart, left, 44, plot_w);
  const double legend_bottom = legend.empty() ? 30 : legend.back().y + 10;
  const double plot_top = legend_bottom + kValueSpace;
  const Axis axis = make_axis(chart);
  const double plot_bottom = plot_top + kPlotHeight;
  const auto y_of = [&](double v) { return plot_bottom - (v - axis.lo) / (axis.hi - axis.lo) * kPlotHeight; };
  const double labels_top = plot_bottom + (axis.lo < 0 ? kValueSpace : 8);
  const double height = labels_top + label_reach + 24;

  std::ostringstream svg;
  svg << "<svg xmlns=\"http://www.w3.org/2000/svg\" role=\"img\" width=\"" << svg_px(width) << "\" height=\"" << svg_px(height)
      << "\" viewBox=\"0 0 " << svg_px(width) << ' ' << svg_px(height) << "\" font-family=\"sans-serif\" font-size=\"12\">\n";
  svg << "<title>" << xml_escape(chart.title) << "</title>\n";
  svg << "<rect x=\"0\" y=\"0\" width=\"" << svg_px(width) << "\" height=\"" << svg_px(height)
      << "\" fill=\"#ffffff\"></rect>\n";
  svg << "<text x=\"" << svg_px(left) << "\" y=\"22\" font-size=\"15\" font-weight=\"bold\">" << xml_escape(chart.title)
      << "</text>\n";

  // Legend.
  for (std::size_t s = 0; s < chart.series.size(); ++s) {
    const LegendItem& item = legend[s];
    svg << "<rect x=\"" << svg_px(item.x) << "\" y=\"" << svg_px(item.y - 10) << "\" width=\"14\" height=\"12\" fill=\""
        << kColours[s % 8] << "\"></rect><text x=\"" << svg_px(item.x + 20) << "\" y=\"" << svg_px(item.y) << "\">"
        << xml_escape(chart.series[s].name) << "</text>\n";
  }

  // Value axis: grid lines, tick labels, its name; the zero line darker.
  for (double v = axis.lo; v <= axis.hi + axis.step * 1e-6; v += axis.step) {
    const double y = y_of(v);
    svg << "<line x1=\"" << svg_px(left) << "\" y1=\"" << svg_px(y) << "\" x2=\"" << svg_px(left + plot_w) << "\" y2=\"" << svg_px(y)
        << "\" stroke=\"#dddddd\"></line><text x=\"" << svg_px(left - 6) << "\" y=\"" << svg_px(y + 4)
        << "\" text-anchor=\"end\">" << format_number(v, axis.decimals) << "</text>\n";
  }
  svg << "<line x1=\"" << svg_px(left) << "\" y1=\"" << svg_px(y_of(0)) << "\" x2=\"" << svg_px(left + plot_w) << "\" y2=\""
      << svg_px(y_of(0)) << "\" stroke=\"#333333\"></line>\n";
  svg << "<line x1=\"" << svg_px(left) << "\" y1=\"" << svg_px(plot_top) << "\" x2=\"" << svg_px(left) << "\" y2=\""
      << svg_px(plot_bottom) << "\" stroke=\"#333333\"></line>\n";
  const double mid = (plot_top + plot_bottom) / 2;
  svg << "<text transform=\"translate(16," << svg_px(mid) << ") rotate(-90)\" text-anchor=\"middle\">"
      << xml_escape(chart.y_label) << "</text>\n";

  // Bars with a tooltip first, then all value labels, so that no bar hides a
  // neighbour's label; then the group labels.
  const auto bar_x = [&](std::size_t g, std::size_t s) {
    return left + (static_cast<double>(g) + 0.5) * slot_w +
           (static_cast<double>(s) - static_cast<double>(n_series) / 2) * bar_w;
  };
  const auto value_at = [&](std::size_t g, std::size_t s) {
    const auto& values = chart.series[s].values;
    return g < values.size() ? values[g] : std::nullopt;
  };
  const auto label_of = [&](std::optional<double> v) {
    return v ? format_number(v, chart.decimals) + chart.value_suffix : std::string("n/a");
  };
  for (std::size_t g = 0; g < chart.groups.size(); ++g)
    for (std::size_t s = 0; s < chart.series.size(); ++s) {
      const std::optional<double> v = value_at(g, s);
      if (!v) continue;
      const double y0 = y_of(0), y1 = y_of(*v);
      const double top = std::min(y0, y1), h = std::max(std::abs(y1 - y0), 0.5);
      svg << "<rect x=\"" << svg_px(bar_x(g, s) + 1) << "\" y=\"" << svg_px(top) << "\" width=\"" << svg_px(bar_w - 2)
          << "\" height=\"" << svg_px(h) << "\" fill=\"" << kColours[s % 8] << "\"><title>" << xml_escape(chart.groups[g])
          << ", " << xml_escape(chart.series[s].name) << ": " << xml_escape(label_of(v)) << "</title></rect>\n";
    }
  for (std::size_t g = 0; g < chart.groups.size(); ++g) {
    for (std::size_t s = 0; s < chart.series.size(); ++s) {
      const std::optional<double> v = value_at(g, s);
      // Vertical text from the bar's end outwards: up for positive values (and
      // for "n/a", from the zero line), down for negative ones.
      const bool up = !v || *v >= 0;
      const double y = v ? y_of(*v) : y_of(0);
      svg << "<text transform=\"translate(" << svg_px(bar_x(g, s) + bar_w / 2 + 3.5) << ',' << svg_px(up ? y - 3 : y + 3)
          << ") rotate(-90)\" text-anchor=\"" << (up ? "start" : "end") << "\" font-size=\"10\""
          << (v ? "" : " fill=\"#777777\"") << '>' << xml_escape(label_of(v)) << "</text>\n";
    }
    const double label_x = bar_x(g, 0) + static_cast<double>(n_series) * bar_w / 2;
    svg << "<text transform=\"translate(" << svg_px(label_x) << ',' << svg_px(labels_top + 10)
        << ") rotate(-45)\" text-anchor=\"end\">" << xml_escape(chart.groups[g]) << "</text>\n";
  }
  if (chart.groups.empty()) svg << "<text x=\"" << svg_px(left + 12) << "\" y=\"" << svg_px(mid) << "\">no data</text>\n";
  svg << "</svg>\n";
  return svg.str();
}

std::string markdown_cell(const std::string& text) {
  std::string out;
  for (char c : text) {
    if (c == '|')
      out += "\\|";
    else if (c == '\n')
      out += ' ';
    else
      out += c;
  }
  return out;
}

std::string bar_chart_markdown(const BarChart& chart) {
  std::ostringstream md;
  md << "| Group |";
  for (const auto& s : chart.series) md << ' ' << markdown_cell(s.name) << " |";
  md << "\n|---|";
  for (std::size_t s = 0; s < chart.series.size(); ++s) md << "---:|";
  md << '\n';
  for (std::size_t g = 0; g < chart.groups.size(); ++g) {
    md << "| " << markdown_cell(chart.groups[g]) << " |";
    for (const auto& s : chart.series) {
      const std::optional<double> v = g < s.values.size() ? s.values[g] : std::nullopt;
      md << ' ' << format_number(v, chart.decimals) << (v ? chart.value_suffix : "") << " |";
    }
    md << '\n';
  }
  return md.str();
}

}  // namespace firebot::report
