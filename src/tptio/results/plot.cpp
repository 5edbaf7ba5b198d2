#include "tptio/results/plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <sstream>

namespace tptio::results::plot {

namespace {

std::string esc(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      default: o += c;
    }
  }
  return o;
}

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", v);
  return buf;
}

}  // namespace

double legendWidth(const std::vector<std::pair<std::string, std::string>>& entries) {
  std::size_t longest = 0;
  for (const auto& e : entries) longest = std::max(longest, e.first.size());
  return 36.0 + 6.2 * static_cast<double>(longest);
}

const char* color(int i) {
  static const char* kPalette[] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
                                   "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"};
  return kPalette[((i % 10) + 10) % 10];
}

Axis niceAxis(double lo, double hi, int target_ticks) {
  Axis a;
  if (!std::isfinite(lo) || !std::isfinite(hi)) lo = 0, hi = 1;
  if (hi < lo) std::swap(lo, hi);
  if (hi - lo < 1e-12 * std::max(1.0, std::abs(hi))) {
    const double pad = std::abs(lo) > 0 ? 0.05 * std::abs(lo) : 0.5;
    lo -= pad, hi += pad;
  }
  const double raw = (hi - lo) / std::max(1, target_ticks);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 2.5, 5.0, 10.0})
    if (m * mag >= raw) {
      step = m * mag;
      break;
    }
  a.lo = std::floor(lo / step + 1e-9) * step;
  a.hi = std::ceil(hi / step - 1e-9) * step;
  for (double t = a.lo; t <= a.hi + 0.5 * step; t += step) a.ticks.push_back(std::abs(t) < 1e-12 * step ? 0.0 : t);
  return a;
}

std::string tickLabel(double v, double step) {
  char buf[32];
  const double av = std::abs(v);
  if (av != 0 && (av >= 1e6 || av < 1e-4)) {
    std::snprintf(buf, sizeof buf, "%.3g", v);
    return buf;
  }
  const int decimals = step > 0 ? std::max(0, static_cast<int>(std::ceil(-std::log10(step) - 1e-9))) : 2;
  std::snprintf(buf, sizeof buf, "%.*f", std::min(decimals + 1, 8), v);
  std::string s = buf;
  if (s.find('.') != std::string::npos) {
    while (!s.empty() && s.back() == '0') s.pop_back();
    if (!s.empty() && s.back() == '.') s.pop_back();
  }
  if (s == "-0") s = "0";
  return s;
}

double Layout::px(double vx) const {
  return plotLeft() + (vx - x.lo) / (x.hi - x.lo) * (plotRight() - plotLeft());
}
double Layout::py(double vy) const {
  return plotBottom() - (vy - y.lo) / (y.hi - y.lo) * (plotBottom() - plotTop());
}

Layout computeLayout(const Figure& f) {
  Layout L;
  L.width = f.width;
  L.height = f.height;
  double xlo = std::numeric_limits<double>::infinity(), xhi = -xlo, ylo = xlo, yhi = -xlo;
  for (const auto& s : f.series)
    for (std::size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      xlo = std::min(xlo, s.x[i]), xhi = std::max(xhi, s.x[i]);
      ylo = std::min(ylo, s.y[i]), yhi = std::max(yhi, s.y[i]);
      L.empty = false;
    }
  for (const auto& m : f.markers)
    if (std::isfinite(m.x)) xlo = std::min(xlo, m.x), xhi = std::max(xhi, m.x);
  if (L.empty) {
    if (!std::isfinite(xlo)) xlo = 0, xhi = 1;
    ylo = 0, yhi = 1;
  }
  if (f.y_from_zero) ylo = std::min(ylo, 0.0), yhi = std::max(yhi, 0.0);
  for (const auto& s : f.series)
    if (s.style == Series::Style::Bars || s.style == Series::Style::Steps) ylo = std::min(ylo, 0.0);
  if (f.equal_aspect) {
    // Grow the smaller data extent so that one unit is the same length on both axes.
    const double pw = L.plotRight() - L.plotLeft(), ph = L.plotBottom() - L.plotTop();
    double dx = std::max(xhi - xlo, 1e-9), dy = std::max(yhi - ylo, 1e-9);
    dx *= 1.04, dy *= 1.04;
    const double scale = std::max(dx / pw, dy / ph);  // data units per pixel
    const double cx = 0.5 * (xlo + xhi), cy = 0.5 * (ylo + yhi);
    L.x.lo = cx - 0.5 * scale * pw, L.x.hi = cx + 0.5 * scale * pw;
    L.y.lo = cy - 0.5 * scale * ph, L.y.hi = cy + 0.5 * scale * ph;
    const Axis ax = niceAxis(L.x.lo, L.x.hi), ay = niceAxis(L.y.lo, L.y.hi);
    const double step = std::max(ax.ticks.size() > 1 ? ax.ticks[1] - ax.ticks[0] : 1.0,
                                 ay.ticks.size() > 1 ? ay.ticks[1] - ay.ticks[0] : 1.0);
    for (Axis* a : {&L.x, &L.y}) {
      a->ticks.clear();
      for (double t = std::ceil(a->lo / step - 1e-9) * step; t <= a->hi + 1e-9 * step; t += step)
        a->ticks.push_back(std::abs(t) < 1e-12 * step ? 0.0 : t);
    }
  } else {
    L.x = niceAxis(xlo, xhi, 8);
    // Headroom so that a curve at its maximum does not run along the frame (and under the legend).
    const double pad = 0.06 * (yhi - ylo);
    const bool anchored = ylo == 0.0;  // counts, errors and histograms keep their 0 baseline
    L.y = niceAxis(anchored ? ylo : ylo - pad, yhi + pad, 5);
  }
  return L;
}

void decimate(std::vector<double>& x, std::vector<double>& y, std::size_t max_points) {
  const std::size_t n = std::min(x.size(), y.size());
  if (n <= max_points || max_points < 2) return;
  const std::size_t stride = (n + max_points - 2) / (max_points - 1);
  std::vector<double> nx, ny;
  for (std::size_t i = 0; i < n; i += stride) nx.push_back(x[i]), ny.push_back(y[i]);
  if ((n - 1) % stride != 0) nx.push_back(x[n - 1]), ny.push_back(y[n - 1]);
  x.swap(nx);
  y.swap(ny);
}

std::vector<double> histogram(const std::vector<double>& values, double lo, double hi, int bins,
                              std::vector<double>* centers) {
  bins = std::max(1, bins);
  if (!(hi > lo)) hi = lo + 1;
  std::vector<double> counts(static_cast<std::size_t>(bins), 0.0);
  const double w = (hi - lo) / bins;
  for (double v : values) {
    if (!std::isfinite(v)) continue;
    int b = static_cast<int>(std::floor((v - lo) / w));
    b = std::clamp(b, 0, bins - 1);
    counts[static_cast<std::size_t>(b)] += 1;
  }
  if (centers) {
    centers->clear();
    for (int b = 0; b < bins; ++b) centers->push_back(lo + (b + 0.5) * w);
  }
  return counts;
}

std::string renderSvg(const Figure& f) {
  const Layout L = computeLayout(f);
  std::ostringstream o;
  int drawn = 0;
  for (const auto& s : f.series) drawn += !s.x.empty();
  o << "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"tptio-plot\" id=\"svg_" << esc(f.id) << "\" width=\""
    << f.width << "\" height=\"" << f.height << "\" viewBox=\"0 0 " << f.width << ' ' << f.height
    << "\" data-series=\"" << drawn << "\" font-family=\"sans-serif\" font-size=\"11\">\n";
  o << "<rect x=\"0\" y=\"0\" width=\"" << f.width << "\" height=\"" << f.height << "\" fill=\"#ffffff\"/>\n";
  o << "<text x=\"" << num(f.width / 2.0) << "\" y=\"18\" text-anchor=\"middle\" font-size=\"13\" font-weight=\"bold\">"
    << esc(f.title) << "</text>\n";
  // Grid, ticks, labels.
  const double xstep = L.x.ticks.size() > 1 ? L.x.ticks[1] - L.x.ticks[0] : 1;
  const double ystep = L.y.ticks.size() > 1 ? L.y.ticks[1] - L.y.ticks[0] : 1;
  o << "<g class=\"grid\" stroke=\"#e0e0e0\" stroke-width=\"1\">";
  for (double t : L.x.ticks)
    if (t >= L.x.lo - 1e-9 * xstep && t <= L.x.hi + 1e-9 * xstep)
      o << "<line x1=\"" << num(L.px(t)) << "\" y1=\"" << num(L.plotTop()) << "\" x2=\"" << num(L.px(t)) << "\" y2=\""
        << num(L.plotBottom()) << "\"/>";
  for (double t : L.y.ticks)
    if (t >= L.y.lo - 1e-9 * ystep && t <= L.y.hi + 1e-9 * ystep)
      o << "<line x1=\"" << num(L.plotLeft()) << "\" y1=\"" << num(L.py(t)) << "\" x2=\"" << num(L.plotRight())
        << "\" y2=\"" << num(L.py(t)) << "\"/>";
  o << "</g>\n<g class=\"ticks\" fill=\"#333\">";
  for (double t : L.x.ticks)
    if (t >= L.x.lo - 1e-9 * xstep && t <= L.x.hi + 1e-9 * xstep)
      o << "<text x=\"" << num(L.px(t)) << "\" y=\"" << num(L.plotBottom() + 14) << "\" text-anchor=\"middle\">"
        << tickLabel(t, xstep) << "</text>";
  for (double t : L.y.ticks)
    if (t >= L.y.lo - 1e-9 * ystep && t <= L.y.hi + 1e-9 * ystep)
      o << "<text x=\"" << num(L.plotLeft() - 5) << "\" y=\"" << num(L.py(t) + 4) << "\" text-anchor=\"end\">"
        << tickLabel(t, ystep) << "</text>";
  o << "</g>\n";
  o << "<text x=\"" << num(0.5 * (L.plotLeft() + L.plotRight())) << "\" y=\"" << num(f.height - 8.0)
    << "\" text-anchor=\"middle\">" << esc(f.xlabel) << "</text>\n";
  o << "<text transform=\"translate(14," << num(0.5 * (L.plotTop() + L.plotBottom())) << ") rotate(-90)\" "
    << "text-anchor=\"middle\">" << esc(f.ylabel) << "</text>\n";
  o << "<defs><clipPath id=\"clip_" << esc(f.id) << "\"><rect x=\"" << num(L.plotLeft()) << "\" y=\""
    << num(L.plotTop()) << "\" width=\"" << num(L.plotRight() - L.plotLeft()) << "\" height=\""
    << num(L.plotBottom() - L.plotTop()) << "\"/></clipPath></defs>\n";
  o << "<g clip-path=\"url(#clip_" << esc(f.id) << ")\">\n";
  // Markers under the data.
  for (const auto& m : f.markers) {
    if (!std::isfinite(m.x)) continue;
    o << "<line class=\"marker\" x1=\"" << num(L.px(m.x)) << "\" y1=\"" << num(L.plotTop()) << "\" x2=\""
      << num(L.px(m.x)) << "\" y2=\"" << num(L.plotBottom()) << "\" stroke=\"" << m.color << "\" stroke-width=\"1\""
      << (m.dashed ? " stroke-dasharray=\"4,3\"" : "") << "><title>" << esc(m.label) << "</title></line>\n";
  }
  for (const auto& s : f.series) {
    const std::size_t n = std::min(s.x.size(), s.y.size());
    if (n == 0) continue;
    o << "<g class=\"series\" data-label=\"" << esc(s.label) << "\" data-points=\"" << n << "\">";
    if (s.style == Series::Style::Line || s.style == Series::Style::Steps) {
      std::string d;
      bool pen = false;
      for (std::size_t i = 0; i < n; ++i) {
        if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) {
          pen = false;
          continue;
        }
        if (s.style == Series::Style::Steps) {
          // Outline histogram: x are bin centers of equal width.
          const double w = n > 1 ? (s.x[1] - s.x[0]) : 1.0;
          const double x0 = L.px(s.x[i] - 0.5 * w), x1 = L.px(s.x[i] + 0.5 * w), y = L.py(s.y[i]);
          d += (pen ? "L" : "M" + num(x0) + "," + num(L.py(0)) + "L") + num(x0) + "," + num(y) + "L" + num(x1) + "," +
               num(y);
          if (i + 1 == n) d += "L" + num(x1) + "," + num(L.py(0));
        } else {
          d += (pen ? "L" : "M") + num(L.px(s.x[i])) + "," + num(L.py(s.y[i]));
        }
        pen = true;
      }
      o << "<path d=\"" << d << "\" fill=\"none\" stroke=\"" << s.color << "\" stroke-width=\"" << num(s.width)
        << "\" stroke-linejoin=\"round\"/>";
    } else if (s.style == Series::Style::Points) {
      for (std::size_t i = 0; i < n; ++i)
        if (std::isfinite(s.x[i]) && std::isfinite(s.y[i]))
          o << "<circle cx=\"" << num(L.px(s.x[i])) << "\" cy=\"" << num(L.py(s.y[i])) << "\" r=\"" << num(s.width)
            << "\" fill=\"" << s.color << "\"/>";
    } else {  // Bars
      const double w = n > 1 ? std::abs(L.px(s.x[1]) - L.px(s.x[0])) * 0.8 : 10;
      for (std::size_t i = 0; i < n; ++i)
        if (std::isfinite(s.x[i]) && std::isfinite(s.y[i])) {
          const double y0 = L.py(0), y1 = L.py(s.y[i]);
          o << "<rect x=\"" << num(L.px(s.x[i]) - w / 2) << "\" y=\"" << num(std::min(y0, y1)) << "\" width=\""
            << num(w) << "\" height=\"" << num(std::abs(y0 - y1)) << "\" fill=\"" << s.color << "\"/>";
        }
    }
    o << "</g>\n";
  }
  o << "</g>\n";
  // Frame and legend.
  o << "<rect x=\"" << num(L.plotLeft()) << "\" y=\"" << num(L.plotTop()) << "\" width=\""
    << num(L.plotRight() - L.plotLeft()) << "\" height=\"" << num(L.plotBottom() - L.plotTop())
    << "\" fill=\"none\" stroke=\"#555\"/>\n";
  std::vector<std::pair<std::string, std::string>> legend;
  for (const auto& s : f.series)
    if (!s.label.empty()) legend.push_back({s.label, s.color});
  std::map<std::string, bool> seen;
  for (const auto& m : f.markers)
    if (!m.label.empty() && !seen[m.label]) seen[m.label] = true, legend.push_back({m.label, m.color});
  if (!legend.empty()) {
    double y = L.plotTop() + 14;
    const double box = legendWidth(legend);
    const double x = L.plotRight() - box + 2;
    o << "<g class=\"legend\"><rect x=\"" << num(x - 6) << "\" y=\"" << num(L.plotTop() + 3) << "\" width=\"" << num(box) << "\" height=\""
      << num(16.0 * legend.size() + 4) << "\" fill=\"#ffffff\" fill-opacity=\"0.85\" stroke=\"#ccc\"/>";
    for (const auto& [label, col] : legend) {
      o << "<line x1=\"" << num(x) << "\" y1=\"" << num(y - 4) << "\" x2=\"" << num(x + 18) << "\" y2=\"" << num(y - 4)
        << "\" stroke=\"" << col << "\" stroke-width=\"3\"/><text x=\"" << num(x + 24) << "\" y=\"" << num(y) << "\">"
        << esc(label) << "</text>";
      y += 16;
    }
    o << "</g>\n";
  }
  if (L.empty)
    o << "<text x=\"" << num(0.5 * (L.plotLeft() + L.plotRight())) << "\" y=\""
      << num(0.5 * (L.plotTop() + L.plotBottom())) << "\" text-anchor=\"middle\" fill=\"#999\">no data</text>\n";
  o << "</svg>";
  return o.str();
}

}  // namespace tptio::results::plot
