#include "tptio/app/progress.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <utility>

#include "tptio/core/log.h"

namespace tptio::app {

std::string formatDuration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "--:--";
  const long long s = static_cast<long long>(std::llround(seconds));
  char buf[32];
  if (s >= 3600)
    std::snprintf(buf, sizeof buf, "%lld:%02lld:%02lld", s / 3600, (s / 60) % 60, s % 60);
  else
    std::snprintf(buf, sizeof buf, "%lld:%02lld", s / 60, s % 60);
  return buf;
}

std::string formatProgressLine(const std::string& label, std::size_t done, std::size_t total,
                               double elapsed_s, int width) {
  std::string line = label;
  const double rate = elapsed_s > 0 ? static_cast<double>(done) / elapsed_s : 0.0;
  char buf[128];
  if (total > 0) {
    const double frac = std::min(1.0, static_cast<double>(done) / static_cast<double>(total));
    const int filled = static_cast<int>(std::floor(frac * width));
    line += " [" + std::string(filled, '#') + std::string(width - filled, '.') + "]";
    std::snprintf(buf, sizeof buf, " %3d%%  %zu/%zu", static_cast<int>(std::floor(frac * 100.0)), done, total);
    line += buf;
  } else {
    std::snprintf(buf, sizeof buf, "  %zu", done);
    line += buf;
  }
  if (rate > 0) {
    std::snprintf(buf, sizeof buf, rate >= 100 ? "  %.0f/s" : "  %.1f/s", rate);
    line += buf;
  }
  if (total > 0) {
    if (done >= total)
      line += "  " + formatDuration(elapsed_s);
    else
      line += "  ETA " + formatDuration(rate > 0 ? static_cast<double>(total - done) / rate : -1.0);
  } else {
    line += "  " + formatDuration(elapsed_s);
  }
  return line;
}

bool Progress::enabledByDefault() {
  return ::isatty(::fileno(stderr)) == 1 && log::level() <= log::Level::Info;
}

Progress::Progress(std::string label, std::size_t total)
    : Progress(std::move(label), total, stderr, enabledByDefault()) {}

Progress::Progress(std::string label, std::size_t total, std::FILE* out, bool enabled, double min_interval_s)
    : label_(std::move(label)),
      total_(total),
      out_(out),
      enabled_(enabled && out != nullptr),
      min_interval_s_(min_interval_s),
      start_(std::chrono::steady_clock::now()),
      last_draw_(start_) {}

Progress::~Progress() { finish(); }

double Progress::elapsedSeconds() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void Progress::update(std::size_t done) {
  done_ = done;
  if (!enabled_ || finished_) return;
  const auto now = std::chrono::steady_clock::now();
  if (drawn_ && std::chrono::duration<double>(now - last_draw_).count() < min_interval_s_) return;
  last_draw_ = now;
  draw();
}

void Progress::draw() {
  // "\r" + erase-to-end-of-line, so a shorter line leaves no residue.
  std::fprintf(out_, "\r%s\033[K", formatProgressLine(label_, done_, total_, elapsedSeconds()).c_str());
  std::fflush(out_);
  drawn_ = true;
}

void Progress::finish() {
  if (finished_) return;
  finished_ = true;
  if (!enabled_) return;
  draw();
  std::fputc('\n', out_);
  std::fflush(out_);
}

}  // namespace tptio::app
