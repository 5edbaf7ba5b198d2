#include "tptio/odometry/report_png.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>

#include "tptio/core/error.h"

namespace tptio::odometry {
using results::plot::Figure;
using results::plot::Layout;
using results::plot::Series;

namespace {

cv::Scalar bgr(const std::string& hex) {
  if (hex.size() != 7 || hex[0] != '#') return {0, 0, 0};
  const auto byte = [&](int i) { return static_cast<double>(std::stoi(hex.substr(i, 2), nullptr, 16)); };
  return {byte(5), byte(3), byte(1)};
}

cv::Point pt(double x, double y) { return {static_cast<int>(std::lround(x)), static_cast<int>(std::lround(y))}; }

void text(cv::Mat& img, const std::string& s, double x, double y, int align, double scale = 0.38,
          const cv::Scalar& c = {40, 40, 40}, int thick = 1) {
  int base = 0;
  const cv::Size sz = cv::getTextSize(s, cv::FONT_HERSHEY_SIMPLEX, scale, thick, &base);
  const double x0 = align == 0 ? x - sz.width / 2.0 : align > 0 ? x - sz.width : x;  // 0 center, 1 right, -1 left
  cv::putText(img, s, pt(x0, y), cv::FONT_HERSHEY_SIMPLEX, scale, c, thick, cv::LINE_AA);
}

}  // namespace

cv::Mat renderFigure(const Figure& f) {
  const Layout L = results::plot::computeLayout(f);
  cv::Mat img(f.height, f.width, CV_8UC3, cv::Scalar(255, 255, 255));
  const cv::Rect plot_rect(pt(L.plotLeft(), L.plotTop()), pt(L.plotRight(), L.plotBottom()));
  text(img, f.title, f.width / 2.0, 19, 0, 0.5, {0, 0, 0}, 1);
  const double xstep = L.x.ticks.size() > 1 ? L.x.ticks[1] - L.x.ticks[0] : 1;
  const double ystep = L.y.ticks.size() > 1 ? L.y.ticks[1] - L.y.ticks[0] : 1;
  for (double t : L.x.ticks) {
    if (t < L.x.lo - 1e-9 * xstep || t > L.x.hi + 1e-9 * xstep) continue;
    cv::line(img, pt(L.px(t), L.plotTop()), pt(L.px(t), L.plotBottom()), {224, 224, 224}, 1);
    text(img, results::plot::tickLabel(t, xstep), L.px(t), L.plotBottom() + 15, 0);
  }
  for (double t : L.y.ticks) {
    if (t < L.y.lo - 1e-9 * ystep || t > L.y.hi + 1e-9 * ystep) continue;
    cv::line(img, pt(L.plotLeft(), L.py(t)), pt(L.plotRight(), L.py(t)), {224, 224, 224}, 1);
    text(img, results::plot::tickLabel(t, ystep), L.plotLeft() - 5, L.py(t) + 4, 1);
  }
  text(img, f.xlabel, 0.5 * (L.plotLeft() + L.plotRight()), f.height - 8.0, 0, 0.42);
  {  // rotated y label
    int base = 0;
    const cv::Size sz = cv::getTextSize(f.ylabel, cv::FONT_HERSHEY_SIMPLEX, 0.42, 1, &base);
    cv::Mat lab(sz.height + base + 4, sz.width + 4, CV_8UC3, cv::Scalar(255, 255, 255));
    cv::putText(lab, f.ylabel, {2, sz.height + 1}, cv::FONT_HERSHEY_SIMPLEX, 0.42, {40, 40, 40}, 1, cv::LINE_AA);
    cv::Mat rot;
    cv::rotate(lab, rot, cv::ROTATE_90_COUNTERCLOCKWISE);
    const int y0 = std::max(0, static_cast<int>(0.5 * (L.plotTop() + L.plotBottom()) - rot.rows / 2.0));
    if (rot.cols + 2 <= img.cols && y0 + rot.rows <= img.rows) rot.copyTo(img(cv::Rect(2, y0, rot.cols, rot.rows)));
  }

  cv::Mat roi = img(plot_rect);
  const cv::Point off(-plot_rect.x, -plot_rect.y);
  for (const auto& m : f.markers) {
    if (!std::isfinite(m.x)) continue;
    const double x = L.px(m.x);
    if (m.dashed) {
      for (double y = L.plotTop(); y < L.plotBottom(); y += 7)
        cv::line(roi, pt(x, y) + off, pt(x, std::min(y + 4, L.plotBottom())) + off, bgr(m.color), 1);
    } else {
      cv::line(roi, pt(x, L.plotTop()) + off, pt(x, L.plotBottom()) + off, bgr(m.color), 1);
    }
  }
  for (const auto& s : f.series) {
    const std::size_t n = std::min(s.x.size(), s.y.size());
    const cv::Scalar c = bgr(s.color);
    const int w = std::max(1, static_cast<int>(std::lround(s.width)));
    if (s.style == Series::Style::Line) {
      std::vector<cv::Point> run;
      const auto flush = [&] {
        if (run.size() >= 2) cv::polylines(roi, run, false, c, w, cv::LINE_AA);
        if (run.size() == 1) cv::circle(roi, run[0], w, c, cv::FILLED, cv::LINE_AA);
        run.clear();
      };
      for (std::size_t i = 0; i < n; ++i) {
        if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) {
          flush();
          continue;
        }
        run.push_back(pt(L.px(s.x[i]), L.py(s.y[i])) + off);
      }
      flush();
    } else if (s.style == Series::Style::Points) {
      for (std::size_t i = 0; i < n; ++i)
        if (std::isfinite(s.x[i]) && std::isfinite(s.y[i]))
          cv::circle(roi, pt(L.px(s.x[i]), L.py(s.y[i])) + off, w, c, cv::FILLED, cv::LINE_AA);
    } else if (s.style == Series::Style::Steps) {
      const double bw = n > 1 ? s.x[1] - s.x[0] : 1.0;
      std::vector<cv::Point> poly;
      for (std::size_t i = 0; i < n; ++i) {
        if (i == 0) poly.push_back(pt(L.px(s.x[i] - 0.5 * bw), L.py(0)) + off);
        poly.push_back(pt(L.px(s.x[i] - 0.5 * bw), L.py(s.y[i])) + off);
        poly.push_back(pt(L.px(s.x[i] + 0.5 * bw), L.py(s.y[i])) + off);
        if (i + 1 == n) poly.push_back(pt(L.px(s.x[i] + 0.5 * bw), L.py(0)) + off);
      }
      if (poly.size() >= 2) cv::polylines(roi, poly, false, c, w, cv::LINE_AA);
    } else {
      const double bw = n > 1 ? std::abs(L.px(s.x[1]) - L.px(s.x[0])) * 0.8 : 10;
      for (std::size_t i = 0; i < n; ++i)
        cv::rectangle(roi, pt(L.px(s.x[i]) - bw / 2, L.py(0)) + off, pt(L.px(s.x[i]) + bw / 2, L.py(s.y[i])) + off, c,
                      cv::FILLED);
    }
  }
  cv::rectangle(img, plot_rect, {85, 85, 85}, 1);

  std::vector<std::pair<std::string, std::string>> legend;
  for (const auto& s : f.series)
    if (!s.label.empty()) legend.push_back({s.label, s.color});
  std::map<std::string, bool> seen;
  for (const auto& m : f.markers)
    if (!m.label.empty() && !seen[m.label]) seen[m.label] = true, legend.push_back({m.label, m.color});
  if (!legend.empty()) {
    const double box = results::plot::legendWidth(legend);
    const double x = L.plotRight() - box + 2;
    double y = L.plotTop() + 14;
    cv::rectangle(img, pt(x - 6, L.plotTop() + 3), pt(x - 6 + box, L.plotTop() + 7 + 16.0 * legend.size()),
                  {255, 255, 255}, cv::FILLED);
    cv::rectangle(img, pt(x - 6, L.plotTop() + 3), pt(x - 6 + box, L.plotTop() + 7 + 16.0 * legend.size()),
                  {204, 204, 204}, 1);
    for (const auto& [label, col] : legend) {
      cv::line(img, pt(x, y - 4), pt(x + 18, y - 4), bgr(col), 3);
      text(img, label, x + 24, y, -1, 0.36);
      y += 16;
    }
  }
  if (L.empty) text(img, "no data", 0.5 * (L.plotLeft() + L.plotRight()), 0.5 * (L.plotTop() + L.plotBottom()), 0, 0.5,
                    {150, 150, 150});
  return img;
}

void writeFigurePng(const Figure& f, const std::string& path) {
  const cv::Mat img = renderFigure(f);
  bool ok = false;
  try {
    ok = cv::imwrite(path, img);
  } catch (const cv::Exception& e) {
    throw InputError(path + ": cannot write PNG: " + e.what());
  }
  if (!ok) throw InputError(path + ": cannot write PNG");
}

results::ReportResult writeRunReport(const results::ReportInputs& inputs, const std::string& out_dir) {
  results::ReportResult res = results::writeReport(inputs, out_dir);
  const std::filesystem::path plots = std::filesystem::path(out_dir) / "plots";
  std::error_code ec;
  std::filesystem::create_directories(plots, ec);
  if (ec) throw InputError(plots.string() + ": cannot create folder: " + ec.message());
  for (const auto& f : res.figures) writeFigurePng(f, (plots / (f.id + ".png")).string());
  return res;
}

}  // namespace tptio::odometry
