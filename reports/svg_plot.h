#pragma once
// Grouped bar charts as inline SVG (for report.html) and as a Markdown table
// of the same numbers (for report.md). No scripts, no external resources: the
// SVG carries its own axes, tick labels, legend and a value above every bar.

#include <optional>
#include <string>
#include <vector>

namespace firebot::report {

struct BarSeries {
  std::string name;                           // legend entry
  std::vector<std::optional<double>> values;  // one per group; none = not measured
};

struct BarChart {
  std::string id;  // HTML anchor, unique in the report
  std::string title;
  std::string y_label;
  std::vector<std::string> groups;  // x-axis categories (one group of bars each)
  std::vector<BarSeries> series;    // one bar per series in every group
  int decimals = 2;                 // of the value labels
  std::string value_suffix;         // appended to value labels, e.g. "%"
};

// Characters with a meaning in HTML/XML replaced by entities.
std::string xml_escape(const std::string& text);

// Text safe inside a Markdown table cell ('|' escaped, newlines as spaces).
std::string markdown_cell(const std::string& text);

// `value` with `decimals` digits after the point ("-" when none).
std::string format_number(std::optional<double> value, int decimals);

// A coordinate for an SVG attribute: one decimal ("12.5").
std::string svg_px(double v);

// 1, 2 or 5 times a power of ten, close to range / 5: round tick steps.
double nice_step(double range);

// One <svg> element, sized to the number of bars.
std::string bar_chart_svg(const BarChart& chart);

// The numbers as a Markdown table: one row per group, one column per series.
std::string bar_chart_markdown(const BarChart& chart);

}  // namespace firebot::report
