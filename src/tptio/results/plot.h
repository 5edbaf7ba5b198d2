#pragma once
// A small 2-D plot description and its SVG rendering, for the self-contained HTML report.
// The same Figure is drawn to PNG by odometry/report_png.h (OpenCV), through the same Layout,
// so that the PNG files and the HTML show identical plots.
#include <string>
#include <utility>
#include <vector>

namespace tptio::results::plot {

struct Series {
  enum class Style { Line, Points, Steps, Bars };
  std::string label;          ///< legend entry (empty: not in the legend)
  std::vector<double> x, y;   ///< equal length; non-finite points break a line
  Style style = Style::Line;
  std::string color = "#1f77b4";  ///< "#rrggbb"
  double width = 1.5;         ///< line width / point radius, px
};

/// A vertical marker line at x (e.g. a NUC event or a reset), labelled in the legend by kind.
struct Marker {
  double x = 0;
  std::string label;          ///< legend entry shared by markers of the same label
  std::string color = "#d62728";
  bool dashed = true;
};

struct Figure {
  std::string id;             ///< file stem and HTML id: [a-z0-9_]
  std::string title, xlabel, ylabel;
  std::vector<Series> series;
  std::vector<Marker> markers;
  bool equal_aspect = false;  ///< same scale on both axes (trajectory views)
  bool y_from_zero = false;   ///< include y = 0 in the range (counts, errors)
  int width = 760, height = 360;
};

/// Axis range with "nice" tick values (1, 2, 5 x 10^k steps) covering [lo, hi].
struct Axis {
  double lo = 0, hi = 1;
  std::vector<double> ticks;
};
Axis niceAxis(double lo, double hi, int target_ticks = 6);
/// Tick label: no trailing zeros, enough digits for the step ("0.25", "1200", "1e-05").
std::string tickLabel(double v, double step);

/// Pixel geometry of a figure: plot rectangle and data -> pixel mapping (y grows downwards).
struct Layout {
  double left = 64, right = 16, top = 30, bottom = 46;  ///< margins, px
  double width = 0, height = 0;                          ///< whole figure
  Axis x, y;
  bool empty = true;  ///< no finite data at all
  double px(double vx) const;
  double py(double vy) const;
  double plotLeft() const { return left; }
  double plotRight() const { return width - right; }
  double plotTop() const { return top; }
  double plotBottom() const { return height - bottom; }
};
Layout computeLayout(const Figure& f);

/// Width in px of the legend box for these (label, color) entries (11 px sans-serif).
double legendWidth(const std::vector<std::pair<std::string, std::string>>& entries);

/// Palette: the i-th of 10 distinct colors.
const char* color(int i);

/// The figure as an inline <svg> element (no external resources), with class "tptio-plot",
/// data-series = number of series drawn, and one <path>/<g> per series.
std::string renderSvg(const Figure& f);

/// Keeps at most `max_points` of (x, y) (uniform stride, the last point kept), for big runs.
void decimate(std::vector<double>& x, std::vector<double>& y, std::size_t max_points);

/// Histogram of `values` with `bins` equal bins over [lo, hi] (values outside are clamped into the
/// edge bins): returns bin centers in *centers and counts.
std::vector<double> histogram(const std::vector<double>& values, double lo, double hi, int bins,
                              std::vector<double>* centers);

}  // namespace tptio::results::plot
