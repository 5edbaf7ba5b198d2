#pragma once
// Progress bar with rate and ETA for long jobs (simulate, run, bench, convert), drawn on stderr
// only when stderr is a terminal and the log level lets Info messages through (so `--quiet`
// hides it, and redirected/CI output stays free of carriage returns).
//
//   app::Progress progress("run", frames.size());
//   for (std::size_t i = 0; i < n; ++i) { ...; progress.update(i + 1); }
//   progress.finish();   // also done by the destructor
//
// The line is redrawn at most every `min_interval_s` (default 0.1 s), so update() is cheap
// enough to call per frame. Log messages written while the bar is shown start on a fresh line
// only after finish(); keep logging in the loop to warnings.
#include <chrono>
#include <cstddef>
#include <cstdio>
#include <string>

namespace tptio::app {

/// "0:07", "12:05", "1:02:03" (h:mm:ss); "--:--" for a negative or non-finite value.
std::string formatDuration(double seconds);

/// The bar line without the leading carriage return, e.g.
/// "run [########............]  34%  340/1000  56.1/s  ETA 0:11"; total == 0 means unknown
/// total (no bar, percentage or ETA). `width` is the number of characters inside [ ].
std::string formatProgressLine(const std::string& label, std::size_t done, std::size_t total,
                               double elapsed_s, int width = 24);

class Progress {
 public:
  /// Shown when enabledByDefault() is true. total 0: unknown.
  Progress(std::string label, std::size_t total);
  /// Explicit form for tests and other streams: `out` is written when `enabled` is true.
  Progress(std::string label, std::size_t total, std::FILE* out, bool enabled, double min_interval_s = 0.1);
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  /// `done` items of `total` are finished; redraws when the interval has passed.
  void update(std::size_t done);
  /// Adds one finished item.
  void tick() { update(done_ + 1); }
  /// Changes the total (e.g. once it is known).
  void setTotal(std::size_t total) { total_ = total; }
  /// Draws the final state and ends the line (idempotent).
  void finish();

  bool enabled() const { return enabled_; }
  std::size_t done() const { return done_; }
  double elapsedSeconds() const;

  /// stderr is a terminal (isatty) and the log level is Info or Debug.
  static bool enabledByDefault();

 private:
  void draw();

  std::string label_;
  std::size_t total_ = 0;
  std::size_t done_ = 0;
  std::FILE* out_ = nullptr;
  bool enabled_ = false;
  bool finished_ = false;
  double min_interval_s_ = 0.1;
  std::chrono::steady_clock::time_point start_, last_draw_;
  bool drawn_ = false;
};

}  // namespace tptio::app
