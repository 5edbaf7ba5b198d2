#pragma once
// Minimal thread-safe logger: stderr plus an optional file (OUT/run.log).
// Usage: TPTIO_LOG(Info) << "loaded " << n << " frames";
// Levels: Debug < Info < Warn < Error. `--quiet` sets Warn, `--verbose` sets Debug.
#include <sstream>
#include <string>

namespace tptio::log {

enum class Level { Debug = 0, Info = 1, Warn = 2, Error = 3, Off = 4 };

void setLevel(Level level);            ///< minimum level written to stderr
Level level();
/// Also append every message (all levels >= Debug) to this file; empty path closes it.
void setFile(const std::string& path);
void write(Level level, const std::string& message);

class Line {
 public:
  explicit Line(Level l) : level_(l) {}
  ~Line() { write(level_, os_.str()); }
  template <typename T>
  Line& operator<<(const T& v) {
    os_ << v;
    return *this;
  }

 private:
  Level level_;
  std::ostringstream os_;
};

}  // namespace tptio::log

#define TPTIO_LOG(LEVEL) ::tptio::log::Line(::tptio::log::Level::LEVEL)
