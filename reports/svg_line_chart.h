#pragma once
// Line charts as one self-contained SVG (no scripts, no external
// resources): panels stacked top to bottom, each with its axes, round tick
// labels, a legend and one polyline per series. NaN points break a line
// (no straight jump across missing data).

#include <string>
#include <vector>

namespace firebot::report {

struct LineSeries {
  std::string name;  // legend entry
  std::vector<double> x, y;
};

struct LinePanel {
  std::string title;
  std::string x_label, y_label;
  std::vector<LineSeries> series;
};

// One <svg> of `width` px with the panels, each `panel_height` px tall.
std::string line_chart_svg(const std::vector<LinePanel>& panels, double width = 960, double panel_height = 280);

}  // namespace firebot::report
