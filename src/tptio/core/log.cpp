#include "tptio/core/log.h"

#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <mutex>

namespace tptio::log {
namespace {
std::mutex g_mutex;
Level g_level = Level::Info;
std::ofstream g_file;

const char* name(Level l) {
  switch (l) {
    case Level::Debug: return "debug";
    case Level::Info: return "info";
    case Level::Warn: return "warning";
    case Level::Error: return "error";
    default: return "";
  }
}
}  // namespace

void setLevel(Level l) {
  std::lock_guard<std::mutex> lock(g_mutex);
  g_level = l;
}

Level level() {
  std::lock_guard<std::mutex> lock(g_mutex);
  return g_level;
}

void setFile(const std::string& path) {
  std::lock_guard<std::mutex> lock(g_mutex);
  if (g_file.is_open()) g_file.close();
  if (!path.empty()) g_file.open(path, std::ios::out | std::ios::trunc);
}

void write(Level l, const std::string& message) {
  std::lock_guard<std::mutex> lock(g_mutex);
  if (g_file.is_open()) {
    const auto now = std::chrono::system_clock::now().time_since_epoch();
    const double s = std::chrono::duration<double>(now).count();
    char stamp[32];
    std::snprintf(stamp, sizeof(stamp), "%.3f", s);
    g_file << stamp << " [" << name(l) << "] " << message << '\n';
    g_file.flush();
  }
  if (l >= g_level && l != Level::Off) {
    if (l == Level::Info)
      std::cerr << message << '\n';
    else
      std::cerr << "[" << name(l) << "] " << message << '\n';
  }
}

}  // namespace tptio::log
