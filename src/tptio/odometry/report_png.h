#pragma once
// PNG copies of the report plots (OpenCV drawing through the same plot::Layout as the SVG), and
// the one call `tptio run --report` and `tptio report` make: HTML + PNGs.
#include <string>

#include <opencv2/core.hpp>

#include "tptio/results/plot.h"
#include "tptio/results/report.h"

namespace tptio::odometry {

/// Draws the figure into a BGR 8-bit image of f.width x f.height pixels.
cv::Mat renderFigure(const results::plot::Figure& f);
/// renderFigure + cv::imwrite; throws InputError when the file cannot be written.
void writeFigurePng(const results::plot::Figure& f, const std::string& path);

/// results::writeReport (OUT_DIR/report.html) plus OUT_DIR/plots/<figure id>.png for every figure.
results::ReportResult writeRunReport(const results::ReportInputs& inputs, const std::string& out_dir);

}  // namespace tptio::odometry
